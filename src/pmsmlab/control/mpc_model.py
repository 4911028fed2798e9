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

#: The error of :func:`mpc_increment` when the Hessian is not positive definite.
NOT_POSITIVE_DEFINITE = "mpc_increment: Hessian H'LH + G is not positive definite"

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
    if M == 2 and N >= 2:  # the M = 2 kernel of mpc_increment_into, without work arrays
        return _increment_m2_checked(w_r, params, x_aug, Y_ref, N, i_q0)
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
    if M == 2 and N >= 2:  # the paper's control horizon, written out in scalars
        return _increment_m2_checked(w_r, params, x_aug, Y_ref, N, i_q0)
    a, w = _model_entries(w_r, params, x_aug[3], i_q0)
    x = (x_aug[0], x_aug[1], x_aug[2], x_aug[3], x_aug[4])
    a_d, a_q, a_dq, a_qd, a_qw, a_wd, a_wq, a_ww, b_d, b_q = a
    lam0, lam1, gam0, gam1 = w
    x0, x1, x2, x3, x4 = x
    # A = [[A_D, 0], [C_D A_D, I]] (eq. 14): rows [a_d, a_dq, 0, 0, 0], [a_qd, a_q, a_qw, 0,
    # 0], [a_wd, a_wq, a_ww, 0, 0], [a_d, a_dq, 0, 1, 0], [a_wd, a_wq, a_ww, 0, 1].
    # Walk P = C A^j: S_j = P B (B has b_d at (0,0), (3,0), b_q at (1,1)), free response
    # P A x. The product P A is written out without A's structural zeros: each entry is the
    # same sum from +0.0 in the same order, and a term P_im · 0 (= ±0 for finite P) leaves a
    # sum that started at +0.0 unchanged, so the bits are those of the full 5 × 5 product.
    S, r, P, G, g = work
    for i in range(2):  # loops, not .fill: no call left in the compiled step (see mpc_step)
        for m in range(5):
            P[i, m] = 0.0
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
    for i in range(n):
        g[i] = 0.0
        for m in range(n):
            G[i, m] = 0.0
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
            raise ValueError(NOT_POSITIVE_DEFINITE)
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


@numba.njit(cache=True, inline="always")
def _model_entries(w_r, params, i_d0, i_q0):
    """The entries of ``A_D`` and ``B_D`` (:func:`discrete_model_dq`, the same operations)
    and the weights, from ``params`` of :func:`pack_params`, for :func:`mpc_increment_into`.

    Parameters
    ----------
    w_r : float
        Electrical speed (rad/s).
    params : numpy.ndarray
        As for :func:`mpc_increment`.
    i_d0, i_q0 : float
        Currents at which the reluctance torque is linearized (A).

    Returns
    -------
    a : tuple of float
        ``(a_d, a_q, a_dq, a_qd, a_qw, a_wd, a_wq, a_ww, b_d, b_q)``: ``A_D`` by entry
        (``a_dq`` is row d, column q) and ``B_D = diag(b_d, b_q)`` on the current rows.
    w : tuple of float
        ``(λ_id, λ_ω, γ_vd, γ_vq)``.
    """
    R = params[0]
    L_d = params[1]
    J = params[2]
    B_m = params[3]
    k_e = params[4]
    n_p = params[5]
    T_s = params[6]
    L_q = params[11] if params.shape[0] > 11 else L_d
    dL = L_d - L_q
    a_d = 1.0 - T_s * R / L_d
    a_q = 1.0 - T_s * R / L_q
    a_dq = T_s * w_r * (L_q / L_d)
    a_qd = -T_s * w_r * (L_d / L_q)
    a_qw = -T_s * k_e / L_q
    a_wd = T_s * 1.5 * n_p * dL * i_q0 / J
    a_wq = T_s * 1.5 * (k_e + n_p * dL * i_d0) / J
    a_ww = 1.0 - T_s * B_m / J
    b_d = T_s / L_d
    b_q = T_s / L_q
    a = (a_d, a_q, a_dq, a_qd, a_qw, a_wd, a_wq, a_ww, b_d, b_q)
    return a, (params[7], params[8], params[9], params[10])


@numba.njit(cache=True, inline="always")
def _increment_m2_checked(w_r, params, x_aug, Y_ref, N, i_q0):
    """:func:`mpc_increment` for ``M = 2``, ``N >= 2`` by :func:`_increment_m2`, raising
    its ``ValueError`` when the Hessian is not positive definite."""
    a, w = _model_entries(w_r, params, x_aug[3], i_q0)
    x = (x_aug[0], x_aug[1], x_aug[2], x_aug[3], x_aug[4])
    dv_d, dv_q, ok = _increment_m2(a, w, x, Y_ref, N)
    if not ok:
        raise ValueError(NOT_POSITIVE_DEFINITE)
    return dv_d, dv_q


@numba.njit(cache=True, inline="always")
def _increment_m2(a, w, x, Y_ref, N):
    """The general path of :func:`mpc_increment_into` for ``M = 2``, ``N >= 2``, in
    scalars: the same floating-point operations in the same order (the same bits), laid
    out without the work arrays.

    What is the same and why (each point an identity of IEEE arithmetic, no reordering):

    - ``P = C A^j`` has the constant columns 3, 4 (``[1, 0]`` in row 0, ``[0, 1]`` in row
      1: ``0.0 + 1.0`` and ``0.0 + 0.0`` are exact), so they are literals here; the
      products with them are kept, as in the general path (``1.0 · a`` is exact, ``0.0 ·
      a`` is the same product).
    - ``S_j[1, 0] = b_d (p0 + 0.0)`` is ``b_d p0``: ``p0`` is ``+0.0`` or a sum that began
      at ``+0.0``, never ``−0.0``, and for any other value ``p0 + 0.0 = p0``.
    - ``S_j[i, p] λ_i`` is formed once per ``j`` and reused: each Hessian and gradient term
      is ``(S λ) S'`` or ``(S λ) r`` evaluated left to right, the same product each time.
    - Each Hessian and gradient entry is a sum over ``i`` from ``+0.0`` in increasing ``i``
      (a local here, an array element there). Block ``(1, 1)`` sums the terms
      ``S_{i−1}ᵀ Λ S_{i−1}``, ``i = 1 .. N−1``: those of block ``(0, 0)`` for ``i = 0 ..
      N−2`` in the same order, so it is block ``(0, 0)``'s sum after ``N − 1`` terms. The
      lower triangle of block ``(0, 0)`` is never read by the Cholesky, so it is not formed.
    - The Cholesky factorization and both substitutions for ``n = 4`` are the loops of the
      general path unrolled (the same subtractions in the same order, the same divisions).

    Parameters
    ----------
    a : tuple of float
        ``(a_d, a_q, a_dq, a_qd, a_qw, a_wd, a_wq, a_ww, b_d, b_q)``: the entries of
        ``A_D`` and ``B_D`` as in :func:`mpc_increment_into`.
    w : tuple of float
        ``(λ_id, λ_ω, γ_vd, γ_vq)``.
    x : tuple of float
        The augmented state (eq. 14).
    Y_ref : numpy.ndarray, shape (2N,)
        Reference over the horizon.
    N : int
        Prediction horizon, ``>= 2``.

    Returns
    -------
    dv_d, dv_q : float
        The increment (V); 0 when ``ok`` is false.
    ok : bool
        False if the Hessian is not positive definite (a pivot ``<= 0``, found before it
        divides): the caller raises, so that this function has no raising exit (see
        :func:`pmsmlab.control.mpc_compiled.euler_step`).
    """
    a_d, a_q, a_dq, a_qd, a_qw, a_wd, a_wq, a_ww, b_d, b_q = a
    lam0, lam1, gam0, gam1 = w
    x0, x1, x2, x3, x4 = x
    # P rows: [u0, u1, u2, 1, 0] and [v0, v1, v2, 0, 1].
    u0 = u1 = u2 = 0.0
    v0 = v1 = v2 = 0.0
    # Hessian: h.. the block (0, 0) sums, k.. block (0, 1), e.. block (1, 1); gradient g0..g3.
    h00 = h01 = h11 = 0.0
    e00 = e01 = e11 = 0.0
    k02 = k03 = k12 = k13 = 0.0
    g0 = g1 = g2 = g3 = 0.0
    # S_{j-1} and S_{j-1} Λ of the previous step.
    q00 = q01 = q10 = q11 = 0.0
    t00p = t01p = t10p = t11p = 0.0
    for j in range(N):
        s00 = b_d * (u0 + 1.0)
        s01 = b_q * u1
        s10 = b_d * v0
        s11 = b_q * v1
        u0, u1, u2 = (
            0.0 + u0 * a_d + u1 * a_qd + u2 * a_wd + 1.0 * a_d + 0.0 * a_wd,
            0.0 + u0 * a_dq + u1 * a_q + u2 * a_wq + 1.0 * a_dq + 0.0 * a_wq,
            0.0 + u1 * a_qw + u2 * a_ww + 0.0 * a_ww,
        )
        v0, v1, v2 = (
            0.0 + v0 * a_d + v1 * a_qd + v2 * a_wd + 0.0 * a_d + 1.0 * a_wd,
            0.0 + v0 * a_dq + v1 * a_q + v2 * a_wq + 0.0 * a_dq + 1.0 * a_wq,
            0.0 + v1 * a_qw + v2 * a_ww + 1.0 * a_ww,
        )
        r0 = Y_ref[2 * j] - (0.0 + u0 * x0 + u1 * x1 + u2 * x2 + 1.0 * x3 + 0.0 * x4)
        r1 = Y_ref[2 * j + 1] - (0.0 + v0 * x0 + v1 * x1 + v2 * x2 + 0.0 * x3 + 1.0 * x4)
        t00 = s00 * lam0
        t01 = s01 * lam0
        t10 = s10 * lam1
        t11 = s11 * lam1
        g0 += t00 * r0 + t10 * r1
        g1 += t01 * r0 + t11 * r1
        h00 += t00 * s00 + t10 * s10
        h01 += t00 * s01 + t10 * s11
        h11 += t01 * s01 + t11 * s11
        if j > 0:
            g2 += t00p * r0 + t10p * r1
            g3 += t01p * r0 + t11p * r1
            k02 += t00 * q00 + t10 * q10
            k03 += t00 * q01 + t10 * q11
            k12 += t01 * q00 + t11 * q10
            k13 += t01 * q01 + t11 * q11
        if j == N - 2:
            e00, e01, e11 = h00, h01, h11
        q00, q01, q10, q11 = s00, s01, s10, s11
        t00p, t01p, t10p, t11p = t00, t01, t10, t11
    h00 += gam0
    h11 += gam1
    e00 += gam0
    e11 += gam1
    # Cholesky of [[h00, h01, k02, k03], [., h11, k12, k13], [., ., e00, e01], [., ., ., e11]].
    d = h00
    if not d > 0.0:
        return 0.0, 0.0, False
    l00 = np.sqrt(d)
    l10 = h01 / l00
    l20 = k02 / l00
    l30 = k03 / l00
    d = h11 - l10 * l10
    if not d > 0.0:
        return 0.0, 0.0, False
    l11 = np.sqrt(d)
    l21 = (k12 - l20 * l10) / l11
    l31 = (k13 - l30 * l10) / l11
    d = e00 - l20 * l20 - l21 * l21
    if not d > 0.0:
        return 0.0, 0.0, False
    l22 = np.sqrt(d)
    l32 = (e01 - l30 * l20 - l31 * l21) / l22
    d = e11 - l30 * l30 - l31 * l31 - l32 * l32
    if not d > 0.0:
        return 0.0, 0.0, False
    l33 = np.sqrt(d)
    # Forward then back substitution.
    y0 = g0 / l00
    y1 = (g1 - l10 * y0) / l11
    y2 = (g2 - l20 * y0 - l21 * y1) / l22
    y3 = (g3 - l30 * y0 - l31 * y1 - l32 * y2) / l33
    z3 = y3 / l33
    z2 = (y2 - l32 * z3) / l22
    z1 = (y1 - l21 * z2 - l31 * z3) / l11
    z0 = (y0 - l10 * z1 - l20 * z2 - l30 * z3) / l00
    return z0, z1, True
