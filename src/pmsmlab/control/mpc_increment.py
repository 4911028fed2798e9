"""The first increment of the MPC's unconstrained optimum (eq. 19), computed per sample.

:mod:`pmsmlab.control.mpc_model` builds ``H``, ``Φ`` and the gain of eq. (19) as matrices;
the step of the MPC needs only the first increment ``Δu(k) = [Δv_d, Δv_q]``, which
:func:`increment_general` gets from the ``2M × 2M`` normal equations written out term by
term (no ``H`` or gain; Cholesky), :func:`increment_m2` the same for the paper's ``M = 2``
in scalars (the same operations, the same bits, no arrays), and :func:`exact_increment`
by the matrix path on the exact prediction model (:mod:`pmsmlab.control.prediction`).
:func:`first_increment` picks one for an MPC's coefficient record. None raises: a Hessian
that is not positive definite is reported by ``ok = False``.

The tests check each against the matrix formula of eq. (19).
"""

from __future__ import annotations

import numba
import numpy as np

from pmsmlab.control.mpc_model import augmented_model, mpc_gain, prediction_matrices
from pmsmlab.control.prediction import exact_model_dq

#: The branches :func:`first_increment` may take (exact model, Euler with ``M = 2``, Euler
#: in general): all here; :mod:`pmsmlab.control.mpc_variants` drops those an MPC's
#: coefficients never take (:mod:`pmsmlab.variants`).
MAY_EXACT = MAY_M2 = MAY_GENERAL = True


@numba.njit(cache=True, inline="always")
def model_entries(c, w_r, i_d0, i_q0):
    """The entries of ``A_D`` and ``B_D`` (:func:`pmsmlab.control.mpc_model.discrete_model_dq`,
    the same operations) and the weights, from the MPC's coefficient record ``c``
    (:class:`pmsmlab.control.mpc.MPCCoefficients`).

    Parameters
    ----------
    c : record
        The coefficients (``R, L_d, L_q, J, B_m, k_e, n_p, T_s`` and the weights).
    w_r : float
        Electrical speed (rad/s).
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
    R = c.R
    L_d = c.L_d
    J = c.J
    B_m = c.B_m
    k_e = c.k_e
    n_p = c.n_p
    T_s = c.T_s
    L_q = c.L_q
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
    return a, (c.lam_id, c.lam_w, c.gam_vd, c.gam_vq)


@numba.njit(cache=True)
def increment_general(a, w, x, Y_ref, N, M):
    """The first increment of eq. (19) for any ``1 <= M <= N`` without forming ``H``, ``Φ``
    or the gain: with ``S_j = C A^j B`` the Hessian block ``(a, b)`` is
    ``Σ_{i ≥ max(a,b)} S_{i−a}ᵀ Λ S_{i−b}`` (+ ``Γ`` on the diagonal) and the gradient block
    ``a`` is ``Σ_{i ≥ a} S_{i−a}ᵀ Λ r_i`` with ``r_i = Y_ref,i − C A^{i+1} x``; the ``2M × 2M``
    system is solved by Cholesky.

    Parameters
    ----------
    a, w : tuple of float
        The model's entries and the weights (:func:`model_entries`).
    x : tuple of float
        The augmented state ``[Δi_d, Δi_q, Δω_m, i_d, ω_m]`` (eq. 14).
    Y_ref : numpy.ndarray, shape (2N,)
        ``[i_d,ref(k+1), ω_ref(k+1), ..., i_d,ref(k+N), ω_ref(k+N)]``.
    N, M : int
        Horizons.

    Returns
    -------
    dv_d, dv_q : float
        The increment to add to the previous input (V); 0 when ``ok`` is false.
    ok : bool
        False if the Hessian ``Hᵀ Λ̄ H + Γ̄`` is not positive definite (a pivot ``<= 0``,
        found before it divides).
    """
    a_d, a_q, a_dq, a_qd, a_qw, a_wd, a_wq, a_ww, b_d, b_q = a
    lam0, lam1, gam0, gam1 = w
    x0, x1, x2, x3, x4 = x
    # A = [[A_D, 0], [C_D A_D, I]] (eq. 14): rows [a_d, a_dq, 0, 0, 0], [a_qd, a_q, a_qw, 0,
    # 0], [a_wd, a_wq, a_ww, 0, 0], [a_d, a_dq, 0, 1, 0], [a_wd, a_wq, a_ww, 0, 1].
    # Walk P = C A^j: S_j = P B (B has b_d at (0,0), (3,0), b_q at (1,1)), free response
    # P A x. The product P A is written out without A's structural zeros: each entry is the
    # same sum from +0.0 in the same order, and a term P_im · 0 (= ±0 for finite P) leaves a
    # sum that started at +0.0 unchanged, so the bits are those of the full 5 × 5 product.
    S = np.empty((N, 2, 2))
    r = np.empty((N, 2))
    P = np.zeros((2, 5))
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
    g = np.zeros(n)
    G = np.zeros((n, n))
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
            return 0.0, 0.0, False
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
    return g[0], g[1], True


@numba.njit(cache=True, inline="always")
def increment_m2(a, w, x, Y_ref, N):
    """:func:`increment_general` for ``M = 2``, ``N >= 2`` (the paper's control horizon), in
    scalars: the same floating-point operations in the same order (the same bits), laid
    out without its arrays.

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
        ``A_D`` and ``B_D`` (:func:`model_entries`).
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
        divides).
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


@numba.njit(cache=True)
def exact_increment(c, w_r, x_aug, Y_ref, i_q0):
    """The first increment of eq. (19) on the exact one-period model
    (:func:`pmsmlab.control.prediction.exact_model_dq` at ``w_r`` and the currents
    ``(x_aug[3], i_q0)``) by the matrix path: augmented model (eq. 14), ``H, Φ`` (eqs.
    20-21), the gain (eq. 19), ``Δu = K[:2] (Y_ref − Φ x)``.

    Parameters
    ----------
    c : record
        The MPC's coefficients (:func:`model_entries`), with the horizons ``N, M``.
    w_r : float
        Electrical speed (rad/s).
    x_aug : numpy.ndarray, shape (5,)
        The augmented state (eq. 14).
    Y_ref : numpy.ndarray, shape (2N,)
        Stacked references.
    i_q0 : float
        q current of the torque linearization (A).

    Returns
    -------
    dv_d, dv_q : float
        The increment (V).
    ok : bool
        True (the gain's linear solve refuses a singular Hessian by raising).
    """
    A_D, B_D, C_D = exact_model_dq(
        w_r, c.R, c.L_d, c.L_q, c.J, c.B_m, c.k_e, c.n_p, c.T_s, x_aug[3], i_q0
    )
    A, B, C = augmented_model(A_D, B_D, C_D)
    H, Phi = prediction_matrices(A, B, C, c.N, c.M)
    K = mpc_gain(H, c.lam_id, c.lam_w, c.gam_vd, c.gam_vq, c.N)
    r = Y_ref - Phi @ x_aug
    du = np.ascontiguousarray(K[:2]) @ r
    return du[0], du[1], True


@numba.njit(cache=True, inline="always")
def first_increment(c, w_r, x, Y_ref, i_q0):
    """The applied increment of eq. (19) for the MPC with coefficients ``c``: the exact
    model's (:func:`exact_increment`) if ``c.exact``, else the Euler model's
    (:func:`increment_m2` for ``M = 2, N >= 2``, else :func:`increment_general`), the
    torque linearized at ``(x[3], i_q0)`` with saliency.

    Parameters
    ----------
    c : record
        The MPC's coefficients.
    w_r : float
        Measured electrical speed ``n_p ω_m`` (rad/s).
    x : tuple of float
        The augmented state (eq. 14).
    Y_ref : numpy.ndarray, shape (2N,)
        Stacked references.
    i_q0 : float
        Measured q current (A).

    Returns
    -------
    dv_d, dv_q : float
        The increment (V).
    ok : bool
        False if the Hessian is not positive definite.
    """
    if MAY_EXACT and c.exact:
        x_aug = np.empty(5)
        x_aug[0], x_aug[1], x_aug[2], x_aug[3], x_aug[4] = x
        return exact_increment(c, w_r, x_aug, Y_ref, i_q0)
    a, w = model_entries(c, w_r, x[3], i_q0)
    if MAY_M2 and c.M == 2 and c.N >= 2:
        return increment_m2(a, w, x, Y_ref, c.N)
    if MAY_GENERAL:
        return increment_general(a, w, x, Y_ref, c.N, c.M)
    return 0.0, 0.0, False  # not reached: a variant keeps the branch its record takes
