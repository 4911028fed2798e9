"""Constraint geometry of the constrained MPC in the rotor (dq) frame, as pure functions.

Voltage: the SVM hexagon of a two-level inverter with DC link ``V_dc`` (docs/model.md, "Inverter and
modulation"; :func:`pmsmlab.plant.svm.limit_to_hexagon`) has its vertices at ``2 V_dc/3`` on the
phase axes (αβ angles ``0, π/3, ..., 5π/3``) and its edges at distance ``V_dc/√3`` with outward
normals ``n_m = [cos a_m, sin a_m]``, ``a_m = π/6 + m π/3``. A dq command ``u``
turned into αβ at the angle ``θ`` by :func:`pmsmlab.plant.transforms.inverse_park`
(``v_αβ = T(θ) u``, ``T(θ) = [[sin θ, cos θ], [−cos θ, sin θ]]``) lies inside iff::

    n_mᵀ T(θ) u = sin(θ − a_m) u_d + cos(θ − a_m) u_q  <=  (1 − margin) V_dc/√3,  m = 0..5.

Current: ``|i_dq| <= I_max`` is replaced by the regular polygon with ``n_sides`` sides
inscribed in the circle (vertices on it, so the polygon is inside: conservative, never
optimistic), rows ``c_m = [cos b_m, sin b_m]``, ``b_m = 2π m / n_sides``, and the bound
``I_max cos(π / n_sides)`` (0.966 I_max for 12 sides).
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Outward normal angles of the SVM hexagon's edges in αβ (rad).
HEX_NORMAL_ANGLES = np.array([math.pi / 6 + m * math.pi / 3 for m in range(6)])


@numba.njit(cache=True)
def hexagon_rows(theta: float, out: np.ndarray) -> None:
    """The six rows ``n_mᵀ T(θ)`` of the hexagon constraint in dq at angle ``θ``, in place.

    Parameters
    ----------
    theta : float
        Electrical angle (rad) at which the modulator turns the command into αβ.
    out : numpy.ndarray, shape (6, 2)
        Filled with ``[sin(θ − a_m), cos(θ − a_m)]``; ``out @ u <= (1 − margin) V_dc/√3``
        is the hexagon.
    """
    for m in range(6):
        a = math.pi / 6.0 + m * math.pi / 3.0
        out[m, 0] = math.sin(theta - a)
        out[m, 1] = math.cos(theta - a)


def hexagon_bound(V_dc: float, margin: float = 0.0) -> float:
    """Right-hand side ``(1 − margin) V_dc/√3`` (V) of the hexagon rows.

    Parameters
    ----------
    V_dc : float
        DC-link voltage (V).
    margin : float
        Relative tightening in ``[0, 1)``.

    Returns
    -------
    float
        The edge distance of the (tightened) hexagon (V).
    """
    return (1.0 - margin) * V_dc / math.sqrt(3.0)


def hexagon_use(v_d: np.ndarray, v_q: np.ndarray, theta: np.ndarray, V_dc: float) -> np.ndarray:
    """Fraction of the hexagon a dq command uses: ``max_m n_mᵀ T(θ) u / (V_dc/√3)``.

    1 on the hexagon's edge, > 1 outside (where the modulator scales it back), whatever the
    direction; equal to the phase-voltage span over ``V_dc`` used by the modulator.

    Parameters
    ----------
    v_d, v_q : numpy.ndarray
        Commands (V).
    theta : numpy.ndarray
        Modulator angles (rad).
    V_dc : float
        DC-link voltage (V).

    Returns
    -------
    numpy.ndarray
        The fraction per sample.
    """
    d = np.asarray(theta, dtype=float)[..., None] - HEX_NORMAL_ANGLES
    proj = np.sin(d) * np.asarray(v_d)[..., None] + np.cos(d) * np.asarray(v_q)[..., None]
    return proj.max(axis=-1) / (V_dc / math.sqrt(3.0))


def polygon_rows(n_sides: int) -> np.ndarray:
    """Rows ``c_m = [cos b_m, sin b_m]`` of the inscribed regular polygon (module docstring).

    Parameters
    ----------
    n_sides : int
        Number of sides, >= 3.

    Returns
    -------
    numpy.ndarray, shape (n_sides, 2)
        ``rows @ i_dq <= I_max cos(π/n_sides)`` is the polygon.
    """
    b = 2.0 * math.pi * np.arange(n_sides) / n_sides
    return np.column_stack([np.cos(b), np.sin(b)])


def polygon_bound(I_max: float, n_sides: int) -> float:
    """Right-hand side ``I_max cos(π/n_sides)`` (A) of the polygon rows.

    Parameters
    ----------
    I_max : float
        Radius of the current circle (A).
    n_sides : int
        Number of sides.

    Returns
    -------
    float
        Edge distance (A) of the polygon inscribed in the circle.
    """
    return I_max * math.cos(math.pi / n_sides)
