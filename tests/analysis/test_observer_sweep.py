"""Sensorless frequency response: the stiffness sweep with an observer in the loop against its
linear prediction, which includes the observer's linearized error dynamics; with the
encoder's angle through the observer path both equal the sensored sweep; and an observer
too slow for the MPC predicted unstable, as the simulation shows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.observers.config import ObserverConfig
from pmsmlab.observers.ortega import OrtegaSettings
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.params.library import load_motor
from pmsmlab.plant.load import LoadTorque

F = (2.0, 10.0, 20.0)


def _sweep(observer):
    s = SweepSettings(kind="stiffness", frequencies=F, modulation="average")
    return run_sweep(
        s,
        ["pi-1"],
        MotorParams(),
        InverterParams(),
        executor="serial",
        progress=False,
        observer=observer,
    )


def _db(x):
    return -20 * math.log10(abs(x))


def test_the_encoders_angle_through_the_observer_path_is_the_sensored_sweep():
    a, b = _sweep(None), _sweep(ObserverConfig("encoder"))
    for p, q in zip(a.points, b.points, strict=True):
        assert p.measured == q.measured and p.predicted == q.predicted


@pytest.mark.parametrize("kind", ["ortega", "reduced-order"])
def test_the_sensorless_stiffness_matches_its_prediction_with_the_observer(kind):
    """PI-1 on the paper's motor at 10 rad/s, 20 N m: the simulated stiffness within 0.2 dB
    and 2° of the linear loop with the observer's error dynamics, and at 10 Hz over 3 dB
    below the sensored (the observer's speed lag, in the simulation and in the prediction)."""
    sensored = {p.frequency_hz: p for p in _sweep(None).points}
    for p in _sweep(ObserverConfig(kind)).points:
        assert _db(p.measured) == pytest.approx(_db(p.predicted), abs=0.2)
        dphi = np.degrees(np.angle(p.measured / p.predicted))
        assert abs(dphi) < 2.0
        if p.frequency_hz == 10.0:
            s = sensored[10.0]
            assert _db(s.measured) - _db(p.measured) > 3.0
            assert _db(s.predicted) - _db(p.predicted) > 3.0


def test_an_observer_too_slow_for_the_mpc_is_predicted_unstable_and_oscillates():
    """MPC-1 on the 2.2 kW IPMSM at 0.5 p.u., 7 N m: stable sensored; fed by the Ortega
    observer at its 50 Hz default the linear loop has a pole outside the unit circle and the
    simulated speed hunts; a faster PLL (400 Hz) moves the pole towards the circle."""
    m = load_motor("motulator-ipmsm-2kw")
    inv = InverterParams()
    w = 0.5 * m.w_rated
    c = make_controller("mpc-1", m, inv)
    slow, fast = (
        ObserverConfig("ortega", motor=m),
        ObserverConfig("ortega", OrtegaSettings(w_pll=2 * math.pi * 400), motor=m),
    )
    z_slow = np.abs(linear_closed_loop(c, m, inv, w, 7.0, observer=slow).poles()).max()
    z_fast = np.abs(linear_closed_loop(c, m, inv, w, 7.0, observer=fast).poles()).max()
    assert np.abs(linear_closed_loop(c, m, inv, w, 7.0).poles()).max() < 1.0
    assert z_slow > 1.05 and z_fast < z_slow
    sc = Scenario("t", 1.0, SpeedReference(w_0=w), LoadTorque.constant(7.0))
    spread = {}
    for name, obs in (("sensored", None), ("slow", slow)):
        r = simulate(
            make_controller("mpc-1", m, inv),
            sc,
            m,
            inv,
            SimulationParams(modulation="average"),
            observer=obs,
            progress=False,
        )
        spread[name] = float(np.std(r.w_m[r.t > 0.5]))
    assert spread["sensored"] < 0.01 and spread["slow"] > 1.0
