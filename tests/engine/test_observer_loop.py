"""Observers in the engine's loop: the observer path with the sensed angle passed through
changes nothing (bit for bit), a model-based observer recovers a 90° initial error with the
controller fed only its estimate, the interpreted loop gives the compiled loop's numbers,
the result's estimate columns, and every refused observer."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.observers.config import ObserverConfig, observer_from_mapping
from pmsmlab.observers.injection import InjectionSettings
from pmsmlab.observers.ortega import OrtegaSettings
from pmsmlab.params import InverterParams, SensorParams, SimulationParams
from pmsmlab.params.library import load_motor
from pmsmlab.plant.load import LoadTorque

MOTOR = load_motor("motulator-ipmsm-2kw")
W = 0.5 * MOTOR.w_rated  # 0.5 p.u. (rad/s)


def _scenario(t_end=0.3, w=W, T=7.0, t_load=0.15):
    return Scenario(
        "t", t_end, SpeedReference(w_0=w), LoadTorque.step_profile([(t_load, T)]), (t_load,)
    )


def _run(observer=None, ctrl="pi-1", sensors=None, inverter=None, engine="auto", sc=None, x0=None):
    inv = inverter or InverterParams()
    c = make_controller(ctrl, MOTOR, inv)
    return simulate(
        c,
        sc or _scenario(),
        MOTOR,
        inv,
        SimulationParams(modulation="switched"),
        sensors=sensors,
        progress=False,
        engine=engine,
        observer=observer,
        x0=x0,
    )


def _same(a, b):
    for name in ("w_m", "i_d", "i_q", "v_d", "v_q", "theta_e", "flags", "i_abc"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize(
    "sensors, delay",
    [(None, 0), (SensorParams(N_lines=1024, adc_bits=12, I_range=20.0), 0), (None, 1)],
)
def test_the_encoders_angle_through_the_observer_path_is_the_sensored_run_bit_for_bit(
    sensors, delay
):
    inv = InverterParams(delay=delay)
    a = _run(None, sensors=sensors, inverter=inv)
    b = _run(ObserverConfig("encoder"), sensors=sensors, inverter=inv)
    _same(a, b)
    sensed = b.theta_e if b.measured is None else b.measured[:, 3]
    assert np.array_equal(b.estimated[:, 0], sensed)  # the estimate is the sensed angle


def test_the_interpreted_loop_gives_the_compiled_loops_numbers_with_an_observer():
    obs = ObserverConfig("ortega")
    _same(_run(obs, sc=_scenario(0.05)), _run(obs, sc=_scenario(0.05), engine="python"))


@pytest.mark.parametrize("kind", ["ortega", "reduced-order"])
def test_a_model_based_observer_recovers_90_degrees_fed_only_its_estimate(kind):
    """At 0.5 p.u. with the estimate a quarter turn off at the start, the controller (which
    sees only the estimate) keeps the drive and the error decays below 1° (a wrong frame
    rotation or voltage timing in the path makes it grow instead)."""
    from pmsmlab.plant.state import initial_state

    obs = ObserverConfig(kind, theta_error_0=math.pi / 2)
    r = _run(obs, sc=_scenario(0.4, T=0.0), x0=initial_state(0.0, 0.0, W, 0.0))
    err = np.degrees(np.abs(r.estimated[:, 2]))
    assert err[0] == pytest.approx(90.0, abs=2.0)
    assert err[r.t > 0.3].max() < 1.0
    assert abs(r.w_m[-1] - W) < 0.05 * W


def test_the_estimate_columns_of_the_csv():
    r = _run(ObserverConfig("ortega"), sc=_scenario(0.02))
    header = r.csv_text().splitlines()[0].split(",")
    assert header[-3:] == ["theta_e_est_rad", "speed_est_rad_s", "angle_error_rad"]
    wrapped = (r.estimated[:, 0] - r.theta_e + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(r.estimated[:, 2], wrapped, atol=1e-12)
    assert r.settings["observer"]["kind"] == "ortega"


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: _run(ObserverConfig("ortega"), ctrl="open-loop"), "observer"),
        (
            lambda: _run(ObserverConfig("injection", InjectionSettings(u_h=400.0))),
            "injection.u_h",
        ),
        (
            lambda: _run(ObserverConfig("ortega", OrtegaSettings(w_pll=math.pi * 1000.0))),
            "ortega.w_pll",
        ),
        (lambda: ObserverConfig("luenberger"), "observer.kind"),
        (lambda: observer_from_mapping({"kind": "ortega", "gain": 1.0}), "ortega.gain"),
        (lambda: observer_from_mapping({"kind": "nope"}), "observer.kind"),
        (lambda: observer_from_mapping({"w_pll": 1.0}), "observer.kind"),
    ],
)
def test_refused_observers_name_the_field(make, field):
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == field


def test_injection_on_the_surface_motor_is_refused_as_unusable():
    from pmsmlab.params import MotorParams

    c = make_controller("pi-1")
    with pytest.raises(ParameterError, match="needs a salient motor") as info:
        simulate(
            c, _scenario(0.01, w=0.0, T=0.0), MotorParams(), observer=ObserverConfig("injection")
        )
    assert info.value.field == "injection.motor"


@pytest.mark.parametrize(
    "value, word",
    [("kalman", "--observer"), ("missing.toml", "--observer")],
)
def test_the_command_line_refuses_an_unknown_observer_in_one_line(tmp_path, value, word):
    proc = subprocess.run(
        [sys.executable, "-m", "pmsmlab.cli.main", "compare", "--controllers", "pi-1"]
        + ["--observer", value, "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and word in proc.stderr
