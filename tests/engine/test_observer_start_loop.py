"""Start-up from standstill in the engine's loop, the rotor angle unknown: the position
start-up (salient motor) and the I-f start (surface motor) hand over to the observer, and
the controller, fed only the estimate, takes the drive to its reference."""

from __future__ import annotations

import numpy as np
import pytest

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.observers.config import ObserverConfig
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.params.library import load_motor
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state

INV = InverterParams()
SIM = SimulationParams(modulation="switched")
IPMSM = load_motor("motulator-ipmsm-2kw")


def _run(motor, observer, theta, w_ref, t_end, T_L=0.0, engine="auto"):
    sc = Scenario("start", t_end, SpeedReference(w_0=w_ref), LoadTorque.constant(T_L))
    c = make_controller("pi-1", motor, INV)
    x0 = initial_state(0.0, 0.0, 0.0, theta)
    return simulate(c, sc, motor, INV, SIM, x0=x0, observer=observer, progress=False, engine=engine)


@pytest.mark.slow
@pytest.mark.parametrize("theta", [-2.5, 1.0, 3.0])
def test_the_position_start_up_hands_over_and_the_drive_reaches_its_speed(theta):
    """The guess is 0 whatever the rotor's angle (beyond ±90° the polarity pulse turns the
    estimate by π); the controller's command is held off until the hand-over."""
    w = 0.2 * IPMSM.w_rated
    r = _run(IPMSM, ObserverConfig("injection", start="position"), theta, w, 1.0)
    err = np.degrees(np.abs(r.estimated[:, 2]))
    assert err[0] > 10.0  # it did not start from the truth
    assert err[r.t > 0.8].max() < 0.5
    assert r.w_m[-1] == pytest.approx(w, rel=0.02)


@pytest.mark.parametrize("kind", ["ortega", "reduced-order"])
@pytest.mark.parametrize("theta", [-2.0, 1.0])
def test_the_if_start_hands_over_to_the_observer_under_load(kind, theta):
    r = _run(MotorParams(), ObserverConfig(kind, start="if"), theta, 10.0, 4.0, T_L=2.0)
    err = np.degrees(np.abs(r.estimated[:, 2]))
    assert err[r.t > 3.5].max() < 2.0
    assert r.w_m[-1] == pytest.approx(10.0, rel=0.05)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: ObserverConfig("ortega", start="position"), "observer.start"),
        (lambda: ObserverConfig("injection", start="if"), "observer.start"),
        (lambda: ObserverConfig("ortega", start="fly"), "observer.start"),
        (
            lambda: _run(
                MotorParams(),
                ObserverConfig("ortega", start="if"),
                0.0,
                1.0,
                0.01,
                engine="python",
            ),
            "observer.start",
        ),
    ],
)
def test_refused_start_ups_name_the_field(make, field):
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.field == field
