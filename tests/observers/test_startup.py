"""Start-up from standstill with an unknown rotor angle, on the plant kernel with a free
shaft: the initial-position step on the salient motor (injection and magnet polarity) and
the I-f start on the surface motor, each handing over to an observer; and their honest
failures (a locked rotor, a load the start cannot lift)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from observer_plant import IPMSM, KernelPlant, wrap

from pmsmlab.observers import if_start, ortega, position, reduced_order
from pmsmlab.params import InverterParams, MotorParams, SalientMotorParams

IPM = SalientMotorParams(**IPMSM)
INV = InverterParams()


def _position_start(theta, lock=False, n=1000):
    c = position.coefficients(IPM, INV)
    pl = KernelPlant(IPM, w_m=0.0, theta_e=theta, lock=lock)
    s = position.initial_state(c, 0.0)  # the guess: whatever the rotor's angle
    u = (s[0]["inj"]["u_inj_a"], s[0]["inj"]["u_inj_b"])
    pl.apply(*u)
    for _ in range(1, n):
        ia, ib = pl.current()
        th, _w, ua, ub, status = position.step(c, s, ia, ib, *u)
        if status != 0:
            return status, wrap(th - pl.theta_e), s, pl
        u = (ua, ub)
        pl.apply(*u)
    return 0, math.nan, s, pl


@pytest.mark.slow
@pytest.mark.parametrize("theta", np.linspace(-3.0, 3.0, 7))
def test_initial_position_with_polarity(theta):
    """From any rotor angle, with the guess 0: done within 0.3 s, the angle within 1°, the
    polarity turned exactly when the rotor's d axis was more than 90° from the guess."""
    status, err, s, pl = _position_start(theta)
    assert status == 1
    assert abs(err) < math.radians(1.0)
    assert s[0]["flipped"] == (1.0 if abs(theta) > math.pi / 2 else 0.0)
    assert abs(pl.w_m) < 2.0  # the brake pulse stopped most of the swing (rad/s)


def test_initial_position_fails_on_a_locked_rotor():
    """No motion under the pulse: the start-up says so (status −1) instead of guessing."""
    status, _err, s, _pl = _position_start(2.5, lock=True)
    assert status == -1
    assert s[0]["stage"] == position.FAILED


def _if_start(theta, observer, T_L=0.0, n=4000):
    m = MotorParams()  # the paper's surface motor
    c = if_start.coefficients(m, INV)
    co = observer.coefficients(m, INV)
    pl = KernelPlant(m, w_m=0.0, theta_e=theta, lock=False, T_L=T_L)
    s = if_start.initial_state(c, 0.0)
    so = observer.initial_state(co, math.pi / 2, 0.0)  # the alignment's guess
    u = (0.0, 0.0)
    pl.apply(*u)
    for _ in range(1, n):
        ia, ib = pl.current()
        th, w = observer.step(co, so, ia, ib, *u)
        ua, ub, status = if_start.step(c, s, ia, ib, th, w)
        if status != 0:
            return status, wrap(th - pl.theta_e), w, pl
        u = (ua, ub)
        pl.apply(*u)
    return 0, math.nan, math.nan, pl


@pytest.mark.parametrize("observer", [reduced_order, ortega], ids=["reduced_order", "ortega"])
@pytest.mark.parametrize("theta", [-3.0, -1.0, 1.0, 3.0])
def test_if_start_hands_over_to_the_observer(theta, observer):
    """From any rotor angle: the rotor follows the frame to 2.6 rad/s, and the observer run
    beside it agrees (speed within 5 %, angle within 3°) when the start hands over."""
    status, err, w, pl = _if_start(theta, observer, T_L=2.0)
    assert status == 1
    assert abs(err) < math.radians(3.0)
    assert w == pytest.approx(pl.w_m, rel=0.05)
    assert pl.w_m == pytest.approx(2 * math.pi * 10 / 24, rel=0.1)


def test_if_start_fails_under_a_load_it_cannot_lift():
    """An active load above what the current holds turns the rotor backwards: no hand-over,
    status −1."""
    status, _err, _w, pl = _if_start(1.0, reduced_order, T_L=10.0)
    assert status == -1
    assert pl.w_m < 0.0
