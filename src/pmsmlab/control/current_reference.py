"""The current reference of a torque demand within the drive's limits: MTPA, current
limit, field weakening, MTPV (docs/model.md, "The reference generator").

:func:`feedforward_reference` maps a torque demand to ``(i_d*, i_q*)``: MTPA
(:func:`pmsmlab.control.mtpa.mtpa_solve`), then the current limit, then the voltage limit at
the measured speed (the point of least current on the voltage boundary with the demanded
torque, the model's steady state with R), then MTPV (the demand saturated to the envelope,
:func:`pmsmlab.control.operating_limits.envelope_point`). :func:`fw_feedback_update` and
:func:`fw_feedback_reference` are the voltage-feedback law on explicit state: the integral
of ``k_fw (U_ref − |v*|)`` is a negative ``Δi_d`` added to the MTPA ``i_d``, bounded by the
current limit and MTPV, and ``i_q*`` is held within ``sqrt(I_max² − i_d*²)``.
:func:`feedforward_slopes` and :func:`fw_feedback_slopes` linearize both (the sweeps' linear
prediction).

Every function is compiled by numba (a controller step calls them) and reads a
:class:`pmsmlab.control.operating_limits.DriveModel`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from pmsmlab.control.mtpa import mtpa_slope, mtpa_solve
from pmsmlab.control.operating_limits import (
    INSIDE,
    REGION_FW,
    REGION_MTPA,
    REGION_NONE,
    DriveModel,
    envelope_point,
    inside_limits,
    mtpa_at_current,
    mtpv_point,
    steady_torque,
    steady_voltage,
    torque_on_boundary,
    voltage_boundary_point,
)
from pmsmlab.control.trig2 import trig2_roots


@nb.njit(cache=True)
def feedforward_reference(
    T_ref: float, w_r: float, m: DriveModel
) -> tuple[float, float, int, bool]:
    """The current reference of a torque demand at the measured speed, the voltage limit
    solved with the model (R included): MTPA, then the current limit, then field weakening,
    then MTPV.

    1. ``(i_d, i_q)`` = MTPA of ``T_ref`` (:func:`pmsmlab.control.mtpa.mtpa_solve`); beyond
       ``I_max`` the MTPA point at ``I_max`` (the torque is limited).
    2. If its steady-state voltage is within ``U_max``: done (``REGION_MTPA``).
    3. Otherwise, if the demand is beyond the envelope at this speed
       (:func:`envelope_point`), the envelope's point (``REGION_FW`` at the current limit or
       ``REGION_MTPV``; the torque is limited).
    4. Otherwise the point of least current on the voltage boundary with ``T_e = T_ref``
       (``REGION_FW``), a root of ``T_e(φ) − T_ref`` on the boundary.

    Parameters
    ----------
    T_ref : float
        Torque demand (N m).
    w_r : float
        Measured electrical speed (rad/s).
    m : DriveModel
        The model.

    Returns
    -------
    i_d, i_q : float
        The reference (A) (NaN where no point satisfies both limits).
    region : int
        As for :func:`envelope_point`.
    limited : bool
        True when the torque is less than the demand (a limit decided it).
    """
    c = 1.5 * m.n_p
    sign = 1.0 if T_ref >= 0.0 else -1.0
    i_d, i_q = mtpa_solve(T_ref, m.psi_f, m.L_q - m.L_d, c)
    limited = i_d * i_d + i_q * i_q > m.I_max * m.I_max
    if limited:
        i_d, i_q = mtpa_at_current(m.I_max, sign, m)
    if inside_limits(i_d, i_q, w_r, m, True, False):
        return i_d, i_q, REGION_MTPA, limited
    e_d, e_q, region = envelope_point(w_r, sign, m)
    if region == REGION_NONE or sign * T_ref >= sign * steady_torque(e_d, e_q, m):
        return e_d, e_q, region, True
    a0, a1, b1, a2, b2 = torque_on_boundary(w_r, m)
    best, bd, bq = math.inf, e_d, e_q
    n, roots = trig2_roots(a0 - T_ref / c, a1, b1, a2, b2)
    for k in range(n):
        x_d, x_q = voltage_boundary_point(roots[k], w_r, m)
        n2 = x_d * x_d + x_q * x_q
        if n2 < best and n2 <= (m.I_max * (1.0 + INSIDE)) ** 2:
            best, bd, bq = n2, x_d, x_q
    return bd, bq, REGION_FW, best == math.inf


# --- the voltage-feedback law -------------------------------------------------------------


@nb.njit(cache=True)
def fw_feedback_update(
    delta_i_d: float, v_mag: float, U_ref: float, k_fw: float, T_s: float, delta_min: float
) -> float:
    """One period of the voltage-feedback field weakening: the integrator
    ``Δi_d ← Δi_d + k_fw T_s (U_ref − |v*|)``, held in ``[delta_min, 0]`` (anti-windup).

    Parameters
    ----------
    delta_i_d : float
        The state: the d-current added to the MTPA ``i_d`` (A), <= 0.
    v_mag : float
        Magnitude of the voltage the current controllers asked for, ``|v*|`` (V).
    U_ref : float
        The voltage the law regulates ``|v*|`` to (V), at most ``U_max``.
    k_fw : float
        Integral gain (A/(V s)), > 0.
    T_s : float
        Period (s).
    delta_min : float
        Lower bound (A), <= 0: from :func:`fw_delta_min`.

    Returns
    -------
    float
        The next ``Δi_d`` (A).
    """
    return min(0.0, max(delta_min, delta_i_d + k_fw * T_s * (U_ref - v_mag)))


@nb.njit(cache=True)
def mtpa_limited(T_ref: float, m: DriveModel) -> tuple[float, float]:
    """MTPA of ``T_ref`` (N m), or the MTPA point at ``I_max`` when beyond the current
    limit: ``(i_d, i_q)`` (A).

    Parameters
    ----------
    T_ref : float
        Torque demand (N m).
    m : DriveModel
        The model.
    """
    i_d, i_q = mtpa_solve(T_ref, m.psi_f, m.L_q - m.L_d, 1.5 * m.n_p)
    if i_d * i_d + i_q * i_q > m.I_max * m.I_max:
        return mtpa_at_current(m.I_max, 1.0 if T_ref >= 0.0 else -1.0, m)
    return i_d, i_q


@nb.njit(cache=True)
def fw_delta_min(T_ref: float, w_r: float, m: DriveModel) -> tuple[float, float, float]:
    """The bound of the feedback law's ``Δi_d`` (A): ``i_d* = i_d,MTPA + Δi_d`` stays at or
    above ``−I_max`` and the MTPV point's ``i_d`` at ``w_r`` (rad/s).

    Parameters
    ----------
    T_ref : float
        Torque demand (N m).
    w_r : float
        Electrical speed (rad/s).
    m : DriveModel
        The model.

    Returns
    -------
    delta_min : float
        The lower bound of ``Δi_d`` (A), <= 0.
    i_d_mtpv, i_q_mtpv : float
        The MTPV point (A) that bounds it (the torque's sign).
    """
    i_d0, _ = mtpa_limited(T_ref, m)
    e_d, e_q = mtpv_point(w_r, 1.0 if T_ref >= 0.0 else -1.0, m)
    return min(0.0, max(-m.I_max, e_d) - i_d0), e_d, e_q


@nb.njit(cache=True)
def fw_feedback_reference(
    T_ref: float, delta_i_d: float, m: DriveModel, i_d_mtpv: float, i_q_mtpv: float
) -> tuple[float, float]:
    """The reference of the voltage-feedback law: ``i_d* = i_d,MTPA(T_ref) + Δi_d`` (the
    MTPA point at ``I_max`` beyond the current limit) held at or above ``max(−I_max,
    i_d,MTPV)``; ``i_q* = T_ref / (1.5 n_p (ψ_f + (L_d − L_q) i_d*))`` (the demanded
    torque at that ``i_d*``), limited to ``sqrt(I_max² − i_d*²)`` and, with ``i_d*`` at the
    MTPV bound, to the MTPV point's ``|i_q|``.

    Parameters
    ----------
    T_ref : float
        Torque demand (N m).
    delta_i_d : float
        The law's state (A), <= 0 (:func:`fw_feedback_update`).
    m : DriveModel
        The model.
    i_d_mtpv, i_q_mtpv : float
        The MTPV point at the present speed (:func:`fw_delta_min`), A.

    Returns
    -------
    i_d, i_q : float
        The reference (A).
    """
    i_d0, _ = mtpa_limited(T_ref, m)
    floor = max(-m.I_max, i_d_mtpv)
    i_d = max(floor, i_d0 + delta_i_d)
    c = 1.5 * m.n_p
    i_q = T_ref / (c * (m.psi_f + (m.L_d - m.L_q) * i_d))
    lim = math.sqrt(max(m.I_max * m.I_max - i_d * i_d, 0.0))
    if i_d <= floor and i_d_mtpv >= -m.I_max:
        lim = min(lim, abs(i_q_mtpv))
    return i_d, max(-lim, min(lim, i_q))


# --- linearization -----------------------------------------------------------------------


@nb.njit(cache=True)
def _voltage_gradient(i_d, i_q, w_r, m):
    """``V = |v|²``: ``∂V/∂i_d, ∂V/∂i_q, ∂V/∂ω_r`` and the second derivatives
    ``V_dd, V_dq, V_qq, V_dw, V_qw``."""
    R, L_d, L_q, lam = m.R, m.L_d, m.L_q, m.psi_f
    v_d, v_q = steady_voltage(i_d, i_q, w_r, m)
    flux_d = L_d * i_d + lam
    V_d = 2.0 * (v_d * R + v_q * w_r * L_d)
    V_q = 2.0 * (-v_d * w_r * L_q + v_q * R)
    V_w = 2.0 * (-v_d * L_q * i_q + v_q * flux_d)
    V_dd = 2.0 * (R * R + w_r * w_r * L_d * L_d)
    V_dq = 2.0 * R * w_r * (L_d - L_q)
    V_qq = 2.0 * (R * R + w_r * w_r * L_q * L_q)
    V_dw = 2.0 * (-L_q * i_q * R + flux_d * w_r * L_d + v_q * L_d)
    V_qw = 2.0 * (L_q * L_q * i_q * w_r - v_d * L_q + flux_d * R)
    return V_d, V_q, V_w, V_dd, V_dq, V_qq, V_dw, V_qw


@nb.njit(cache=True)
def _solve2(a11, a12, a21, a22, b1, b2):
    det = a11 * a22 - a12 * a21
    return (a22 * b1 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


@nb.njit(cache=True)
def feedforward_slopes(T_ref: float, w_r: float, m: DriveModel) -> np.ndarray:
    """Small-signal slopes of :func:`feedforward_reference` at ``(T_ref, w_r)``: the 2×2
    matrix ``[[∂i_d*/∂T*, ∂i_d*/∂ω_r], [∂i_q*/∂T*, ∂i_q*/∂ω_r]]`` (A/(N m), A s/rad).

    By the implicit-function theorem on the conditions that hold in the operating point's
    region: MTPA (the curve of :mod:`pmsmlab.control.mtpa`; speed plays no part), MTPA at the
    current limit (constant), field weakening (``|v|² = U_max²`` and ``T_e = T*``), field
    weakening at the current limit (``|v|² = U_max²``, ``|i|² = I_max²``) and MTPV
    (``|v|² = U_max²`` and ``∇T_e ∥ ∇|v|²``, i.e. ``T_d V_q − T_q V_d = 0``).

    Parameters
    ----------
    T_ref : float
        Torque demand (N m).
    w_r : float
        Electrical speed (rad/s).
    m : DriveModel
        The model.
    """
    out = np.zeros((2, 2))
    i_d, i_q, region, limited = feedforward_reference(T_ref, w_r, m)
    c = 1.5 * m.n_p
    D = m.L_d - m.L_q
    if region == REGION_NONE:
        out[:] = math.nan
        return out
    if region == REGION_MTPA:
        if not limited:
            dL = m.L_q - m.L_d
            s = mtpa_slope(i_q, m.psi_f, dL)
            dT_diq = c * ((m.psi_f + D * i_d) + D * i_q * s)
            out[0, 0] = s / dT_diq
            out[1, 0] = 1.0 / dT_diq
        return out
    V_d, V_q, V_w, V_dd, V_dq, V_qq, V_dw, V_qw = _voltage_gradient(i_d, i_q, w_r, m)
    T_d, T_q = c * D * i_q, c * (m.psi_f + D * i_d)
    if region == REGION_FW and not limited:  # |v|² = U², T = T*
        out[0, 0], out[1, 0] = _solve2(V_d, V_q, T_d, T_q, 0.0, 1.0)
        out[0, 1], out[1, 1] = _solve2(V_d, V_q, T_d, T_q, -V_w, 0.0)
    elif region == REGION_FW:  # |v|² = U², |i|² = I²
        out[0, 1], out[1, 1] = _solve2(V_d, V_q, 2.0 * i_d, 2.0 * i_q, -V_w, 0.0)
    else:  # MTPV: |v|² = U², G = T_d V_q − T_q V_d = 0
        G_d = T_d * V_dq - c * D * V_d - T_q * V_dd
        G_q = c * D * V_q + T_d * V_qq - T_q * V_dq
        G_w = T_d * V_qw - T_q * V_dw
        out[0, 1], out[1, 1] = _solve2(V_d, V_q, G_d, G_q, -V_w, -G_w)
    return out


@nb.njit(cache=True)
def fw_feedback_slopes(
    T_ref: float, delta_i_d: float, m: DriveModel, i_d_mtpv: float, i_q_mtpv: float
) -> np.ndarray:
    """Small-signal slopes of :func:`fw_feedback_reference`: ``[[∂i_d*/∂T*, ∂i_d*/∂Δi_d],
    [∂i_q*/∂T*, ∂i_q*/∂Δi_d]]`` (A/(N m), A/A), with the bounds and limits that hold at the
    point (a held bound has slope 0; the law's integrator is ``dΔi_d/dt = k_fw (U_ref −
    |v*|)``, ``∂|v*|/∂v* = v*/|v*|``).

    Parameters
    ----------
    T_ref, delta_i_d : float
        Torque demand (N m) and the law's state (A).
    m : DriveModel
        The model.
    i_d_mtpv, i_q_mtpv : float
        The MTPV point (A), as for :func:`fw_feedback_reference`.
    """
    out = np.zeros((2, 2))
    c = 1.5 * m.n_p
    D = m.L_d - m.L_q
    i_d0, i_q0 = mtpa_solve(T_ref, m.psi_f, m.L_q - m.L_d, c)
    current_limited = i_d0 * i_d0 + i_q0 * i_q0 > m.I_max * m.I_max
    dId0_dT = 0.0
    if not current_limited and D != 0.0:
        s = mtpa_slope(i_q0, m.psi_f, -D)
        dId0_dT = s / (c * ((m.psi_f + D * i_d0) + D * i_q0 * s))
    i_d, i_q = fw_feedback_reference(T_ref, delta_i_d, m, i_d_mtpv, i_q_mtpv)
    floor = max(-m.I_max, i_d_mtpv)
    held = i_d <= floor and i_d0 + delta_i_d < floor
    if not held:
        out[0, 0], out[0, 1] = dId0_dT, 1.0
    p = m.psi_f + D * i_d
    free = T_ref / (c * p)
    if abs(free - i_q) <= 1e-12 * max(abs(free), 1e-300):  # i_q* from the torque
        out[1, 0] = 1.0 / (c * p) - free * D / p * out[0, 0]
        out[1, 1] = -free * D / p * out[0, 1]
    elif abs(abs(i_q) - abs(i_q_mtpv)) > 1e-12 * abs(i_q):  # on the current circle
        out[1, 0] = -i_d / i_q * out[0, 0]
        out[1, 1] = -i_d / i_q * out[0, 1]
    return out
