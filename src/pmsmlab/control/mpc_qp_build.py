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

from typing import Any, NamedTuple

import numba
import numpy as np

from pmsmlab.control.constraints import hexagon_bound, hexagon_rows, polygon_bound, polygon_rows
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
def _advance_responses(A, B, T, Tn, Ci, Hl, l, M):
    """Step ``l``: ``T_i ← A T_i`` (``T_i = B`` at ``l = i + 1``), add the current rows of
    ``T_i`` to ``C_l`` and copy the output rows into ``H_l``."""
    for i in range(min(M, l)):
        for p in range(2):
            if l - 1 == i:
                for r in range(5):
                    T[i, r, p] = B[r, p]
            else:
                for r in range(5):
                    acc = 0.0
                    for c in range(5):
                        acc += A[r, c] * T[i, c, p]
                    Tn[r] = acc
                for r in range(5):
                    T[i, r, p] = Tn[r]
            Ci[0, 2 * i + p] += T[i, 0, p]
            Ci[1, 2 * i + p] += T[i, 1, p]
            Hl[0, 2 * i + p] = T[i, 3, p]
            Hl[1, 2 * i + p] = T[i, 4, p]


@numba.njit(cache=True, inline="always")
def _add_cost(Hl, r0, r1, lam0, lam1, G, f):
    """``G += H_lᵀ Λ H_l``, ``f −= H_lᵀ Λ r_l`` on the ΔU block (after the slack)."""
    n = Hl.shape[1]
    for a in range(n):
        f[1 + a] -= Hl[0, a] * lam0 * r0 + Hl[1, a] * lam1 * r1
        for b in range(n):
            G[1 + a, 1 + b] += Hl[0, a] * lam0 * Hl[0, b] + Hl[1, a] * lam1 * Hl[1, b]


@numba.njit(cache=True, inline="always")
def _add_current_rows(Ci, cf0, cf1, poly, poly_b, Acon, bu, nz, row):
    """The polygon rows ``c_m (i_free + C_l ΔU) − s <= I_b`` from ``row``; returns the
    next free row."""
    for m in range(poly.shape[0]):
        Acon[row, 0] = -1.0
        for a in range(Ci.shape[1]):
            Acon[row, 1 + a] = poly[m, 0] * Ci[0, a] + poly[m, 1] * Ci[1, a]
        bu[nz + row] = poly_b - (poly[m, 0] * cf0 + poly[m, 1] * cf1)
        row += 1
    return row


@numba.njit(cache=True)
def _cost_and_current_rows(
    A, B, x0, i_base, Y, lam0, lam1, poly, poly_b, N, M, G, f, Acon, bu, row0
):
    """Walk the horizon: free response, responses to ΔU, cost terms and current rows."""
    nz = 2 * M + 1
    xf = x0.copy()
    xn = np.empty(5)
    T = np.zeros((M, 5, 2))  # response of the state to Δu_i at the present step
    Tn = np.empty(5)
    Ci = np.zeros((2, 2 * M))  # response of the summed currents
    Hl = np.zeros((2, 2 * M))  # H_l: response of y(l)
    cf0 = i_base[0]
    cf1 = i_base[1]
    row = row0
    for l in range(1, N + 1):
        _mat_vec(A, xf, xn)
        xf[:] = xn
        _advance_responses(A, B, T, Tn, Ci, Hl, l, M)
        cf0 += xf[0]
        cf1 += xf[1]
        _add_cost(Hl, Y[2 * (l - 1)] - xf[3], Y[2 * (l - 1) + 1] - xf[4], lam0, lam1, G, f)
        row = _add_current_rows(Ci, cf0, cf1, poly, poly_b, Acon, bu, nz, row)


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
) -> None:
    """Fill ``G, f, Acon, bu`` of the QP (module docstring) in place.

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
    hexbuf = np.empty((6, 2))
    for j in range(M):
        hexagon_rows(theta0 + j * dtheta, hexbuf)
        for m in range(6):
            row = 6 * j + m
            for i in range(j + 1):
                Acon[row, 1 + 2 * i] = hexbuf[m, 0]
                Acon[row, 2 + 2 * i] = hexbuf[m, 1]
            bu[nz + row] = hex_b - (hexbuf[m, 0] * u_prev[0] + hexbuf[m, 1] * u_prev[1])
    _cost_and_current_rows(
        A, B, x0, i_base, Y, weights[0], weights[1], poly, poly_b, N, M, G, f, Acon, bu, 6 * M
    )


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
