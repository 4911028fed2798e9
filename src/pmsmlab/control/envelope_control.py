"""The controllers' side of the operating envelope: the round voltage limit with d-axis
priority, and the current reference of the cascade and of the MPC with field weakening
(docs/model.md, "Field weakening in the controllers").

Voltage limit: a command ``(v_d, v_q)`` is limited to the disc ``|v| <= U_max`` with d-axis
priority: ``v_d`` is clipped to ``±U_max`` first (the d axis holds the flux), then ``v_q`` to
``±sqrt(U_max² − v_d²)``, what is left of the disc (:func:`limit_round`). The PIs' clamping
anti-windup then freezes each integrator whose axis was clipped while its error pushes it
further out (:func:`pi_pair_round`).

Reference: a torque demand ``T*`` (N m) becomes ``(i_d*, i_q*)`` by one of the laws of
:data:`FW_CODES` (:func:`cascade_reference`): MTPA at or within the current limit (``off``),
the model's solve at the measured speed (``feedforward``,
:func:`pmsmlab.control.current_reference.feedforward_reference`), or the voltage-feedback
integrator (``voltage``, :func:`pmsmlab.control.current_reference.fw_feedback_reference`),
whose gain :func:`fw_gain` schedules with speed so that its loop has the bandwidth ``w_fw``.
The MPC has no torque demand: its ``i_d`` reference is that of the model's torque at the
measured currents (:func:`mpc_id_reference`).

Every function on numbers is compiled by numba (the controllers' steps call them).
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.control.current_reference import (
    feedforward_reference,
    fw_delta_min,
    fw_feedback_reference,
    fw_feedback_update,
    mtpa_limited,
)
from pmsmlab.control.mtpa import mtpa_i_d
from pmsmlab.control.operating_limits import DriveModel, steady_torque

#: The field-weakening laws by setting name, as the compiled steps read them.
FW_OFF, FW_VOLTAGE, FW_FEEDFORWARD, FW_FREE = 0, 1, 2, 3
FW_CODES = {"off": FW_OFF, "voltage": FW_VOLTAGE, "feedforward": FW_FEEDFORWARD, "free": FW_FREE}
#: The voltage the field weakening regulates ``|v*|`` to, ``(1 − headroom) U_max``: the
#: limiter stays inactive in steady state, 0.1 % below it for the cascade, 2 % for the MPC
#: (whose command moves more from sample to sample).
FW_HEADROOM = 1e-3
MPC_FW_HEADROOM = 2e-2
#: A reference's torque counts as cut by a limit when it is below the demand by more than
#: this fraction (:func:`cascade_reference`).
TORQUE_CUT_TOL = 1e-9


@nb.njit(cache=True, inline="always")
def magnitude(x: float, y: float) -> float:
    """``sqrt(x² + y²)``, the magnitude of a dq vector as the field-weakening laws take it
    (the exported C computes the same operations: its math is ``sqrt``, ``sin``, ``cos``
    only, no ``hypot``, whose last bit differs).

    Parameters
    ----------
    x, y : float
        The components (V, or Ω for the impedance ``R + j ω_r L_d``).
    """
    return math.sqrt(x * x + y * y)


@nb.njit(cache=True, inline="always")
def limit_round(v_d: float, v_q: float, U: float) -> tuple[float, float, bool, bool]:
    """``(v_d, v_q)`` (V) limited to ``|v| <= U`` with d-axis priority.

    Parameters
    ----------
    v_d, v_q : float
        The command (V).
    U : float
        The limit (V), > 0.

    Returns
    -------
    v_d, v_q : float
        The limited command (V).
    clipped_d, clipped_q : bool
        Which axis was clipped.
    """
    vd = max(-U, min(U, v_d))
    lim_q = math.sqrt(max(U * U - vd * vd, 0.0))
    vq = max(-lim_q, min(lim_q, v_q))
    return vd, vq, vd != v_d, vq != v_q


@nb.njit(cache=True, inline="always")
def pi_pair_round(
    e_d: float,
    e_q: float,
    x_d: float,
    x_q: float,
    kpe_d: float,
    kit_d: float,
    kpe_q: float,
    kit_q: float,
    ff_d: float,
    ff_q: float,
    U: float,
) -> tuple[float, float, float, float, bool, float, float]:
    """The d and q current PIs (``u = kpe e + x + ff``, ``x += kit e``) with the round limit
    of :func:`limit_round` and clamping anti-windup per axis (an axis's integrator is held
    while that axis is clipped and its error has the sign of its unclipped output).

    Parameters
    ----------
    e_d, e_q : float
        Current errors (A).
    x_d, x_q : float
        Integrator states (V).
    kpe_d, kit_d, kpe_q, kit_q : float
        Gains (V/A).
    ff_d, ff_q : float
        Feed-forward (V).
    U : float
        The limit (V).

    Returns
    -------
    v_d, v_q : float
        The limited command (V).
    x_d, x_q : float
        The next integrator states (V).
    clipped : bool
        Whether the limit acted.
    u_d, u_q : float
        The unlimited command (V), which the voltage-feedback field weakening reads.
    """
    u_d = kpe_d * e_d + x_d + ff_d
    u_q = kpe_q * e_q + x_q + ff_q
    v_d, v_q, c_d, c_q = limit_round(u_d, u_q, U)
    xd = x_d if (c_d and e_d * u_d > 0.0) else x_d + kit_d * e_d
    xq = x_q if (c_q and e_q * u_q > 0.0) else x_q + kit_q * e_q
    return v_d, v_q, xd, xq, c_d or c_q, u_d, u_q


@nb.njit(cache=True)
def fw_gain(w_fw: float, w_r: float, m: DriveModel) -> float:
    """Integral gain ``k_fw`` (A/(V s)) of the voltage-feedback law that gives its loop the
    bandwidth ``w_fw`` (rad/s) at the electrical speed ``w_r``: ``k_fw = w_fw / |∂|v|/∂i_d|``
    with ``|∂|v|/∂i_d| ≈ sqrt(R² + (ω_r L_d)²)`` (V/A).

    Parameters
    ----------
    w_fw : float
        Bandwidth (rad/s).
    w_r : float
        Electrical speed (rad/s).
    m : DriveModel
        The model.
    """
    return w_fw / magnitude(m.R, w_r * m.L_d)


@nb.njit(cache=True)
def cascade_reference(
    mode: int, T_ref: float, w_r: float, x_fw: float, m: DriveModel
) -> tuple[float, float, float, bool]:
    """The current reference of the torque demand ``T_ref`` (N m) at the electrical speed
    ``w_r`` (rad/s) by the law ``mode`` (:data:`FW_CODES`), the voltage law at its state
    ``x_fw`` (A).

    Parameters
    ----------
    mode : int
        ``FW_OFF``, ``FW_VOLTAGE`` or ``FW_FEEDFORWARD``.
    T_ref : float
        Torque demand (N m).
    w_r : float
        Measured electrical speed (rad/s).
    x_fw : float
        The voltage law's ``Δi_d`` (A), <= 0.
    m : DriveModel
        The model; its ``U_max`` is the voltage the laws regulate to.

    Returns
    -------
    i_d, i_q : float
        The reference (A).
    delta_min : float
        The voltage law's lower bound of ``Δi_d`` (A) at this demand and speed (0 for the
        other laws).
    limited : bool
        True when the reference's torque is less than the demand (a limit decided it).
    """
    if mode == FW_FEEDFORWARD:
        i_d, i_q, _, limited = feedforward_reference(T_ref, w_r, m)
        if math.isnan(i_d):  # no point within both limits: no torque
            return 0.0, 0.0, 0.0, True
        return i_d, i_q, 0.0, limited
    if mode == FW_VOLTAGE:
        delta_min, e_d, e_q = fw_delta_min(T_ref, w_r, m)
        i_d, i_q = fw_feedback_reference(T_ref, x_fw, m, e_d, e_q)
    else:
        delta_min = 0.0
        i_d, i_q = mtpa_limited(T_ref, m)
    T = steady_torque(i_d, i_q, m)
    return i_d, i_q, delta_min, abs(T) < abs(T_ref) * (1.0 - TORQUE_CUT_TOL)


@nb.njit(cache=True)
def fw_step(
    x_fw: float,
    v_mag: float,
    w_fw: float,
    w_r: float,
    T_s: float,
    delta_min: float,
    m: DriveModel,
) -> float:
    """One period of the voltage-feedback law: ``Δi_d ← Δi_d + k_fw T_s (U_ref − |v*|)``
    held in ``[delta_min, 0]``, ``U_ref = m.U_max`` and ``k_fw`` from :func:`fw_gain`.

    Parameters
    ----------
    x_fw : float
        ``Δi_d`` (A).
    v_mag : float
        ``|v*|``, the unlimited command's magnitude (V).
    w_fw : float
        The law's bandwidth (rad/s).
    w_r : float
        Electrical speed (rad/s).
    T_s : float
        Period (s).
    delta_min : float
        Lower bound (A).
    m : DriveModel
        The model (``U_max`` the regulated voltage).
    """
    return fw_feedback_update(x_fw, v_mag, m.U_max, fw_gain(w_fw, w_r, m), T_s, delta_min)


@nb.njit(cache=True)
def mpc_id_reference(
    mode: int, i_d: float, i_q: float, w_r: float, x_fw: float, m: DriveModel
) -> tuple[float, float]:
    """The MPC's ``i_d`` reference (A) at the measured currents ``i_d, i_q`` (A) and speed
    ``w_r`` (rad/s): that of the reference generator for the model's torque at the measured
    currents (the MPC has no torque demand), by the law ``mode``; ``FW_OFF`` and
    ``FW_FREE``: the MTPA ``i_d`` of the measured ``i_q``.

    Parameters
    ----------
    mode : int
        A code of :data:`FW_CODES`.
    i_d, i_q : float
        Measured currents (A).
    w_r : float
        Measured electrical speed (rad/s).
    x_fw : float
        The voltage law's ``Δi_d`` (A).
    m : DriveModel
        The model.

    Returns
    -------
    i_d_ref : float
        The reference (A).
    delta_min : float
        The voltage law's bound of ``Δi_d`` (A), 0 for the other laws.
    """
    if mode == FW_OFF or mode == FW_FREE:
        return mtpa_i_d(i_q, m.psi_f, m.L_q - m.L_d), 0.0
    T = steady_torque(i_d, i_q, m)
    r_d, _, delta_min, _ = cascade_reference(mode, T, w_r, x_fw, m)
    return r_d, delta_min
