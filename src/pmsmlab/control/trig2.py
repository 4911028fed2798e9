"""Roots of a trigonometric polynomial of degree two,
``g(θ) = a0 + a1 cos θ + b1 sin θ + a2 cos 2θ + b2 sin 2θ`` (a quartic in ``tan(θ/2)``).

The operating limits of a drive reduce to such roots (:mod:`pmsmlab.control.operating_limits`):
on the current circle and on the voltage boundary, the voltage, the torque and their slopes
are all degree-two trigonometric polynomials of the angle. :func:`trig2_roots` finds every
real root without allocating (a controller calls it once a period): a scan for sign changes
and extrema over :data:`TRIG2_CELLS` cells, then safeguarded Newton in each bracket.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def trig2_value(theta: float, a0: float, a1: float, b1: float, a2: float, b2: float) -> float:
    """``g(θ) = a0 + a1 cos θ + b1 sin θ + a2 cos 2θ + b2 sin 2θ``.

    Parameters
    ----------
    theta : float
        Angle (rad).
    a0, a1, b1, a2, b2 : float
        Coefficients.
    """
    return (
        a0
        + a1 * math.cos(theta)
        + b1 * math.sin(theta)
        + a2 * math.cos(2.0 * theta)
        + b2 * math.sin(2.0 * theta)
    )


@nb.njit(cache=True)
def _trig2_slope(theta, a1, b1, a2, b2):
    return (
        -a1 * math.sin(theta)
        + b1 * math.cos(theta)
        - 2.0 * a2 * math.sin(2.0 * theta)
        + 2.0 * b2 * math.cos(2.0 * theta)
    )


@nb.njit(cache=True)
def _trig2_curvature(theta, a1, b1, a2, b2):
    return (
        -a1 * math.cos(theta)
        - b1 * math.sin(theta)
        - 4.0 * a2 * math.cos(2.0 * theta)
        - 4.0 * b2 * math.sin(2.0 * theta)
    )


#: Where :func:`trig2_roots`' Newton iteration stops: a step (or bracket) below this (rad).
TRIG2_TOL = 1e-15


@nb.njit(cache=True)
def _bracketed_root(lo, hi, g_lo, a0, a1, b1, a2, b2, slope):
    """The root in ``[lo, hi]`` of ``g`` (``slope`` False) or of ``g'`` (True), whose values
    at the ends have opposite signs (``g_lo`` at ``lo``): Newton's method kept inside the
    bracket (a bisection step where Newton would leave it or converge slower than halving),
    until the step is below :data:`TRIG2_TOL`."""
    x = 0.5 * (lo + hi)
    dx_old = hi - lo
    for _ in range(100):
        if slope:
            f, df = _trig2_slope(x, a1, b1, a2, b2), _trig2_curvature(x, a1, b1, a2, b2)
        else:
            f, df = trig2_value(x, a0, a1, b1, a2, b2), _trig2_slope(x, a1, b1, a2, b2)
        if f == 0.0:
            return x
        if (f > 0.0) == (g_lo > 0.0):
            lo = x
        else:
            hi = x
        step = f / df if df != 0.0 else math.inf
        x_new = x - step
        if not (lo < x_new < hi) or abs(step) > 0.5 * abs(dx_old):
            x_new = 0.5 * (lo + hi)
            step = x - x_new
        dx_old = step
        x = x_new
        if abs(step) <= TRIG2_TOL or hi - lo <= TRIG2_TOL:
            return x
    return x


@nb.njit(cache=True, inline="always")
def _store(r, n, x):
    """``r`` with ``x`` in place ``n`` (at most four roots are kept), and ``n + 1``."""
    if n == 0:
        return (x, r[1], r[2], r[3]), 1
    if n == 1:
        return (r[0], x, r[2], r[3]), 2
    if n == 2:
        return (r[0], r[1], x, r[3]), 3
    if n == 3:
        return (r[0], r[1], r[2], x), 4
    return r, n


#: Cells of the scan of :func:`trig2_roots` over one turn.
TRIG2_CELLS = 32
#: ``cos θ_k, sin θ_k`` of the scan's cell ends ``θ_k = −π + 2πk/TRIG2_CELLS`` (constants
#: of the compiled code).
TRIG2_SCAN = np.array(
    [
        [math.cos(-math.pi + 2.0 * math.pi * k / TRIG2_CELLS) for k in range(TRIG2_CELLS + 1)],
        [math.sin(-math.pi + 2.0 * math.pi * k / TRIG2_CELLS) for k in range(TRIG2_CELLS + 1)],
    ]
)


@nb.njit(cache=True, inline="always")
def _scan_point(k, a0, a1, b1, a2, b2):
    """``g`` and ``g'`` at the scan's ``k``-th cell end, from the tabulated cosine and sine."""
    c, s = TRIG2_SCAN[0, k], TRIG2_SCAN[1, k]
    c2, s2 = c * c - s * s, 2.0 * s * c
    return (
        a0 + a1 * c + b1 * s + a2 * c2 + b2 * s2,
        -a1 * s + b1 * c - 2.0 * a2 * s2 + 2.0 * b2 * c2,
    )


@nb.njit(cache=True)
def trig2_roots(
    a0: float, a1: float, b1: float, a2: float, b2: float
) -> tuple[int, tuple[float, float, float, float]]:
    """The real roots ``θ`` in ``[−π, π)`` of ``g(θ) = a0 + a1 cos θ + b1 sin θ + a2 cos 2θ
    + b2 sin 2θ`` (at most four: it is a quartic in ``tan(θ/2)``).

    A scan of :data:`TRIG2_CELLS` equal cells: a cell whose ends differ in sign holds a
    root; a cell without a change of sign whose slope changes sign holds an extremum, and
    two roots when the extremum crosses zero. Each root is refined in its bracket by
    safeguarded Newton to the last bit. A double root (a tangency) is found once when the
    extremum is exactly zero, else as two close roots or none, as the numbers fall. Roots
    are missed only where two extrema share one cell (11°), i.e. in a near-degenerate
    polynomial. Allocation-free (a controller calls it once a period).

    Parameters
    ----------
    a0, a1, b1, a2, b2 : float
        Coefficients.

    Returns
    -------
    n : int
        Number of roots.
    roots : tuple of 4 float
        The roots (rad) in the first ``n`` places, increasing; NaN after them.
    """
    r = (math.nan, math.nan, math.nan, math.nan)
    n = 0
    h = 2.0 * math.pi / TRIG2_CELLS
    lo = -math.pi
    g_lo, s_lo = _scan_point(0, a0, a1, b1, a2, b2)
    for k in range(TRIG2_CELLS):
        hi = -math.pi + (k + 1) * h
        g_hi, s_hi = _scan_point(k + 1, a0, a1, b1, a2, b2)
        if g_lo == 0.0:
            r, n = _store(r, n, lo)
        elif (g_lo > 0.0) != (g_hi > 0.0) and g_hi != 0.0:
            r, n = _store(r, n, _bracketed_root(lo, hi, g_lo, a0, a1, b1, a2, b2, False))
        elif (s_lo > 0.0) != (s_hi > 0.0) and g_hi != 0.0:
            x = _bracketed_root(lo, hi, s_lo, a0, a1, b1, a2, b2, True)
            g_x = trig2_value(x, a0, a1, b1, a2, b2)
            if g_x == 0.0:
                r, n = _store(r, n, x)
            elif (g_x > 0.0) != (g_lo > 0.0):
                r, n = _store(r, n, _bracketed_root(lo, x, g_lo, a0, a1, b1, a2, b2, False))
                r, n = _store(r, n, _bracketed_root(x, hi, g_x, a0, a1, b1, a2, b2, False))
        lo, g_lo, s_lo = hi, g_hi, s_hi
    return n, r
