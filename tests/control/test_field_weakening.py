"""Field weakening in the controllers, on motulator's 2.2 kW IPMSM with k_u = 0.9: ramps to
2 p.u. tracked within the current limit, a demand beyond the envelope settled where the
envelope meets the load without windup, the cascade's envelope fraction on the dynamometer,
and every built-in controller at the rated point of every shipped motor."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pmsmlab.analysis.envelope import torque_envelope
from pmsmlab.analysis.envelope_measure import measured_torque
from pmsmlab.api import make_controller, simulate
from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE
from pmsmlab.control.registry import names
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.params import InverterParams, SimulationParams
from pmsmlab.params.library import load_motor, motor_library
from pmsmlab.plant.load import LoadTorque

MOTOR = load_motor("motulator-ipmsm-2kw")
INVERTER = InverterParams(k_u=0.9)
PU = MOTOR.w_rated  # 1 p.u. speed, 157.08 rad/s
T_RAMP = 1.0


def ramp_scenario(w_end: float, load: list[tuple[float, float]], t_end: float) -> Scenario:
    """The speed reference ramped from 0 to ``w_end`` over :data:`T_RAMP` (one step per
    control period), then held; the load steps ``load``."""
    T_s = INVERTER.T_s
    n = int(round(T_RAMP / T_s))
    steps = tuple((k * T_s, w_end * k / n) for k in range(1, n + 1))
    return Scenario(
        name="ramp",
        t_end=t_end,
        speed_ref=SpeedReference(steps=steps),
        load=LoadTorque.step_profile(load),
    )


def window(r, t0: float, t1: float) -> slice:
    return slice(int(round(t0 / INVERTER.T_s)), int(round(t1 / INVERTER.T_s)))


def envelope_speed(T_L: float) -> float:
    """The speed (rad/s) where the envelope's torque falls to ``T_L`` (N m)."""

    def gap(w: float) -> float:
        return float(torque_envelope(MOTOR, INVERTER, [w]).torque_max_nm[0]) - T_L

    return brentq(gap, PU, 2.5 * PU, xtol=1e-9)


@pytest.mark.parametrize("name", ["pi-1", "mpc-1c"])
def test_ramp_to_two_pu_under_7_nm_tracks_within_the_current_limit(name: str) -> None:
    ctrl = make_controller(name, MOTOR, INVERTER)
    r = simulate(ctrl, ramp_scenario(2.0 * PU, [(0.0, 7.0)], 2.5), MOTOR, INVERTER)
    assert r.status == "ok"
    ss = window(r, 2.0, 2.5)
    error = np.abs(r.w_m[ss] - r.w_ref[ss]) / r.w_ref[ss]
    assert error.max() < 0.01
    assert np.max(np.hypot(r.i_d, r.i_q)) <= 1.02 * MOTOR.I_max
    # field-weakened: the d current is far below the MTPA value of 7 N m (-0.5 A)
    assert np.mean(r.i_d[ss]) < -5.0


@pytest.mark.parametrize("name", ["pi-1", "mpc-1c"])
def test_beyond_the_envelope_settles_where_it_meets_the_load_and_recovers(name: str) -> None:
    w_env = envelope_speed(14.0)
    assert 1.3 * PU < w_env < 1.5 * PU  # the demand, 1.5 p.u., is beyond the envelope
    ctrl = make_controller(name, MOTOR, INVERTER)
    sc = ramp_scenario(1.5 * PU, [(0.0, 14.0), (2.0, 7.0)], 3.0)
    r = simulate(ctrl, sc, MOTOR, INVERTER)
    settled = np.mean(r.w_m[window(r, 1.6, 2.0)])
    assert abs(settled - w_env) / w_env < 0.02
    after = r.w_m[window(r, 2.0, 3.0)]
    assert after.max() < 1.05 * 1.5 * PU  # no windup: no overshoot above 5 %
    assert abs(np.mean(r.w_m[window(r, 2.7, 3.0)]) - 1.5 * PU) < 0.01 * 1.5 * PU
    assert np.max(np.hypot(r.i_d, r.i_q)) <= 1.02 * MOTOR.I_max


def test_cascade_envelope_fraction_on_the_dynamometer() -> None:
    """At 10 kHz (the continuous envelope is the limit of the sampled drive as the pulse
    ratio grows; at 1 kHz the rotor turns 1.2 rad per period at 2.5 p.u.)."""
    inverter = InverterParams(k_u=0.9, f_sw=10_000.0)
    ctrl = make_controller("pi-1", MOTOR, inverter)
    for pu in (0.5, 1.0, 1.5, 2.0, 2.5):
        m = measured_torque(ctrl, MOTOR, inverter, pu * PU)
        assert 0.97 <= m.fraction <= 1.0 + 1e-3, (pu, m)
        assert m.peak_current_A <= 1.02 * MOTOR.I_max


def test_measured_torque_of_a_free_shaft_is_zero_at_zero_demand() -> None:
    """The dynamometer's energy torque equals the sampled one when the rotor turns little
    per period (0.5 p.u., 10 kHz), and the envelope at standstill is T_MTPA(I_max)."""
    inverter = InverterParams(k_u=0.9, f_sw=10_000.0)
    m = measured_torque(make_controller("pi-1", MOTOR, inverter), MOTOR, inverter, 0.5 * PU)
    assert m.torque_nm == pytest.approx(m.sampled_torque_nm, rel=1e-3)
    assert m.torque_max_nm == pytest.approx(torque_envelope(MOTOR, inverter).torque_mtpa_nm)


def rated_point(motor, inverter) -> tuple[float, float]:
    """Rated speed and torque (rad/s, N m): the ratings; without a rated speed the paper's
    10 rad/s (its motor); without a rated torque the file's T_L_nom, at most half of
    T_MTPA(I_max) (the Paderborn file's T_L_nom is T_MTPA(I_max) itself: a load no
    controller can accelerate against within the current limit)."""
    T_mtpa = torque_envelope(motor, inverter, [0.0]).torque_mtpa_nm
    T = motor.T_rated if motor.T_rated is not None else min(motor.T_L_nom, 0.5 * T_mtpa)
    return (motor.w_rated or 10.0), T


@pytest.mark.parametrize("motor_name", sorted(motor_library()))
@pytest.mark.parametrize("name", names(closed_loop_only=True))
def test_every_controller_reaches_the_rated_point_without_a_limiter(
    motor_name: str, name: str
) -> None:
    """No tuning option: the speed reference ramped to the rated speed, then the load ramped
    to the rated torque; at the rated point no limiter acts over the last 0.3 s. The inverter
    is the default one (1 kHz) but for a rated electrical speed above 1000 rad/s (the 6000 rpm
    servo: 1885 rad/s, the rotor would turn 1.9 rad per period; the PIs need 4 kHz there)."""
    motor = load_motor(motor_name)
    w_r = motor.n_p * (motor.w_rated or 10.0)
    inverter = InverterParams(
        delay=1 if name.endswith("d") else 0, f_sw=1000.0 if w_r <= 1000.0 else 4000.0
    )
    w, T = rated_point(motor, inverter)
    ctrl = make_controller(name, motor, inverter)
    T_mtpa = torque_envelope(motor, inverter, [0.0]).torque_mtpa_nm
    t_acc = max(0.3, 4.0 * motor.J * w / T_mtpa)  # a quarter of the torque accelerates
    t_end = round(t_acc + 3.3, 3)  # PI-2's speed zero, 0.03 w_cw, settles in about 3 s
    sc = rated_run(w, T, t_acc, t_end, inverter.T_s)
    sim = SimulationParams(i_trip=max(200.0, 3.0 * motor.I_max))  # 200 A: the paper's trip
    r = simulate(ctrl, sc, motor, inverter, sim)
    assert r.status == "ok"
    k0 = int(round((t_end - 0.3) / inverter.T_s))
    assert abs(np.mean(r.w_m[k0:]) - w) < 0.01 * w
    assert not np.any(r.flags[k0:] & (LIMIT_VOLTAGE | LIMIT_CURRENT))


def rated_run(w: float, T: float, t_acc: float, t_end: float, T_s: float) -> Scenario:
    """The speed reference ramped from 0 to ``w`` over ``t_acc``, then the load from 0 to
    ``T`` over 0.3 s (one step per period), then held until ``t_end``."""
    n = max(1, int(round(t_acc / T_s)))
    steps = tuple((k * T_s, w * k / n) for k in range(1, n + 1))
    m = int(round(0.3 / T_s))
    load = [(t_acc + k * T_s, T * k / m) for k in range(1, m + 1)]
    return Scenario(
        name="rated",
        t_end=t_end,
        speed_ref=SpeedReference(steps=steps),
        load=LoadTorque.step_profile(load),
    )


def test_round_limit_keeps_the_d_axis() -> None:
    from pmsmlab.control.envelope_control import limit_round

    # inside: unchanged; beyond: v_d kept, v_q what is left of the disc
    assert limit_round(100.0, 100.0, 300.0) == (100.0, 100.0, False, False)
    v_d, v_q, c_d, c_q = limit_round(-200.0, 300.0, 250.0)
    assert (v_d, c_d, c_q) == (-200.0, False, True)
    assert v_q == pytest.approx(math.sqrt(250.0**2 - 200.0**2), rel=1e-15)
    v_d, v_q, c_d, c_q = limit_round(-400.0, -10.0, 250.0)
    assert (v_d, v_q, c_d, c_q) == (-250.0, 0.0, True, True)


def test_design_warnings_name_what_makes_no_sense_for_the_motor() -> None:
    from dataclasses import replace

    from pmsmlab.control.pi_design import design_imc, design_warnings

    with_friction = replace(MOTOR, B_m=1e-3)  # the paper's rule: 6000 B_m/J = 400 rad/s
    d = design_imc(with_friction, w_z_factor=6000.0)
    assert d.w_z == pytest.approx(400.0)
    (line,) = design_warnings(with_friction, d, 1e-3)
    assert line.startswith("design.w_z: the speed zero 400 rad/s is above the speed bandwidth")
    (line,) = design_warnings(MOTOR, design_imc(MOTOR, w_z_factor=6000.0), 1e-3)
    assert "no integral action" in line and "1.06 rad/s low per N m" in line  # 1/(J w_cw)
    assert design_warnings(MOTOR, design_imc(MOTOR, w_z=37.5), 1e-3) == []
    fast = design_imc(MOTOR, w_ci=1000.0, w_z=37.5)  # above 2 pi/T_s / 10 = 628 rad/s
    assert [w.split(":")[0] for w in design_warnings(MOTOR, fast, 1e-3)] == ["design.w_ci"]
    servo = load_motor("siemens-1ft7044")  # 1885 rad/s electrical: 1.9 rad per period
    lines = design_warnings(servo, design_imc(servo, w_z=37.5), 1e-3)
    assert [w.split(":")[0] for w in lines] == ["T_s"]
    assert design_warnings(servo, design_imc(servo, w_z=37.5, T_s=2.5e-4), 2.5e-4) == []


def test_tune_warns_on_the_paper_rule_off_its_motor(tmp_path, capsys) -> None:
    from pmsmlab.cli.main import main

    f = tmp_path / "m.toml"
    f.write_text(
        '[motor]\nbase = "defaults"\nR = 3.6\nL_d = 0.036\nL_q = 0.051\nJ = 0.015\n'
        "B_m = 1e-3\nP = 6\nk_e = 1.635\nT_L_nom = 14.0\nI_max = 9.12\n"
    )
    assert main(["tune", "--motor", str(f), "--w-z-factor", "6000"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the speed zero 400 rad/s is above the speed bandwidth" in err[0]
    assert main(["tune", "--motor", str(f)]) == 0  # the presets keep the paper's ratio
    out = capsys.readouterr()
    assert out.err == "" and "37.548" in out.out and "1.8774" in out.out


@pytest.mark.parametrize(
    "law, w_pu, T_L, freqs",
    [
        ("voltage", 2.0, 4.0, (2.0, 5.0, 10.0, 20.0)),
        ("voltage", 1.5, 7.0, (2.0, 5.0, 10.0)),
        ("feedforward", 2.0, 4.0, (2.0, 5.0, 10.0)),
    ],
)
def test_linear_prediction_at_field_weakening_points(law, w_pu, T_L, freqs) -> None:
    """The cascade's linear model with its field weakening (the voltage law's Δi_d a fourth
    state; the feed-forward solve's slopes in T* and ω_r) at the d current the law settles
    to, against switched-mode stiffness sweeps (0.05 N m: the law keeps |v| 0.1 % below the
    limiter) within 0.3 dB."""
    from pmsmlab.analysis.fw_operating import fw_operating_point
    from pmsmlab.analysis.sweep import run_sweep
    from pmsmlab.analysis.sweep_settings import SweepSettings
    from pmsmlab.report.sweeps import rows

    ctrl = make_controller("pi-1", MOTOR, INVERTER, fw=law)
    op = fw_operating_point(MOTOR, INVERTER, w_pu * PU, T_L, law, ctrl.reference_model)
    assert op.i_d < -4.0  # field-weakened (MTPA: -0.2 A at 4 N m, -0.5 A at 7 N m)
    lin = ctrl.linearize(op.i_d, op.i_q, op.w_m)
    assert lin.A.shape == ((4, 4) if law == "voltage" else (3, 3))
    s = SweepSettings(kind="stiffness", frequencies=freqs, w_m=w_pu * PU, T_L=T_L, amplitude=0.05)
    table = rows(
        run_sweep(s, ["pi-1"], MOTOR, INVERTER, {"fw": law}, executor="serial", progress=False)
    )
    assert len(table) == len(freqs)
    for r in table:
        assert not r["limiter_active"], r
        assert abs(r["delta_db"]) < 0.3, r


def test_motors_table_gives_the_paper_motor_no_corner_speed(capsys) -> None:
    """R I_max = 15.5 Ω × 20 A = 310 V is above U_max = 0.95 × 540/√3 = 296.2 V: the MTPA
    point at I_max is outside the voltage limit at standstill, so the paper's motor has no
    corner speed (not 0), and its envelope at standstill is 1.5 k_e U_max/R."""
    from pmsmlab.cli.main import main
    from pmsmlab.params import MotorParams

    assert main(["motors"]) == 0
    out = capsys.readouterr().out.splitlines()
    (paper,) = [line for line in out if line.startswith("paper ")]
    assert paper.split()[6] == "none*"
    m, U = MotorParams(), InverterParams().U_max
    T0 = 1.5 * m.k_e * U / m.R  # i_q = U/R at standstill, i_d = 0
    assert f"the envelope at standstill is {T0:.4g} N m" in out[-1]
    assert torque_envelope(m, InverterParams(), [0.0]).torque_max_nm[0] == pytest.approx(T0)
