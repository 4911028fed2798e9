"""The cascade-free MPC of paper section IV as pure, numba-compiled functions (SI units).

Prediction model (eqs. 10-11): the Euler discretization of the dq model at the measured
electrical speed ``ω_r``, state ``x_D = [i_d, i_q, ω_m]``, input ``u_D = [v_d, v_q]``, output
``y = [i_d, ω_m]``. With saliency (``L_d != L_q``, beyond.md) the model has each axis's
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
``Λ = diag(λ_ω, λ_id)`` beside ``y = [i_d, ω_m]``; the weights are meant by name, model.md) and
``Γ = diag(γ_vd, γ_vq)``. Stacked vectors are ordered by time, then by component:
``Y_ref = [i_d,ref(k+1), ω_ref(k+1), ..., i_d,ref(k+N), ω_ref(k+N)]`` and
``ΔU = [Δv_d(k), Δv_q(k), ..., Δv_d(k+M−1), Δv_q(k+M−1)]``.

:func:`mpc_increment` is the fused per-sample computation; the other functions build the
matrices explicitly, for inspection and for tests.
"""

from __future__ import annotations

import numba
import numpy as np

#: Order of the entries of the ``params`` vector of :func:`mpc_increment`.
PARAMS_ORDER: tuple[str, ...] = (
    "R",
    "L_e",
    "J",
    "B_m",
    "k_e",
    "n_p",
    "T_s",
    "lam_id",
    "lam_w",
    "gam_vd",
    "gam_vq",
    "L_q",
)


def pack_params(
    R: float,
    L_e: float,
    J: float,
    B_m: float,
    k_e: float,
    n_p: float,
    T_s: float,
    lam_id: float,
    lam_w: float,
    gam_vd: float,
    gam_vq: float,
    L_q: float | None = None,
) -> np.ndarray:
    """The ``params`` vector of :func:`mpc_increment`, in :data:`PARAMS_ORDER`.

    Parameters
    ----------
    R, L_e, J, B_m, k_e, n_p, T_s : float
        Motor and period (Ω, H, kg m², N m s/rad, N m/A, -, s); ``L_e`` is ``L_d`` for a
        motor with saliency.
    lam_id, lam_w, gam_vd, gam_vq : float
        Weights (eqs. 15-18).
    L_q : float, optional
        q-axis inductance (H); ``L_e`` when omitted (surface motor).
    """
    return np.array(
        [R, L_e, J, B_m, k_e, n_p, T_s, lam_id, lam_w, gam_vd, gam_vq, L_e if L_q is None else L_q],
        dtype=np.float64,
    )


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
    the torque linearized at ``(i_d0, i_q0)`` (beyond.md, "Motor"; eqs. 10, 11).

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


@numba.njit(cache=True)
def mpc_increment(
    w_r: float,
    params: np.ndarray,
    x_aug: np.ndarray,
    Y_ref: np.ndarray,
    N: int,
    M: int,
    i_q0: float = 0.0,
) -> tuple[float, float]:
    """First optimal increment ``Δu(k) = [Δv_d, Δv_q]`` of eq. (19), gain rebuilt at ``w_r``.

    Equivalent to ``(mpc_gain(H, ...) @ (Y_ref − Phi @ x_aug))[:2]`` with ``A_D, B_D, C_D`` of
    :func:`discrete_model_dq` at ``w_r`` and the measured currents ``(x_aug[3], i_q0)``,
    ``A, B, C`` of :func:`augmented_model` and ``H, Φ`` of
    :func:`prediction_matrices`, but without forming ``H``, ``Φ`` or the gain: with
    ``S_j = C A^j B`` the Hessian block ``(a, b)`` is ``Σ_{i ≥ max(a,b)} S_{i−a}ᵀ Λ S_{i−b}``
    (+ ``Γ`` on the diagonal) and the gradient block ``a`` is ``Σ_{i ≥ a} S_{i−a}ᵀ Λ r_i``
    with ``r_i = Y_ref,i − C A^{i+1} x``. The ``2M × 2M`` system is solved by Cholesky.

    Parameters
    ----------
    w_r : float
        Measured electrical speed ``n_p ω_m`` (rad/s).
    params : numpy.ndarray, shape (12,) or (11,)
        ``[R, L_e, J, B_m, k_e, n_p, T_s, λ_id, λ_ω, γ_vd, γ_vq, L_q]``
        (:func:`pack_params`; ``L_e`` is ``L_d``; without ``L_q``, ``L_q = L_e``).
    x_aug : numpy.ndarray, shape (5,)
        Augmented state ``[Δi_d, Δi_q, Δω_m, i_d, ω_m]`` (eq. 14).
    Y_ref : numpy.ndarray, shape (2N,)
        ``[i_d,ref(k+1), ω_ref(k+1), ..., i_d,ref(k+N), ω_ref(k+N)]``.
    N, M : int
        Horizons, ``1 <= M <= N``.
    i_q0 : float
        Measured q current (A), where the reluctance torque is linearized (with ``i_d0 =
        x_aug[3]``); unused without saliency.

    Returns
    -------
    dv_d, dv_q : float
        The increment to add to the previous input (V).

    Raises
    ------
    ValueError
        The Hessian ``Hᵀ Λ̄ H + Γ̄`` is not positive definite at this ``w_r``.
    """
    return mpc_increment_into(w_r, params, x_aug, Y_ref, N, M, i_q0, increment_work(N, M))


@numba.njit(cache=True)
def increment_work(N: int, M: int):
    """The work arrays of :func:`mpc_increment_into` for horizons ``N, M``: ``S_j`` (N, 2,
    2), the free-response residuals (N, 2), ``P = C A^j`` (2, 5), the Hessian (2M, 2M) and
    the gradient (2M,).

    Parameters
    ----------
    N, M : int
        Horizons, ``1 <= M <= N``.
    """
    n = 2 * M
    return (np.empty((N, 2, 2)), np.empty((N, 2)), np.empty((2, 5)), np.empty((n, n)), np.empty(n))


@numba.njit(cache=True, inline="always")
def mpc_increment_into(w_r, params, x_aug, Y_ref, N, M, i_q0, work):
    """:func:`mpc_increment` in the work arrays ``work`` of :func:`increment_work` (the
    same operations in the same order: the same bits), for a loop that calls it every
    period without allocating.

    Parameters
    ----------
    w_r, params, x_aug, Y_ref, N, M, i_q0
        As for :func:`mpc_increment`.
    work : tuple of numpy.ndarray
        From :func:`increment_work` with the same ``N, M``; overwritten.

    Returns
    -------
    dv_d, dv_q : float
        The increment (V).
    """
    R = params[0]
    L_d = params[1]
    J = params[2]
    B_m = params[3]
    k_e = params[4]
    n_p = params[5]
    T_s = params[6]
    lam0 = params[7]
    lam1 = params[8]
    gam0 = params[9]
    gam1 = params[10]
    L_q = params[11] if params.shape[0] > 11 else L_d
    dL = L_d - L_q
    # A_D entries (discrete_model_dq); B_D = diag(b_d, b_q) on the current rows.
    a_d = 1.0 - T_s * R / L_d
    a_q = 1.0 - T_s * R / L_q
    a_dq = T_s * w_r * (L_q / L_d)
    a_qd = -T_s * w_r * (L_d / L_q)
    a_qw = -T_s * k_e / L_q
    a_wd = T_s * 1.5 * n_p * dL * i_q0 / J
    a_wq = T_s * 1.5 * (k_e + n_p * dL * x_aug[3]) / J
    a_ww = 1.0 - T_s * B_m / J
    b_d = T_s / L_d
    b_q = T_s / L_q
    # A = [[A_D, 0], [C_D A_D, I]] (eq. 14): rows [a_d, a_dq, 0, 0, 0], [a_qd, a_q, a_qw, 0,
    # 0], [a_wd, a_wq, a_ww, 0, 0], [a_d, a_dq, 0, 1, 0], [a_wd, a_wq, a_ww, 0, 1].
    # Walk P = C A^j: S_j = P B (B has b_d at (0,0), (3,0), b_q at (1,1)), free response
    # P A x. The product P A is written out without A's structural zeros: each entry is the
    # same sum from +0.0 in the same order, and a term P_im · 0 (= ±0 for finite P) leaves a
    # sum that started at +0.0 unchanged, so the bits are those of the full 5 × 5 product.
    x0, x1, x2, x3, x4 = x_aug[0], x_aug[1], x_aug[2], x_aug[3], x_aug[4]
    S, r, P, G, g = work
    P.fill(0.0)
    P[0, 3] = 1.0
    P[1, 4] = 1.0
    for j in range(N):
        for i in range(2):
            p0, p1, p2, p3, p4 = P[i, 0], P[i, 1], P[i, 2], P[i, 3], P[i, 4]
            S[j, i, 0] = b_d * (p0 + p3)
            S[j, i, 1] = b_q * p1
            p0, p1, p2, p3, p4 = (
                0.0 + p0 * a_d + p1 * a_qd + p2 * a_wd + p3 * a_d + p4 * a_wd,
                0.0 + p0 * a_dq + p1 * a_q + p2 * a_wq + p3 * a_dq + p4 * a_wq,
                0.0 + p1 * a_qw + p2 * a_ww + p4 * a_ww,
                0.0 + p3,
                0.0 + p4,
            )
            P[i, 0], P[i, 1], P[i, 2], P[i, 3], P[i, 4] = p0, p1, p2, p3, p4
            acc = 0.0 + p0 * x0 + p1 * x1 + p2 * x2 + p3 * x3 + p4 * x4
            r[j, i] = Y_ref[2 * j + i] - acc
    # Hessian G and gradient g of the 2M unknowns.
    n = 2 * M
    G.fill(0.0)
    g.fill(0.0)
    for a in range(M):
        for i in range(a, N):
            Sa = i - a
            for p in range(2):
                g[2 * a + p] += S[Sa, 0, p] * lam0 * r[i, 0] + S[Sa, 1, p] * lam1 * r[i, 1]
        for bb in range(a, M):
            for i in range(bb, N):
                Sa = i - a
                Sb = i - bb
                for p in range(2):
                    for q in range(2):
                        G[2 * a + p, 2 * bb + q] += (
                            S[Sa, 0, p] * lam0 * S[Sb, 0, q] + S[Sa, 1, p] * lam1 * S[Sb, 1, q]
                        )
        G[2 * a, 2 * a] += gam0
        G[2 * a + 1, 2 * a + 1] += gam1
    # Cholesky G = L Lᵀ on the upper triangle just filled (L stored in the lower one).
    for j in range(n):
        d = G[j, j]
        for m in range(j):
            d -= G[j, m] * G[j, m]
        if not d > 0.0:
            raise ValueError("mpc_increment: Hessian H'LH + G is not positive definite")
        d = np.sqrt(d)
        G[j, j] = d
        for i in range(j + 1, n):
            s = G[j, i]
            for m in range(j):
                s -= G[i, m] * G[j, m]
            G[i, j] = s / d
    # Forward then back substitution.
    for i in range(n):
        s = g[i]
        for m in range(i):
            s -= G[i, m] * g[m]
        g[i] = s / G[i, i]
    for i in range(n - 1, -1, -1):
        s = g[i]
        for m in range(i + 1, n):
            s -= G[m, i] * g[m]
        g[i] = s / G[i, i]
    return g[0], g[1]
