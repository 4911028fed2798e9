"""The cascade-free MPC's records: its coefficients (model, weights, horizons, limits, the
reference generator's model) and its state, and how the coefficients are built
(:mod:`pmsmlab.control.mpc`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

from pmsmlab.control.envelope_control import FW_CODES, MPC_FW_HEADROOM
from pmsmlab.control.operating_limits import DriveModel, drive_model
from pmsmlab.params.motor import Motor


class MPCCoefficients(NamedTuple):
    """What the MPC's step reads: the motor (``R`` Ω, ``L_d, L_q`` H, ``J`` kg m², ``B_m``
    N m s/rad, ``k_e`` N m/A, ``n_p``), the period ``T_s`` (s), the weights of eqs. (15)-(18),
    the horizons ``N, M``, the clip ``v_max`` (V), ``preview`` (the references over the
    horizon are the future samples), ``mtpa`` with ``lambda_m`` (V s) and ``dL = L_q − L_d``
    (H) for the MTPA ``i_d`` reference, ``exact`` (the exact prediction model instead
    of the paper's Euler one), ``round`` (``v_max`` is the round limit ``U_max``, d-axis
    priority), the field-weakening law ``fw`` (a code of
    :data:`pmsmlab.control.envelope_control.FW_CODES`), its bandwidth ``w_fw`` (rad/s) and
    the reference generator's model ``drive``."""

    R: float
    L_d: float
    L_q: float
    J: float
    B_m: float
    k_e: float
    n_p: float
    T_s: float
    lam_id: float
    lam_w: float
    gam_vd: float
    gam_vq: float
    N: int
    M: int
    v_max: float
    preview: bool
    mtpa: bool
    lambda_m: float
    dL: float
    exact: bool
    round: bool
    fw: int
    w_fw: float
    drive: DriveModel


class MPCState(NamedTuple):
    """The MPC's state: the applied input ``u(k−1)`` (V), the previous measurement
    ``x_D(k−1) = [i_d, i_q, ω_m]`` (A, A, rad/s), ``started`` (1.0 once a step has run:
    the first step's Δ states are zero) and the voltage law's ``Δi_d`` ``x_fw`` (A)."""

    v_d: float = 0.0
    v_q: float = 0.0
    i_d: float = 0.0
    i_q: float = 0.0
    w_m: float = 0.0
    started: float = 0.0
    x_fw: float = 0.0


def mpc_coefficients(
    motor: Motor,
    T_s: float,
    settings: Any,
    preview: bool,
    v_max: float | None = None,
    U_max: float | None = None,
    headroom: float = MPC_FW_HEADROOM,
) -> MPCCoefficients:
    """The coefficient record of an MPC on ``motor`` at the period ``T_s``.

    Parameters
    ----------
    motor : Motor
        Either form; its model is the prediction model.
    T_s : float
        Control period (s).
    settings : MPCSettings or ConstrainedMPCSettings
        Horizons, weights, prediction model.
    preview : bool
        Future references over the horizon (MPC-2) or the present one held (MPC-1).
    v_max : float, optional
        The clip (V); ``settings.v_max`` when omitted, and when that is None the round limit
        ``U_max``.
    U_max : float, optional
        The inverter's ``k_u V_dc/√3`` (V); default that of
        :class:`~pmsmlab.params.InverterParams`.
    headroom : float
        The field weakening regulates ``|u|`` to ``(1 − headroom) U_max``.
    """
    model = drive_model(motor, None, None, U_max)
    clip_v = settings.v_max if v_max is None else v_max
    return MPCCoefficients(
        R=float(motor.R),
        L_d=float(motor.L_d),
        L_q=float(motor.L_q),
        J=float(motor.J),
        B_m=float(motor.B_m),
        k_e=float(motor.k_e),
        n_p=float(motor.n_p),
        T_s=float(T_s),
        lam_id=float(settings.lam_id),
        lam_w=float(settings.lam_w),
        gam_vd=float(settings.gam_vd),
        gam_vq=float(settings.gam_vq),
        N=int(settings.N),
        M=int(settings.M),
        v_max=float(model.U_max if clip_v is None else clip_v),
        preview=bool(preview),
        mtpa=bool(motor.L_d != motor.L_q),
        lambda_m=float(motor.lambda_m),
        dL=motor.L_q - motor.L_d,
        exact=settings.prediction == "exact",
        round=clip_v is None,
        fw=FW_CODES[settings.fw],
        w_fw=float(settings.w_fw),
        drive=model._replace(U_max=model.U_max * (1.0 - headroom)),
    )
