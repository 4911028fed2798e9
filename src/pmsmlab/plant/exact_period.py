"""The ideal switched SVM period of the surface motor on a rigid shaft in one call, by
the exact integrator's steps (:mod:`pmsmlab.plant.exact`), with the work the seven
intervals share done once: ``e^{jθ_e}`` at the period's start, carried across the
intervals as the product of the steps' rotations (the phase-current rows from it, no
trigonometric call), the motor's constants, the step load when no load step falls in the
period, and the node exponentials once per distinct interval length (intervals ``i`` and
``6 − i`` of the symmetric period have the same length). Called from the kernel's
``period_step`` (:func:`pmsmlab.plant.kernel.period_step`); checked against the seven
interval calls in ``tests/test_exact_period.py``.
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.plant.exact import (
    _FASTMATH,
    _constants,
    _exp_nodes,
    _load,
    _n_steps,
    _span,
    _step,
    _store,
)
from pmsmlab.plant.load_eval import step_part
from pmsmlab.plant.series import unit


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def exact_period(x, t0, edges, v_a, v_b, p, steps, fine, row):
    """One switched SVM period of the surface motor on a rigid shaft: the seven intervals
    of :func:`pmsmlab.plant.svm.svm_period` by :func:`exact_rigid`'s steps, with
    ``e^{jθ_e}`` computed once (at the period's start) and carried across the intervals
    as the product of the steps' rotations, and the phase currents logged at each
    interval's start from it (``i_α + j i_β = (i_q − j i_d) e^{jθ_e}``, no
    trigonometric call). Each interval is split at the load's step times as
    :func:`pmsmlab.plant.kernel.integrate_interval` does.

    Parameters
    ----------
    x : numpy.ndarray
        State record array, advanced in place.
    t0 : float
        Period start (s).
    edges, v_a, v_b : tuple of float
        The period's 8 interval edges (s, from 0) and 7 αβ voltages (V).
    p : PlantRecord
        Parameters (the caller checks surface motor, rigid shaft).
    steps : numpy.ndarray
        Load steps (s, N m), +inf sentinel last.
    fine : numpy.ndarray
        Rows ``[t, i_a, i_b, i_c]`` from ``7 row``.
    row : int
        Row of the period.
    """
    s = x[0]
    e0 = unit(s["theta_e"])
    k = _constants(p)
    ld = p.load
    half_sqrt3 = 0.5 * math.sqrt(3.0)
    T_s = edges[7]
    # no load step inside the period (with a margin): one step load for all seven intervals
    whole = True
    for j in range(steps.shape[1]):
        if t0 - 1e-9 * T_s < steps[0, j] < t0 + T_s * (1.0 + 1e-9):
            whole = False
            break
    T_whole = step_part(t0 + 0.5 * T_s, p, steps)
    # node exponentials: intervals i and 6 − i of the symmetric period have the same length
    Ex0 = _exp_nodes(k[8], edges[1] - edges[0])
    Ex1 = _exp_nodes(k[8], edges[2] - edges[1])
    Ex2 = _exp_nodes(k[8], edges[3] - edges[2])
    Ex3 = _exp_nodes(k[8], edges[4] - edges[3])
    st = _load(s)
    t = t0
    for i in range(7):
        dt = edges[i + 1] - edges[i]
        z = complex(st[1], -st[0]) * e0
        r = 7 * row + i
        fine[r, 0] = t
        fine[r, 1] = z.real
        fine[r, 2] = -0.5 * z.real + half_sqrt3 * z.imag
        fine[r, 3] = -0.5 * z.real - half_sqrt3 * z.imag
        if dt > 0.0:
            n = 0
            if whole:
                n, _h = _n_steps(dt, st[1], st[2], T_whole, k, ld)
            if n == 1:
                j = min(i, 6 - i)
                E = Ex0 if j == 0 else (Ex1 if j == 1 else (Ex2 if j == 2 else Ex3))
                v = complex(v_a[i], v_b[i])
                st, e0 = _step(st, e0, t, dt, v, T_whole, k, ld, E[0], E[1], E[2], E[3])
            else:  # several steps, or split at the load's steps as integrate_interval does
                _store(s, st)
                t_i = t
                t_end = t + dt
                while t_end - t_i > 1e-15:
                    t_next = t_end
                    for j in range(steps.shape[1]):
                        if t_i < steps[0, j] < t_end:
                            t_next = steps[0, j]
                            break
                    T_step = step_part(0.5 * (t_i + t_next), p, steps)
                    e0 = _span(s, t_i, t_next - t_i, v_a[i], v_b[i], T_step, p, e0)
                    t_i = t_next
                st = _load(s)
        t += dt
    _store(s, st)
