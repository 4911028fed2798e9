"""The ideal switched SVM period of the surface motor on a rigid shaft in one call, by
the exact integrator's steps (:mod:`pmsmlab.plant.exact`), with the work the seven
intervals share done once: ``e^{jθ_e}`` at the period's start, carried across the
intervals as the product of the steps' rotations (the phase-current rows from it, no
trigonometric call), the motor's constants, the step load when no load step falls in the
period, and the node exponentials once per distinct interval length (intervals ``i`` and
``6 − i`` of the symmetric period have the same length). Called from the kernel's
``period_step`` (:func:`pmsmlab.plant.kernel.period_step`); checked against the seven
interval calls in ``tests/plant/test_exact_period.py``.
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.plant.exact import (
    collocation_step,
    exact_span,
    exp_nodes,
    interval_constants,
    load_state,
    n_substeps,
    store_state,
)
from pmsmlab.plant.load_eval import step_part
from pmsmlab.plant.series import FASTMATH, unit


@nb.njit(cache=True, inline="always")
def _pick(t, i: int) -> float:
    """``t[i]`` of a 7-tuple by comparisons: a tuple indexed at run time compiles to a
    switch whose default raises IndexError, and a raising exit keeps numba's reference
    counts of the caller's arrays (an atomic pair each per call)."""
    if i < 3:
        return t[0] if i == 0 else (t[1] if i == 1 else t[2])
    if i < 5:
        return t[3] if i == 3 else t[4]
    return t[5] if i == 5 else t[6]


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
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
    k = interval_constants(p)
    ld = p.load
    half_sqrt3 = 0.5 * math.sqrt(3.0)
    T_s = edges[7]
    # no load step inside the period (with a margin): one step load for all seven intervals
    # (while loops, not for loops with break: see load_eval.step_part)
    m = steps.shape[1]
    whole = True
    j = 0
    while whole and j < m:
        if t0 - 1e-9 * T_s < steps[0, j] < t0 + T_s * (1.0 + 1e-9):
            whole = False
        j += 1
    T_whole = step_part(t0 + 0.5 * T_s, p, steps)
    # node exponentials: intervals i and 6 − i of the symmetric period have the same length
    Ex0 = exp_nodes(k[8], edges[1] - edges[0])
    Ex1 = exp_nodes(k[8], edges[2] - edges[1])
    Ex2 = exp_nodes(k[8], edges[3] - edges[2])
    Ex3 = exp_nodes(k[8], edges[4] - edges[3])
    lengths = (
        edges[1] - edges[0],
        edges[2] - edges[1],
        edges[3] - edges[2],
        edges[4] - edges[3],
        edges[5] - edges[4],
        edges[6] - edges[5],
        edges[7] - edges[6],
    )
    st = load_state(s)
    t = t0
    for i in range(7):
        dt = _pick(lengths, i)
        v_ai = _pick(v_a, i)
        v_bi = _pick(v_b, i)
        z = complex(st[1], -st[0]) * e0
        r = 7 * row + i
        fine[r, 0] = t
        fine[r, 1] = z.real
        fine[r, 2] = -0.5 * z.real + half_sqrt3 * z.imag
        fine[r, 3] = -0.5 * z.real - half_sqrt3 * z.imag
        if dt > 0.0:
            n = 0
            if whole:
                n, _h = n_substeps(dt, st[1], st[2], T_whole, k, ld)
            if n == 1:
                j = min(i, 6 - i)
                E = Ex0 if j == 0 else (Ex1 if j == 1 else (Ex2 if j == 2 else Ex3))
                v = complex(v_ai, v_bi)
                st, e0 = collocation_step(st, e0, t, dt, v, T_whole, k, ld, E[0], E[1], E[2], E[3])
            else:  # several steps, or split at the load's steps as integrate_interval does
                store_state(s, st)
                t_i = t
                t_end = t + dt
                while t_end - t_i > 1e-15:
                    t_next = t_end
                    found = False
                    j = 0
                    while not found and j < m:
                        if t_i < steps[0, j] < t_end:
                            t_next = steps[0, j]
                            found = True
                        j += 1
                    T_step = step_part(0.5 * (t_i + t_next), p, steps)
                    e0 = exact_span(s, t_i, t_next - t_i, v_ai, v_bi, T_step, p, e0)
                    t_i = t_next
                st = load_state(s)
        t += dt
    store_state(s, st)
