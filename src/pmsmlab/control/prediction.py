"""Exact (zero-order-hold) prediction model of the dq motor at the measured speed.

The paper's MPC predicts with the Euler model ``A_D = I + T_s A_c(ω_r)``, ``B_D = T_s B_c``
(eqs. 10-11, :func:`pmsmlab.control.mpc_model.discrete_model`), whose error grows with
``ω_r T_s`` (0.6 rad per period at 25 rad/s with 24 pole pairs). This module gives the exact
discretization of the same linear model, speed frozen at the measured ``ω_r``, of what the
inverter really does over one period: it holds the command constant in the *stationary*
frame, turned at the middle of the period (``θ_e + ω_r T_s/2``, see
:func:`pmsmlab.plant.kernel.modulator_angle`), so in the rotor frame the applied voltage
rotates backwards during the period. With ``φ(τ) = ω_r (τ − T_s/2)`` and the paper's Park
convention (:mod:`pmsmlab.plant.transforms`)::

    v_dq(τ) = Rot(φ(τ)) u,     Rot(φ) = [[cos φ, sin φ], [−sin φ, cos φ]],
    dv_dq/dτ = Ω v_dq,          Ω = ω_r [[0, 1], [−1, 0]],   v_dq(0) = Rot(−ω_r T_s/2) u.

The state and the rotating voltage together are linear and time-invariant::

    d/dτ [x; v] = [[A_c, B_c], [0, Ω]] [x; v]

so with ``exp(T_s [[A_c, B_c], [0, Ω]]) = [[Φ, Γ₁], [0, ·]]`` the exact one-period map is::

    x(k+1) = A_D x(k) + B_D u(k),   A_D = Φ = e^{A_c T_s},   B_D = Γ₁ Rot(−ω_r T_s/2).

To first order in ``T_s`` this is the Euler model. The matrix exponential of the 5×5
augmented matrix is computed by scaling and squaring with a Taylor series (compiled, so it
can run every sample); the tests check it against ``scipy.linalg.expm`` and against a
tight-tolerance ODE integration of the rotating-voltage model.

With a computation delay the command is applied one (or ``n_delay``) period later, again
turned at the middle of the period in which it is applied, so the same map holds for the
applied input.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def continuous_matrix(
    w_r: float,
    R: float,
    L_d: float,
    L_q: float,
    J: float,
    B_m: float,
    k_e: float,
    n_p: float = 1.0,
    i_d0: float = 0.0,
    i_q0: float = 0.0,
) -> np.ndarray:
    """The 5×5 generator ``[[A_c(ω_r), B_c], [0, Ω(ω_r)]]`` of state and rotating voltage.

    Parameters
    ----------
    w_r : float
        Electrical speed (rad/s), frozen over the period.
    R, L_d, L_q, J, B_m, k_e : float
        Motor parameters (Ω, H, H, kg m², N m s/rad, N m/A); ``L_d = L_q = L_e`` for the
        paper's surface motor.
    n_p : float
        Pole pairs (enter only the reluctance torque).
    i_d0, i_q0 : float
        Currents at which the reluctance torque is linearized (A; docs/model.md, "Interior
        PMSM"); they do not enter when ``L_d = L_q``.

    Returns
    -------
    numpy.ndarray, shape (5, 5)
        Rows/columns ``[i_d, i_q, ω_m, v_d, v_q]``; ``A_c`` as in
        :func:`pmsmlab.control.mpc_model.discrete_model_dq` (eq. 1 when ``L_d = L_q``),
        ``B_c = diag(1/L_d, 1/L_q)`` on the currents, ``Ω = ω_r [[0, 1], [−1, 0]]``.
    """
    dL = L_d - L_q
    Mc = np.zeros((5, 5))
    Mc[0, 0] = -R / L_d
    Mc[0, 1] = w_r * (L_q / L_d)
    Mc[1, 0] = -w_r * (L_d / L_q)
    Mc[1, 1] = -R / L_q
    Mc[1, 2] = -k_e / L_q
    Mc[2, 0] = 1.5 * n_p * dL * i_q0 / J
    Mc[2, 1] = 1.5 * (k_e + n_p * dL * i_d0) / J
    Mc[2, 2] = -B_m / J
    Mc[0, 3] = 1.0 / L_d
    Mc[1, 4] = 1.0 / L_q
    Mc[3, 4] = w_r
    Mc[4, 3] = -w_r
    return Mc


@numba.njit(cache=True)
def expm_taylor(X: np.ndarray) -> np.ndarray:
    """``exp(X)`` of a small square matrix by scaling and squaring with a Taylor series.

    ``X`` is scaled by ``2^-s`` so that its 1-norm is at most 1/4, the series is summed to
    order 16 (truncation below ``(1/4)^17/17! < 1e-24`` relative), and the result is squared
    ``s`` times.

    Parameters
    ----------
    X : numpy.ndarray, shape (n, n)
        Matrix (dimensionless, e.g. ``T_s`` times a generator).

    Returns
    -------
    numpy.ndarray, shape (n, n)
        The matrix exponential.
    """
    n = X.shape[0]
    norm = 0.0
    for c in range(n):
        col = 0.0
        for r in range(n):
            col += abs(X[r, c])
        norm = max(norm, col)
    s = 0
    if norm > 0.25:
        s = int(math.ceil(math.log2(norm / 0.25)))
    Y = X / (2.0**s)
    E = np.eye(n)
    term = np.eye(n)
    for j in range(1, 17):
        term = term @ Y / j
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


@numba.njit(cache=True)
def exact_model_dq(
    w_r: float,
    R: float,
    L_d: float,
    L_q: float,
    J: float,
    B_m: float,
    k_e: float,
    n_p: float,
    T_s: float,
    i_d0: float,
    i_q0: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact one-period map of the dq model with saliency at electrical speed ``w_r``, the
    torque linearized at ``(i_d0, i_q0)`` (module docstring).

    Same signature and outputs as :func:`pmsmlab.control.mpc_model.discrete_model_dq`, so
    the two are interchangeable in the MPC.

    Parameters
    ----------
    w_r : float
        Measured electrical speed ``ω_r = n_p ω_m`` (rad/s), frozen over the period.
    R, L_d, L_q, J, B_m, k_e : float
        Motor parameters (Ω, H, H, kg m², N m s/rad, N m/A).
    n_p : float
        Pole pairs (enter only the reluctance torque).
    T_s : float
        Sample period (s).
    i_d0, i_q0 : float
        Currents of the torque linearization (A); unused when ``L_d = L_q``.

    Returns
    -------
    A_D : numpy.ndarray, shape (3, 3)
        ``e^{A_c T_s}``.
    B_D : numpy.ndarray, shape (3, 2)
        ``Γ₁ Rot(−ω_r T_s/2)``: the response to a dq command held in the stationary frame
        at the mid-period angle.
    C_D : numpy.ndarray, shape (2, 3)
        Picks ``y = [i_d, ω_m]``.
    """
    E = expm_taylor(T_s * continuous_matrix(w_r, R, L_d, L_q, J, B_m, k_e, n_p, i_d0, i_q0))
    A_D = E[:3, :3].copy()
    G1 = E[:3, 3:]
    h = -0.5 * w_r * T_s
    c = math.cos(h)
    s = math.sin(h)
    B_D = np.empty((3, 2))
    for i in range(3):
        B_D[i, 0] = G1[i, 0] * c - G1[i, 1] * s
        B_D[i, 1] = G1[i, 0] * s + G1[i, 1] * c
    C_D = np.zeros((2, 3))
    C_D[0, 0] = 1.0
    C_D[1, 2] = 1.0
    return A_D, B_D, C_D
