"""The dense QP of the constrained MPC: its constant data, and its per-sample build by one
compiled function (:func:`build_qp`).

Decision vector ``z = [s, ΔU]``: one slack ``s >= 0`` (A) of the current limit, then the
paper's ``ΔU = [Δv_d(k), Δv_q(k), ..., Δv_d(k+M−1), Δv_q(k+M−1)]`` (V). With the augmented
model ``A, B`` (eq. 14) and the start state ``x₀`` (the measured augmented state, or its
prediction across the computation delay), the predictions over the horizon are::

    x(l) = A^l x₀ + Σ_{i < min(l, M)} A^{l−1−i} B Δu_i,           l = 1..N
    y(l) = [x(l)]_{3:5} = Φ_l x₀ + H_l ΔU                          (eqs. 20, 21)
    i(l) = i₀ + Σ_{m=1..l} [x(m)]_{0:2} = i_free(l) + C_l ΔU        (the Δ states summed)

so the currents are predicted by the same incremental, offset-free model as the outputs.
Cost: the paper's eq. (16), written as ``½ zᵀ G z + fᵀ z``::

    G = blockdiag(ρ_q, Hᵀ Λ̄ H + Γ̄),   f = [ρ_l, −Hᵀ Λ̄ (Y_ref − Φ x₀)]

(half the paper's ``J``, plus ``½ ρ_q s² + ρ_l s``). Constraints, ``A_c z <= b``:

- voltage, ``j = 0..M−1``: ``R_hex(θ_j) (u_prev + Σ_{i<=j} Δu_i) <= V_b`` with ``θ_j =
  θ₀ + j Δθ`` (six rows each, :func:`pmsmlab.control.constraints.hexagon_rows`);
- current, ``l = 1..N``: ``c_m · (i_free(l) + C_l ΔU) − s <= I_b`` (polygon rows ``c_m``).

Simple bounds (DAQP's convention: the first entries of the bound vectors bound the first
variables): ``0 <= s``, ``ΔU`` free.

The constant data (:class:`QPConstants`): the weights, the hexagon's and the polygon's
bounds, and the largest QP a controller may set up (:func:`check_size`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np

from pmsmlab.control.constraints import (
    HEX_NORMAL_ANGLES,
    hexagon_bound,
    polygon_bound,
    polygon_rows,
)
from pmsmlab.errors import ParameterError

#: DAQP's infinity.
INF = 1e30
#: Largest QP this controller hands to DAQP per sample (variables, constraint rows).
MAX_QP_VARIABLES = 41
MAX_QP_ROWS = 1000
#: Default weights of the current slack, in the units of half the paper's cost (eq. 16):
#: quadratic (per A²) and linear (per A, the exact-penalty part).
RHO_Q = 1e4
RHO_L = 1e5
#: ``cos``, ``sin`` of the hexagon's edge normal angles (the rows of
#: :func:`pmsmlab.control.constraints.hexagon_rows`, rotated by the angle).
_HEX_COS = np.cos(HEX_NORMAL_ANGLES)
_HEX_SIN = np.sin(HEX_NORMAL_ANGLES)


def check_size(N: int, M: int, n_sides: int) -> None:
    """Refuse a QP larger than :data:`MAX_QP_VARIABLES` variables or :data:`MAX_QP_ROWS`
    constraint rows (``2M + 1`` variables, ``6M + n_sides N`` rows).

    Parameters
    ----------
    N, M : int
        Prediction and control horizons (samples).
    n_sides : int
        Sides of the current polygon.

    Raises
    ------
    ParameterError
        ``mpc.M`` (too many variables) or ``mpc.N`` (too many rows).
    """
    nz = 2 * M + 1
    rows = 6 * M + n_sides * N
    if nz > MAX_QP_VARIABLES or rows > MAX_QP_ROWS:
        raise ParameterError(
            "mpc.M" if nz > MAX_QP_VARIABLES else "mpc.N",
            f"the QP would have {nz} variables and {rows} constraint rows (N={N}, M={M}); "
            f"this controller supports at most {MAX_QP_VARIABLES} and {MAX_QP_ROWS} "
            f"(M <= {(MAX_QP_VARIABLES - 1) // 2}) per sample",
        )


class QPConstants(NamedTuple):
    """The constant data of the constrained MPC's QP (module docstring): the weights
    ``[λ_id, λ_ω, γ_vd, γ_vq, ρ_q, ρ_l]``, the hexagon's edge distance ``hex_b`` (V, a
    hair inside ``(1 − margin) V_dc/√3`` so a solution on an edge stays inside), the
    inscribed current polygon's unit normals ``poly`` (``n_sides × 2``) and its bound
    ``poly_b`` (A)."""

    weights: np.ndarray
    hex_b: float
    poly: np.ndarray
    poly_b: float


def qp_constants(
    settings: Any, V_dc: float, n_sides: int, i_max: float, margin: float
) -> QPConstants:
    """The :class:`QPConstants` of a constrained MPC.

    Parameters
    ----------
    settings : ConstrainedMPCSettings
        The weights.
    V_dc : float
        DC-link voltage (V).
    n_sides : int
        Sides of the current polygon.
    i_max : float
        The current limit |i_dq| (A): the setting, or the motor's ``I_max``.
    margin : float
        The hexagon margin in ``[0, 1)``: the setting, or the inscribed circle at ``U_max``.
    """
    s = settings
    return QPConstants(
        weights=np.array([s.lam_id, s.lam_w, s.gam_vd, s.gam_vq, RHO_Q, RHO_L]),
        hex_b=hexagon_bound(V_dc, margin) * (1.0 - 1e-9),
        poly=polygon_rows(n_sides),
        poly_b=polygon_bound(i_max, n_sides),
    )


@numba.njit(cache=True, inline="always")
def _mat_vec(A, x, out):
    for r in range(5):
        acc = 0.0
        for c in range(5):
            acc += A[r, c] * x[c]
        out[r] = acc


@numba.njit(cache=True, inline="always")
def _responses(A, B, N, P, S):
    """``P_j = A^j B`` (the state's response, ``j`` periods after it, to an increment) and
    ``S_j = Σ_{q<=j} [P_q]_{0:2}`` (the summed currents' response), ``j = 0..N−1``: the
    response of ``x(l)`` to ``Δu_i`` is ``P_{l−1−i}`` and of ``i(l)`` is ``S_{l−1−i}``
    (``l > i``; eqs. 20, 21)."""
    for r in range(5):
        for p in range(2):
            P[0, r, p] = B[r, p]
    for j in range(1, N):
        for p in range(2):
            for r in range(5):
                acc = 0.0
                for c in range(5):
                    acc += A[r, c] * P[j - 1, c, p]
                P[j, r, p] = acc
    for j in range(N):
        for r in range(2):
            for p in range(2):
                S[j, r, p] = P[j, r, p] + (S[j - 1, r, p] if j > 0 else 0.0)


@numba.njit(cache=True, inline="always")
def _add_cost(P, l, n, r0, r1, lam0, lam1, G, f):
    """``G += H_lᵀ Λ H_l`` (upper triangle), ``f −= H_lᵀ Λ r_l`` on the first ``n`` columns
    of the ΔU block (after the slack; ``H_l`` is zero beyond them), the output rows of
    ``H_l`` those of ``P_{l−1−i}`` for ``Δu_i``."""
    for a in range(n):
        ha0 = P[l - 1 - a // 2, 3, a % 2]
        ha1 = P[l - 1 - a // 2, 4, a % 2]
        f[1 + a] -= ha0 * lam0 * r0 + ha1 * lam1 * r1
        for b in range(a, n):
            hb0 = P[l - 1 - b // 2, 3, b % 2]
            hb1 = P[l - 1 - b // 2, 4, b % 2]
            G[1 + a, 1 + b] += ha0 * lam0 * hb0 + ha1 * lam1 * hb1


@numba.njit(cache=True)
def _cost(A, B, x0, i_base, Y, lam0, lam1, N, M, G, f, S, cf):
    """Walk the horizon: free response, responses to ΔU, cost terms, and the current
    predictions' parts ``S`` and ``cf`` (:func:`build_qp`)."""
    nz = 2 * M + 1
    P = np.empty((N, 5, 2))
    _responses(A, B, N, P, S)
    xf = x0.copy()
    xn = np.empty(5)
    cf0 = i_base[0]
    cf1 = i_base[1]
    for l in range(1, N + 1):
        _mat_vec(A, xf, xn)
        xf[:] = xn
        cf0 += xf[0]
        cf1 += xf[1]
        cf[l - 1, 0] = cf0
        cf[l - 1, 1] = cf1
        n = 2 * min(l, M)
        _add_cost(P, l, n, Y[2 * (l - 1)] - xf[3], Y[2 * (l - 1) + 1] - xf[4], lam0, lam1, G, f)
    for a in range(1, nz):  # the lower triangle
        for b in range(1, a):
            G[a, b] = G[b, a]


@numba.njit(cache=True)
def current_rows(S, cf, poly, poly_b, N, M, Acon, bu):
    """The polygon rows ``c_m (i_free(l) + C_l ΔU) − s <= I_b`` (module docstring), after the
    ``6M`` voltage rows of ``Acon`` (whose other entries are zero) and their bounds in
    ``bu``, from the parts :func:`build_qp` keeps (``S``, ``cf``).

    Parameters
    ----------
    S, cf : numpy.ndarray
        From :func:`build_qp`.
    poly : numpy.ndarray, shape (n, 2)
        Current polygon rows.
    poly_b : float
        Current polygon bound (A).
    N, M : int
        Horizons.
    Acon, bu : numpy.ndarray
        As for :func:`build_qp`.
    """
    nz = 2 * M + 1
    row = 6 * M
    for l in range(1, N + 1):
        n = 2 * min(l, M)
        for m in range(poly.shape[0]):
            Acon[row, 0] = -1.0
            for a in range(n):
                q = l - 1 - a // 2
                Acon[row, 1 + a] = poly[m, 0] * S[q, 0, a % 2] + poly[m, 1] * S[q, 1, a % 2]
            bu[nz + row] = poly_b - (poly[m, 0] * cf[l - 1, 0] + poly[m, 1] * cf[l - 1, 1])
            row += 1


@numba.njit(cache=True)
def currents_hold(S, cf, poly, poly_b, N, M, z):
    """Whether ``z = [s, ΔU]`` satisfies every current row: ``c_m i(l) − s <= I_b`` with the
    predicted ``i(l) = i_free(l) + C_l ΔU`` (from :func:`build_qp`'s ``S``, ``cf``).

    Parameters
    ----------
    S, cf : numpy.ndarray
        From :func:`build_qp`.
    poly : numpy.ndarray, shape (n, 2)
        Current polygon rows.
    poly_b : float
        Current polygon bound (A).
    N, M : int
        Horizons.
    z : numpy.ndarray, shape (2M+1,)
        The point.
    """
    for l in range(1, N + 1):
        i0 = cf[l - 1, 0]
        i1 = cf[l - 1, 1]
        for i in range(min(l, M)):
            q = l - 1 - i
            du0 = z[1 + 2 * i]
            du1 = z[2 + 2 * i]
            i0 += S[q, 0, 0] * du0 + S[q, 0, 1] * du1
            i1 += S[q, 1, 0] * du0 + S[q, 1, 1] * du1
        for m in range(poly.shape[0]):
            if poly[m, 0] * i0 + poly[m, 1] * i1 - z[0] > poly_b:
                return False
    return True


@numba.njit(cache=True)
def build_qp(
    A: np.ndarray,
    B: np.ndarray,
    x0: np.ndarray,
    i_base: np.ndarray,
    Y: np.ndarray,
    u_prev: np.ndarray,
    theta0: float,
    dtheta: float,
    weights: np.ndarray,
    hex_b: float,
    poly: np.ndarray,
    poly_b: float,
    N: int,
    M: int,
    G: np.ndarray,
    f: np.ndarray,
    Acon: np.ndarray,
    bu: np.ndarray,
    S: np.ndarray,
    cf: np.ndarray,
    rows: bool,
) -> None:
    """Fill ``G, f, Acon, bu`` of the QP (module docstring) in place, the current rows
    only with ``rows`` (else :func:`current_rows` writes them from ``S`` and ``cf``).

    Parameters
    ----------
    A, B : numpy.ndarray
        Augmented model (5×5, 5×2, eq. 14) at the measured speed.
    x0 : numpy.ndarray, shape (5,)
        Augmented state the prediction starts from.
    i_base : numpy.ndarray, shape (2,)
        ``[i_d, i_q]`` (A) at that state.
    Y : numpy.ndarray, shape (2N,)
        ``Y_ref``.
    u_prev : numpy.ndarray, shape (2,)
        The last commanded ``[v_d, v_q]`` (V), to which ``ΔU`` adds.
    theta0, dtheta : float
        Modulator angle of the first controlled input and its advance per period (rad).
    weights : numpy.ndarray, shape (6,)
        ``[λ_id, λ_ω, γ_vd, γ_vq, ρ_q, ρ_l]``.
    hex_b : float
        Hexagon edge distance (V), margin applied.
    poly : numpy.ndarray, shape (n, 2)
        Current polygon rows.
    poly_b : float
        Current polygon bound (A).
    N, M : int
        Horizons.
    G, f, Acon, bu : numpy.ndarray
        Outputs: shapes ``(2M+1, 2M+1)``, ``(2M+1,)``, ``(6M + n N, 2M+1)``,
        ``(2M+1 + 6M + n N,)``; the simple bounds of ``z`` come first in ``bu``.
    S, cf : numpy.ndarray
        Outputs, shapes ``(N, 2, 2)`` and ``(N, 2)``: the summed currents' response to an
        increment ``j`` periods after it (``C_l``'s blocks, eq. 21's currents) and the
        free current predictions ``i_free(l)`` (A), ``l = 1..N``.
    rows : bool
        Write the current rows now.
    """
    nz = 2 * M + 1
    G[:] = 0.0
    f[:] = 0.0
    Acon[:] = 0.0
    G[0, 0] = weights[4]
    f[0] = weights[5]
    for a in range(nz):
        bu[a] = INF
    for a in range(M):
        G[1 + 2 * a, 1 + 2 * a] += weights[2]
        G[2 + 2 * a, 2 + 2 * a] += weights[3]
    s0, c0 = math.sin(theta0), math.cos(theta0)
    sd, cd = math.sin(dtheta), math.cos(dtheta)
    for j in range(M):
        for m in range(6):  # [sin(θ_j − a_m), cos(θ_j − a_m)] (hexagon_rows)
            h0 = s0 * _HEX_COS[m] - c0 * _HEX_SIN[m]
            h1 = c0 * _HEX_COS[m] + s0 * _HEX_SIN[m]
            row = 6 * j + m
            for i in range(j + 1):
                Acon[row, 1 + 2 * i] = h0
                Acon[row, 2 + 2 * i] = h1
            bu[nz + row] = hex_b - (h0 * u_prev[0] + h1 * u_prev[1])
        s0, c0 = s0 * cd + c0 * sd, c0 * cd - s0 * sd  # θ_{j+1} = θ_j + Δθ
    _cost(A, B, x0, i_base, Y, weights[0], weights[1], N, M, G, f, S, cf)
    if rows:
        current_rows(S, cf, poly, poly_b, N, M, Acon, bu)


@numba.njit(cache=True)
def active_summary(lam: np.ndarray, nz: int, n_volt: int) -> tuple[int, int]:
    """Numbers of active voltage and current rows from the multipliers of a DAQP solution.

    Parameters
    ----------
    lam : numpy.ndarray
        Multipliers, simple bounds first (length ``nz`` + rows).
    nz : int
        Number of variables (the simple bounds to skip).
    n_volt : int
        Number of voltage rows (they come first among the rows).

    Returns
    -------
    n_v, n_i : int
        Active voltage rows and active current rows.
    """
    n_v = 0
    n_i = 0
    for r in range(nz, lam.shape[0]):
        if lam[r] != 0.0:
            if r - nz < n_volt:
                n_v += 1
            else:
                n_i += 1
    return n_v, n_i
