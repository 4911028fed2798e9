"""Symmetric space-vector modulation of a two-level bridge (model.md, "Inverter").

One carrier period per control period. The pattern is centred: all phases low at the
period start (the centre of the 000 zero vector, where the engine samples), all high at the
middle (111), with the two active vectors between, mirrored — seven intervals. This is
min–max zero-sequence injection compared with a symmetric triangle carrier.

A command outside the hexagon (phase-reference span ``max − min > V_dc``) is scaled back
onto it with its angle kept, and flagged.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from pmsmlab.plant.transforms import clarke, inverse_clarke


@nb.njit(cache=True)
def limit_to_hexagon(v_alpha: float, v_beta: float, V_dc: float) -> tuple[float, float, bool]:
    """Scale an αβ voltage (V) onto the SVM hexagon if it lies outside, keeping its angle.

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
    v_alpha, v_beta, limited = limit_to_hexagon(v_alpha, v_beta, V_dc)
    v = inverse_clarke(v_alpha, v_beta)
    v_0 = -0.5 * (max(v[0], v[1], v[2]) + min(v[0], v[1], v[2]))
    for x in range(3):
        d = 0.5 + (v[x] + v_0) / V_dc
        duty[x] = min(1.0, max(0.0, d))
    return limited


@nb.njit(cache=True)
def switching_intervals(
    v_alpha: float, v_beta: float, V_dc: float, T_s: float, dt: np.ndarray, v_ab: np.ndarray
) -> bool:
    """The seven intervals of one symmetric SVM period.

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
    duty = np.empty(3)
    limited = leg_duties(v_alpha, v_beta, V_dc, duty)
    order = np.argsort(-duty)  # phase that is on longest first
    d_hi, d_mid, d_lo = duty[order[0]], duty[order[1]], duty[order[2]]
    edges = (
        0.0,
        0.5 * (1.0 - d_hi) * T_s,
        0.5 * (1.0 - d_mid) * T_s,
        0.5 * (1.0 - d_lo) * T_s,
        0.5 * (1.0 + d_lo) * T_s,
        0.5 * (1.0 + d_mid) * T_s,
        0.5 * (1.0 + d_hi) * T_s,
        T_s,
    )
    # number of phases on (by rank) in each interval: 0,1,2,3,2,1,0
    n_on = (0, 1, 2, 3, 2, 1, 0)
    for i in range(7):
        dt[i] = edges[i + 1] - edges[i]
        s = np.zeros(3)
        for r in range(n_on[i]):
            s[order[r]] = 1.0
        mean = (s[0] + s[1] + s[2]) / 3.0
        a, b = clarke(V_dc * (s[0] - mean), V_dc * (s[1] - mean), V_dc * (s[2] - mean))
        v_ab[i, 0] = a
        v_ab[i, 1] = b
    return limited
