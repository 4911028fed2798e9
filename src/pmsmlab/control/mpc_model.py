"""The cascade-free MPC of paper section IV as pure, numba-compiled functions (SI units).

Prediction model (eqs. 10-11): the Euler discretization of the dq model at the measured
electrical speed ``ω_r``, state ``x_D = [i_d, i_q, ω_m]``, input ``u_D = [v_d, v_q]``, output
``y = [i_d, ω_m]``. With saliency (``L_d != L_q``, docs/model.md) the model has each axis's
inductance and the torque linearized at the measured currents ``(i_d0, i_q0)``,
``δT_e = 1.5 [(k_e + n_p (L_d − L_q) i_d0) δi_q + n_p (L_d − L_q) i_q0 δi_d]``
(:func:`discrete_model_dq`); with ``L_d = L_q`` it is the paper's model, to the bit.
Augmented incremental model (eqs. 12-14), state
``x = [Δi_d, Δi_q, Δω_m, i_d, ω_m]``, input ``Δu = [Δv_d, Δv_q]``. Cost (16) over a prediction
horizon ``N`` and control horizon ``M``; its unconstrained minimizer is eq. (19)::

    ΔU* = (Hᵀ Λ̄ H + Γ̄)⁻¹ Hᵀ Λ̄ (Y_ref − Φ x(k))

with ``H`` (eq. 20) and ``Φ`` (eq. 21). Only the first increment ``Δu(k)`` is applied
(receding horizon).

Weights: ``Λ = diag(λ_id, λ_ω)`` in the order of ``y = [i_d, ω_m]`` (the paper prints
``Λ = diag(λ_ω, λ_id)`` beside ``y = [i_d, ω_m]``; the weights are meant by name, docs/model.md) and
``Γ = diag(γ_vd, γ_vq)``. Stacked vectors are ordered by time, then by component:
``Y_ref = [i_d,ref(k+1), ω_ref(k+1), ..., i_d,ref(k+N), ω_ref(k+N)]`` and
``ΔU = [Δv_d(k), Δv_q(k), ..., Δv_d(k+M−1), Δv_q(k+M−1)]``.

This module builds the matrices explicitly (for inspection, the linear models and the exact
prediction); :mod:`pmsmlab.control.mpc_increment` computes the applied increment per sample
without forming them.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from pmsmlab.errors import ParameterError


@numba.njit(cache=True)
def discrete_model_dq(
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
    """Euler discretization of the dq model with saliency at electrical speed ``w_r`` and
    the torque linearized at ``(i_d0, i_q0)`` (docs/model.md, "Interior PMSM"; eqs. 10, 11).

    Parameters
    ----------
    w_r : float
        Electrical speed ``ω_r = n_p ω_m`` at which ``A_c`` is evaluated (rad/s).
    R, L_d, L_q, J, B_m, k_e : float
        Motor parameters (Ω, H, H, kg m², N m s/rad, N m/A).
    n_p : float
        Pole pairs.
    T_s : float
        Sample period (s).
    i_d0, i_q0 : float
        Currents at which the reluctance torque is linearized (A); they do not enter when
        ``L_d = L_q``.

    Returns
    -------
    A_D : numpy.ndarray, shape (3, 3)
        ``I + T_s A_c`` with ``A_c = [[-R/L_d, ω_r L_q/L_d, 0], [-ω_r L_d/L_q, -R/L_q,
        -k_e/L_q], [1.5 n_p ΔL' i_q0/J, 1.5 (k_e + n_p ΔL' i_d0)/J, -B_m/J]]``,
        ``ΔL' = L_d − L_q``.
    B_D : numpy.ndarray, shape (3, 2)
        ``T_s B_c``, ``B_c = [[1/L_d, 0], [0, 1/L_q], [0, 0]]``.
    C_D : numpy.ndarray, shape (2, 3)
        Picks ``y = [i_d, ω_m]``.
    """
    dL = L_d - L_q
    A_D = np.eye(3)
    A_D[0, 0] -= T_s * R / L_d
    A_D[0, 1] = T_s * w_r * (L_q / L_d)
    A_D[1, 0] = -T_s * w_r * (L_d / L_q)
    A_D[1, 1] -= T_s * R / L_q
    A_D[1, 2] = -T_s * k_e / L_q
    A_D[2, 0] = T_s * 1.5 * n_p * dL * i_q0 / J
    A_D[2, 1] = T_s * 1.5 * (k_e + n_p * dL * i_d0) / J
    A_D[2, 2] -= T_s * B_m / J
    B_D = np.zeros((3, 2))
    B_D[0, 0] = T_s / L_d
    B_D[1, 1] = T_s / L_q
    C_D = np.zeros((2, 3))
    C_D[0, 0] = 1.0
    C_D[1, 2] = 1.0
    return A_D, B_D, C_D


@numba.njit(cache=True)
def discrete_model(
    w_r: float, R: float, L_e: float, J: float, B_m: float, k_e: float, n_p: float, T_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Euler discretization of the dq model at electrical speed ``w_r`` (eqs. 1, 10, 11).

    Parameters
    ----------
    w_r : float
        Electrical speed ``ω_r = n_p ω_m`` at which ``A_c`` is evaluated (rad/s).
    R, L_e, J, B_m, k_e : float
        Motor parameters (Ω, H, kg m², N m s/rad, N m/A).
    n_p : float
        Pole pairs; without saliency ``A_c`` uses only ``w_r``.
    T_s : float
        Sample period (s).

    Returns
    -------
    A_D : numpy.ndarray, shape (3, 3)
        ``I + T_s A_c`` with ``A_c = [[-R/L_e, ω_r, 0], [-ω_r, -R/L_e, -k_e/L_e],
        [0, 1.5 k_e/J, -B_m/J]]``.
    B_D : numpy.ndarray, shape (3, 2)
        ``T_s B_c``, ``B_c = [[1/L_e, 0], [0, 1/L_e], [0, 0]]``.
    C_D : numpy.ndarray, shape (2, 3)
        Picks ``y = [i_d, ω_m]``.
    """
    return discrete_model_dq(w_r, R, L_e, L_e, J, B_m, k_e, n_p, T_s, 0.0, 0.0)


@numba.njit(cache=True)
def augmented_model(
    A_D: np.ndarray, B_D: np.ndarray, C_D: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The incremental model of eqs. (12)-(14).

    Parameters
    ----------
    A_D : numpy.ndarray
        Discrete state matrix (3, 3) of :func:`discrete_model`.
    B_D : numpy.ndarray
        Discrete input matrix (3, 2).
    C_D : numpy.ndarray
        Output matrix (2, 3).

    Returns
    -------
    A : numpy.ndarray, shape (5, 5)
        ``[[A_D, 0], [C_D A_D, I]]``.
    B : numpy.ndarray, shape (5, 2)
        ``[[B_D], [C_D B_D]]``.
    C : numpy.ndarray, shape (2, 5)
        ``[0_{2×3}, I_{2×2}]``; the state is ``x = [Δx_D, y]``.
    """
    A = np.zeros((5, 5))
    A[:3, :3] = A_D
    A[3:, :3] = C_D @ A_D
    A[3, 3] = 1.0
    A[4, 4] = 1.0
    B = np.zeros((5, 2))
    B[:3, :] = B_D
    B[3:, :] = C_D @ B_D
    C = np.zeros((2, 5))
    C[0, 3] = 1.0
    C[1, 4] = 1.0
    return A, B, C


@numba.njit(cache=True)
def prediction_matrices(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, N: int, M: int
) -> tuple[np.ndarray, np.ndarray]:
    """Prediction matrices of eqs. (20), (21): ``Y = Φ x(k) + H ΔU``.

    Parameters
    ----------
    A, B, C : numpy.ndarray
        Augmented model (eq. 14).
    N, M : int
        Prediction and control horizons, ``1 <= M <= N``.

    Returns
    -------
    H : numpy.ndarray, shape (2N, 2M)
        Block ``(i, j)`` (0-based) is ``C A^{i−j} B`` for ``i >= j``, else 0: the first
        block column is ``CB, CAB, ..., CA^{N−1}B`` and the last one ends in
        ``C A^{N−M} B`` (the paper's "CA^{N−M2}B" is this block).
    Phi : numpy.ndarray, shape (2N, 5)
        Blocks ``CA, CA², ..., CA^N``.
    """
    if M < 1 or M > N:
        raise ValueError("prediction_matrices: need 1 <= M <= N")
    n = A.shape[0]
    p = C.shape[0]
    m = B.shape[1]
    H = np.zeros((p * N, m * M))
    Phi = np.zeros((p * N, n))
    CAj = C.copy()  # C A^j, starting at j = 0
    for j in range(N):
        S = CAj @ B  # C A^j B
        for col in range(min(M, N - j)):
            row = j + col
            H[p * row : p * row + p, m * col : m * col + m] = S
        CAj = CAj @ A  # C A^{j+1}
        Phi[p * j : p * j + p, :] = CAj
    return H, Phi


@numba.njit(cache=True)
def mpc_gain(
    H: np.ndarray, lam_id: float, lam_w: float, gam_vd: float, gam_vq: float, N: int
) -> np.ndarray:
    """The unconstrained MPC gain of eq. (19), ``K = (Hᵀ Λ̄ H + Γ̄)⁻¹ Hᵀ Λ̄``.

    Parameters
    ----------
    H : numpy.ndarray, shape (2N, 2M)
        Eq. (20).
    lam_id, lam_w : float
        Weights of the i_d and speed errors: ``Λ = diag(λ_id, λ_ω)`` (eq. 15, ordered like
        ``y``); ``Λ̄ = blockdiag(Λ, ..., Λ)``, N blocks (eq. 17).
    gam_vd, gam_vq : float
        Weights of ``Δv_d`` and ``Δv_q``: ``Γ = diag(γ_vd, γ_vq)``;
        ``Γ̄ = blockdiag(Γ, ..., Γ)``, M blocks (eq. 18).
    N : int
        Prediction horizon (``H`` has ``2N`` rows).

    Returns
    -------
    K : numpy.ndarray, shape (2M, 2N)
        ``ΔU* = K (Y_ref − Φ x(k))``; rows 0-1 give the applied increment.
    """
    twoM = H.shape[1]
    lam = np.empty(2 * N)
    for i in range(N):
        lam[2 * i] = lam_id
        lam[2 * i + 1] = lam_w
    HtL = H.T * lam  # Hᵀ Λ̄ (scales column i of Hᵀ by Λ̄_ii)
    G = HtL @ H
    for a in range(twoM // 2):
        G[2 * a, 2 * a] += gam_vd
        G[2 * a + 1, 2 * a + 1] += gam_vq
    return np.linalg.solve(G, HtL)


def check_hessian(H: np.ndarray, settings: Any) -> None:
    """Refuse weights for which the Hessian ``Hᵀ Λ̄ H + Γ̄`` of eq. (19) is not safely
    positive definite (condition number above 1e12).

    Parameters
    ----------
    H : numpy.ndarray, shape (2N, 2M)
        Eq. (20) (the MPC checks it at ``ω_r = 0``).
    settings : MPCSettings or ConstrainedMPCSettings
        Horizons ``N, M`` and weights ``lam_id, lam_w, gam_vd, gam_vq``.

    Raises
    ------
    ParameterError
        ``mpc.weights``: singular (with the input weights to raise) or ill-conditioned
        (with the weight to lower).
    """
    s = settings
    lam = np.tile([s.lam_id, s.lam_w], s.N)
    gam = np.tile([s.gam_vd, s.gam_vq], s.M)
    eig = np.linalg.eigvalsh(H.T @ (lam[:, None] * H) + np.diag(gam))
    if eig[0] > 1e-12 * max(eig[-1], 1e-300):
        return
    weights = (
        f"N={s.N}, M={s.M}, lam_id={s.lam_id:g}, lam_w={s.lam_w:g}, "
        f"gam_vd={s.gam_vd:g}, gam_vq={s.gam_vq:g}"
    )
    if min(s.gam_vd, s.gam_vq) == 0.0 and not eig[0] > 0.0:
        raise ParameterError(
            "mpc.weights",
            f"the Hessian H'ΛH + Γ of eq. (19) is singular (smallest eigenvalue "
            f"{eig[0]:.3g}) with {weights}: make gam_vd and gam_vq > 0",
        )
    big = "lam_w" if s.lam_w >= s.lam_id else "lam_id"
    raise ParameterError(
        "mpc.weights",
        f"the Hessian H'ΛH + Γ of eq. (19) is ill-conditioned (condition number "
        f"{eig[-1] / max(eig[0], 1e-300):.3g} > 1e12) with {weights}: the weights "
        f"span too many decades; lower {big} or raise gam_vd and gam_vq",
    )
