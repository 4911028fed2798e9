"""Symmetric space-vector modulation of a two-level bridge (docs/model.md, "Inverter and
modulation").

One carrier period per control period. The pattern is centred: all phases low at the
period start (the centre of the 000 zero vector, where the engine samples), all high at the
middle (111), with the two active vectors between, mirrored — seven intervals. This is
min–max zero-sequence injection compared with a symmetric triangle carrier.

Overmodulation: a command outside the hexagon (phase-reference span ``max − min > V_dc``)
is projected onto it with the least phase error: its angle kept, the vector shortened by
``V_dc / span`` (the span is the hexagon's gauge, so the scaled vector lies on its edge, at
``(V_dc/√3)/cos(θ mod 60° − 30°)`` from the centre), and flagged. Every model of the bridge
applies the projection: the seven intervals' mean voltage is the projected vector, and the
average model integrates it (tests/plant/test_overmodulation.py).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from pmsmlab.plant.transforms import clarke, inverse_clarke


@nb.njit(cache=True)
def limit_to_hexagon(v_alpha: float, v_beta: float, V_dc: float) -> tuple[float, float, bool]:
    """Project an αβ voltage (V) onto the SVM hexagon if it lies outside: its angle kept,
    shortened by ``V_dc/span`` onto the edge (the projection of least phase error).

    Returns ``(v_alpha, v_beta, limited)``.

    Parameters
    ----------
    v_alpha : float
        α voltage (V).
    v_beta : float
        β voltage (V).
    V_dc : float
        DC-link voltage (V).
    """
    v_a, v_b, v_c = inverse_clarke(v_alpha, v_beta)
    span = max(v_a, v_b, v_c) - min(v_a, v_b, v_c)
    if span > V_dc:
        k = V_dc / span
        return v_alpha * k, v_beta * k, True
    return v_alpha, v_beta, False


@nb.njit(cache=True, inline="always")
def _duties(v_alpha: float, v_beta: float, V_dc: float) -> tuple[float, float, float, bool]:
    """:func:`leg_duties` as scalars ``(d_a, d_b, d_c, limited)`` (no output array)."""
    v_alpha, v_beta, limited = limit_to_hexagon(v_alpha, v_beta, V_dc)
    v = inverse_clarke(v_alpha, v_beta)
    v_0 = -0.5 * (max(v[0], v[1], v[2]) + min(v[0], v[1], v[2]))
    d_a = min(1.0, max(0.0, 0.5 + (v[0] + v_0) / V_dc))
    d_b = min(1.0, max(0.0, 0.5 + (v[1] + v_0) / V_dc))
    d_c = min(1.0, max(0.0, 0.5 + (v[2] + v_0) / V_dc))
    return d_a, d_b, d_c, limited


@nb.njit(cache=True)
def leg_duties(v_alpha: float, v_beta: float, V_dc: float, duty: np.ndarray) -> bool:
    """Duty of each leg (0..1) for an αβ command (V): min–max zero-sequence injection,
    ``d_x = ½ + (v_x + v_0)/V_dc``, ``v_0 = −½ (max + min)``, after limiting to the hexagon.

    Parameters
    ----------
    v_alpha, v_beta : float
        Commanded stationary-frame voltage (V).
    V_dc : float
        DC-link voltage (V).
    duty : numpy.ndarray
        Output, shape (3,): duties of legs a, b, c; leg x is high during
        ``[½(1 − d_x) T_s, ½(1 + d_x) T_s]``.

    Returns
    -------
    bool
        True if the command was limited to the hexagon.
    """
    duty[0], duty[1], duty[2], limited = _duties(v_alpha, v_beta, V_dc)
    return limited


@nb.njit(cache=True, inline="always")
def _active_vector(on_a: float, on_b: float, on_c: float, V_dc: float) -> tuple[float, float]:
    """αβ phase-to-neutral voltage (V) of the bridge with legs ``on_x`` (1.0 high, 0.0 low)."""
    mean = (on_a + on_b + on_c) / 3.0
    return clarke(V_dc * (on_a - mean), V_dc * (on_b - mean), V_dc * (on_c - mean))


@nb.njit(cache=True, inline="always")
def svm_period(v_alpha: float, v_beta: float, V_dc: float, T_s: float):
    """The seven intervals of one symmetric SVM period as scalars (no array: the kernel's
    period allocates nothing).

    Parameters
    ----------
    v_alpha, v_beta : float
        Commanded stationary-frame voltage (V), held over the period.
    V_dc : float
        DC-link voltage (V).
    T_s : float
        Switching period (s).

    Returns
    -------
    limited : bool
        True if the command was limited to the hexagon.
    edges : tuple of 8 float
        Interval boundaries (s), ``0`` to ``T_s``; interval ``i`` lasts ``edges[i+1] −
        edges[i]``.
    v_a, v_b : tuple of 7 float
        The α and β voltage in each interval (V): zero, the first active vector (the leg
        on longest high), the second (two legs high), zero, the second, the first, zero.
    """
    d_a, d_b, d_c, limited = _duties(v_alpha, v_beta, V_dc)
    # legs ordered by duty, longest first; equal duties keep the leg order (a stable sort,
    # as numpy's argsort of three values)
    i0, i1, i2 = 0, 1, 2
    k0, k1, k2 = d_a, d_b, d_c
    if k1 > k0:
        i0, i1, k0, k1 = i1, i0, k1, k0
    if k2 > k1:
        i1, i2, k1, k2 = i2, i1, k2, k1
        if k1 > k0:
            i0, i1, k0, k1 = i1, i0, k1, k0
    edges = (
        0.0,
        0.5 * (1.0 - k0) * T_s,
        0.5 * (1.0 - k1) * T_s,
        0.5 * (1.0 - k2) * T_s,
        0.5 * (1.0 + k2) * T_s,
        0.5 * (1.0 + k1) * T_s,
        0.5 * (1.0 + k0) * T_s,
        T_s,
    )
    # one leg high (the first by rank), then two (the first two by rank)
    a1, b1 = _active_vector(
        1.0 if i0 == 0 else 0.0, 1.0 if i0 == 1 else 0.0, 1.0 if i0 == 2 else 0.0, V_dc
    )
    a2, b2 = _active_vector(
        0.0 if i2 == 0 else 1.0, 0.0 if i2 == 1 else 1.0, 0.0 if i2 == 2 else 1.0, V_dc
    )
    z_a, z_b = _active_vector(0.0, 0.0, 0.0, V_dc)
    f_a, f_b = _active_vector(1.0, 1.0, 1.0, V_dc)
    return limited, edges, (z_a, a1, a2, f_a, a2, a1, z_a), (z_b, b1, b2, f_b, b2, b1, z_b)


@nb.njit(cache=True)
def switching_intervals(
    v_alpha: float, v_beta: float, V_dc: float, T_s: float, dt: np.ndarray, v_ab: np.ndarray
) -> bool:
    """The seven intervals of one symmetric SVM period (:func:`svm_period` into arrays).

    Parameters
    ----------
    v_alpha, v_beta : float
        Commanded stationary-frame voltage (V), held over the period.
    V_dc : float
        DC-link voltage (V).
    T_s : float
        Switching period (s).
    dt : numpy.ndarray
        Output, shape (7,): interval durations (s), summing to ``T_s``.
    v_ab : numpy.ndarray
        Output, shape (7, 2): the αβ phase-to-neutral voltage in each interval (V).

    Returns
    -------
    bool
        True if the command was limited to the hexagon.
    """
    limited, edges, v_a, v_b = svm_period(v_alpha, v_beta, V_dc, T_s)
    for i in range(7):
        dt[i] = edges[i + 1] - edges[i]
        v_ab[i, 0] = v_a[i]
        v_ab[i, 1] = v_b[i]
    return limited
