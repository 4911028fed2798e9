"""The load torque as the compiled plant evaluates it, from the load record.

``T_L(t, ω) = T_step(t) + A sin(2π f t + φ) + b_1 ω + b_2 ω|ω| + func(t, ω)`` (the
:class:`pmsmlab.plant.load.LoadTorque` it is packed from); the Python-callable part
``func`` exists only in the interpreted kernel (:func:`pmsmlab.plant.kernel.interpreted`),
which rebinds :func:`_user_load`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _user_load(t: float, w: float) -> float:
    """Placeholder for a Python callable load; the interpreted kernel swaps it in."""
    return 0.0


@nb.njit(cache=True)
def step_part(t: float, p, steps: np.ndarray) -> float:
    """Piecewise-constant part of the load at time ``t`` (s): the last step with t_i <= t.

    Parameters
    ----------
    t : float
        Time (s).
    p : PlantRecord
        Parameters (``p.load.T_0`` before the first step).
    steps : numpy.ndarray
        Shape (2, m): step times (s) and values (N m), +inf sentinel last.
    """
    # a while loop, not a for loop with break: numba's break leaves the array's reference
    # count on two paths, which LLVM's pruning cannot pair (an atomic pair per call)
    T = p.load.T_0
    m = steps.shape[1]
    i = 0
    while i < m and t >= steps[0, i]:
        T = steps[1, i]
        i += 1
    return T


@nb.njit(cache=True, inline="always")
def load_torque(t: float, w: float, T_step: float, ld) -> float:
    """Full load torque (N m) at time ``t`` (s) and the speed ``w`` (rad/s) of the side it
    acts on, given its step part ``T_step`` (N m) and the load record ``ld``.

    Parameters
    ----------
    t : float
        Time (s).
    w : float
        Speed of the side the load acts on (rad/s): the motor (rigid) or the load side.
    T_step : float
        Piecewise-constant part (N m), from :func:`step_part`.
    ld : LoadRecord
        Sinusoid and speed terms.
    """
    return (
        T_step
        + ld.A * math.sin(2.0 * math.pi * ld.f * t + ld.phi)
        + ld.b_1 * w
        + ld.b_2 * w * abs(w)
        + _user_load(t, w)
    )
