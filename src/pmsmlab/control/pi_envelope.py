"""The PI cascade within the drive's limits: the speed PI's torque demand through the
reference generator with field weakening, the current PIs under the inverter's round voltage
limit with d-axis priority, and the linear model of that cascade (docs/model.md, "Field
weakening in the controllers").

:func:`envelope_cascade` is the branch of :func:`pmsmlab.control.pi.cascade_step` taken when
the cascade has the round limit (``PISettings.v_max`` None). Per period:

1. speed PI ``u = K_p e_ω + x_ω`` clipped to ``±u_max`` (``1.5 k_e u_max = T_MTPA(I_max)``,
   or the ``i_q_max`` clip); the torque demand ``T* = 1.5 k_e u``;
2. ``(i_d*, i_q*)`` from ``T*`` at the measured speed by the law ``fw``
   (:func:`pmsmlab.control.envelope_control.cascade_reference`);
3. the current PIs, limited to ``|v| <= U_max`` with d-axis priority and clamping per axis
   (:func:`pmsmlab.control.envelope_control.pi_pair_round`);
4. the speed integrator is held while its output is limited (the clip, a torque the
   reference generator could not give, or the voltage limit) and the speed error pushes
   it further: the cascade's anti-windup;
5. the voltage law integrates ``k_fw (U_ref − |u*|)`` with the unlimited command ``u*``.

:func:`envelope_linear` linearizes it at a steady state without an active limiter: the
reference generator's slopes (MTPA, feed-forward FW, or the voltage law with its state
``Δi_d`` as a fourth controller state) enter the current PIs' errors.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE, LinearController
from pmsmlab.control.current_reference import (
    feedforward_slopes,
    fw_delta_min,
    fw_feedback_slopes,
    mtpa_limited,
)
from pmsmlab.control.envelope_control import (
    FW_FEEDFORWARD,
    FW_VOLTAGE,
    cascade_reference,
    fw_gain,
    fw_step,
    magnitude,
    pi_pair_round,
)
from pmsmlab.control.operating_limits import DriveModel, steady_torque


@nb.njit(cache=True)
def envelope_cascade(c, s, i_d, i_q, w_m, w_ref_k):
    """One period of the cascade with the round limit and field weakening (module
    docstring), on the unpacked records ``c`` (:class:`pmsmlab.control.pi.PICoefficients`)
    and ``s`` (:class:`pmsmlab.control.pi.PIState`, advanced in place).

    Parameters
    ----------
    c, s : numba records
        Coefficients and state.
    i_d, i_q, w_m : float
        The sample (A, A, rad/s).
    w_ref_k : float
        The speed reference of this sample (rad/s).

    Returns
    -------
    v_d, v_q : float
        The command (V).
    flags : int
        ``LIMIT_CURRENT`` (the speed PI's clip, or a torque the limits cut) and
        ``LIMIT_VOLTAGE``.
    """
    m = c.drive
    e_w = w_ref_k - w_m
    u_free = c.kpe_w * e_w + s.x_w
    u = max(-c.i_q_max, min(c.i_q_max, u_free))
    w_r = m.n_p * w_m
    i_d_ref, i_q_ref, delta_min, limited = cascade_reference(c.fw, c.ke15 * u, w_r, s.x_fw, m)
    if c.feedforward:
        ff_d = -c.npLq * w_m * i_q
        ff_q = c.npLd * w_m * i_d + c.k_e * w_m
    else:
        ff_d = 0.0
        ff_q = 0.0
    v_d, v_q, s.x_d, s.x_q, clipped, u_d, u_q = pi_pair_round(
        i_d_ref - i_d,
        i_q_ref - i_q,
        s.x_d,
        s.x_q,
        c.kpe_d,
        c.kit_d,
        c.kpe_q,
        c.kit_q,
        ff_d,
        ff_q,
        c.U_max,
    )
    lim_w = u != u_free
    if not ((lim_w or limited or clipped) and e_w * u_free > 0.0):
        s.x_w = s.x_w + c.kit_w * e_w
    if c.fw == FW_VOLTAGE:
        s.x_fw = fw_step(s.x_fw, magnitude(u_d, u_q), c.w_fw, w_r, c.T_s, delta_min, m)
    s.i_q_ref = i_q_ref
    s.i_d_ref = i_d_ref
    return v_d, v_q, (LIMIT_CURRENT if lim_w or limited else 0) | (LIMIT_VOLTAGE if clipped else 0)


def demand_limit(m: DriveModel, ke15: float, i_q_max: float | None) -> float:
    """The clip ``u_max`` of the speed PI's output (A, ``T* = 1.5 k_e u``): ``i_q_max``
    when given, else ``T_MTPA(I_max) / (1.5 k_e)``.

    Parameters
    ----------
    m : DriveModel
        The model and limits.
    ke15 : float
        ``1.5 k_e`` (N m/A).
    i_q_max : float or None
        The clip asked for (A).
    """
    if i_q_max is not None:
        return float(i_q_max)
    i_d, i_q = mtpa_limited(1e30, m)
    return float(steady_torque(i_d, i_q, m)) / ke15


def reference_slopes(
    fw: int, T_ref: float, w_r: float, x_fw: float, m: DriveModel
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slopes of the reference generator at a steady state: ``∂i*/∂T*`` (A/(N m)),
    ``∂i*/∂ω_r`` (A s/rad) and ``∂i*/∂Δi_d`` (A/A), each ``[d, q]``.

    Parameters
    ----------
    fw : int
        The law's code.
    T_ref : float
        Torque demand (N m).
    w_r : float
        Electrical speed (rad/s).
    x_fw : float
        The voltage law's state (A).
    m : DriveModel
        The model.
    """
    zero = np.zeros(2)
    if fw == FW_FEEDFORWARD:
        S = feedforward_slopes(T_ref, w_r, m)
        return S[:, 0].copy(), S[:, 1].copy(), zero
    if fw == FW_VOLTAGE:
        _, e_d, e_q = fw_delta_min(T_ref, w_r, m)
        S = fw_feedback_slopes(T_ref, x_fw, m, e_d, e_q)
        return S[:, 0].copy(), zero, S[:, 1].copy()
    S = feedforward_slopes(T_ref, 0.0, m._replace(U_max=math.inf))  # MTPA (never FW)
    return S[:, 0].copy(), zero, zero


def steady_fw_state(fw: int, T_ref: float, i_d: float, m: DriveModel) -> float:
    """The voltage law's ``Δi_d`` (A) at a steady state with d current ``i_d`` (A):
    ``i_d − i_d,MTPA(T*)``, at most 0; 0 for the other laws.

    Parameters
    ----------
    fw : int
        The law's code.
    T_ref : float
        Torque demand (N m).
    i_d : float
        The steady state's d current (A).
    m : DriveModel
        The model.
    """
    if fw != FW_VOLTAGE:
        return 0.0
    return min(0.0, i_d - mtpa_limited(T_ref, m)[0])


def envelope_linear(c: Any, T_s: float, i_d: float, i_q: float, w_m: float) -> LinearController:
    """The cascade with the round limit as a discrete LTI system at the steady state
    ``(i_d, i_q, ω_m)`` (A, A, rad/s), no limiter active.

    State ``xc = [x_ω, x_d, x_q]`` and, with the voltage law active (``Δi_d < 0``; at
    rest on its bound 0 it is constant and left out), ``Δi_d`` (A); input
    ``[ω_ref, i_d, i_q, ω_m]``; output ``[v_d, v_q]``; deviations. The torque demand is the
    model's torque of the steady state (the current PIs' integrators make ``i = i*``):
    ``δT* = 1.5 k_e (K_p (δω_ref − δω_m) + δx_ω)``, ``δi* = s_T δT* + s_ω n_p δω_m +
    s_Δ δΔi_d`` (:func:`reference_slopes`), and the voltage law
    ``δΔi_d(k+1) = δΔi_d(k) − k_fw T_s (u*ᵀ δu*) / |u*|`` with ``u*`` the command, which
    in steady state equals the limited one (``|u*| = U_ref``; below it the law rests at
    ``Δi_d = 0`` and its row is the identity). The feed-forward terms are linearized as
    in :meth:`pmsmlab.control.pi.CascadedPI.linearize`.

    Parameters
    ----------
    c : PICoefficients
        The cascade's coefficients.
    T_s : float
        Control period (s).
    i_d, i_q, w_m : float
        The steady state (A, A, rad/s).
    """
    m = c.drive
    w_r = m.n_p * w_m
    T_ref = float(steady_torque(i_d, i_q, m))
    x_fw = steady_fw_state(c.fw, T_ref, i_d, m)
    s_T, s_w, s_x = reference_slopes(c.fw, T_ref, w_r, x_fw, m)
    fw_state = c.fw == FW_VOLTAGE and x_fw < 0.0  # at rest on its bound 0 otherwise
    n = 4 if fw_state else 3
    # δT* in terms of [xc; u]
    T_x = np.zeros(n)
    T_x[0] = c.ke15
    T_u = c.ke15 * c.kpe_w * np.array([1.0, 0.0, 0.0, -1.0])
    # δi* = s_T δT* + s_w n_p δω_m + s_x δΔ
    ref_x = np.outer(s_T, T_x)
    ref_u = np.outer(s_T, T_u)
    ref_u[:, 3] += s_w * m.n_p
    if fw_state:
        ref_x[:, 3] += s_x
    e_x = ref_x.copy()
    e_u = ref_u - np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    A = np.eye(n)
    A[1] += c.kit_d * e_x[0]
    A[2] += c.kit_q * e_x[1]
    B = np.zeros((n, 4))
    B[0] = c.kit_w * np.array([1.0, 0.0, 0.0, -1.0])
    B[1] = c.kit_d * e_u[0]
    B[2] = c.kit_q * e_u[1]
    C = np.zeros((2, n))
    C[0, 1] = 1.0
    C[1, 2] = 1.0
    C[0] += c.kpe_d * e_x[0]
    C[1] += c.kpe_q * e_x[1]
    D = np.vstack([c.kpe_d * e_u[0], c.kpe_q * e_u[1]])
    if c.feedforward:
        D[0] += np.array([0.0, 0.0, -c.npLq * w_m, -c.npLq * i_q])
        D[1] += np.array([0.0, c.npLd * w_m, 0.0, c.npLd * i_d + c.k_e])
    if fw_state:  # the law is active: |u*| = U_ref
        v_d, v_q = _steady_command(i_d, i_q, w_r, m)
        g = c.T_s * fw_gain(c.w_fw, w_r, m) / math.hypot(v_d, v_q)
        A[3] -= g * (v_d * C[0] + v_q * C[1])
        B[3] -= g * (v_d * D[0] + v_q * D[1])
    return LinearController(A=A, B=B, C=C, D=D, T_s=T_s, preview=0)


def _steady_command(i_d: float, i_q: float, w_r: float, m: DriveModel) -> tuple[float, float]:
    """The steady-state command (V) of the operating point: the model's voltage."""
    return m.R * i_d - w_r * m.L_q * i_q, m.R * i_q + w_r * (m.L_d * i_d + m.psi_f)
