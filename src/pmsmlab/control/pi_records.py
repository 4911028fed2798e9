"""The PI cascade's records: its coefficients (gains, limits, the reference generator's
model) and its state, and how the coefficients are built from a design and the settings
(:mod:`pmsmlab.control.pi`, the state-space form of its docstring).
"""

from __future__ import annotations

from typing import NamedTuple

from pmsmlab.control.envelope_control import FW_CODES, FW_HEADROOM
from pmsmlab.control.operating_limits import DriveModel, drive_model
from pmsmlab.control.pi_design import CascadeDesign
from pmsmlab.control.pi_envelope import demand_limit
from pmsmlab.control.settings import PISettings
from pmsmlab.params.motor import Motor

#: Discretizations of the PI integrator and their ``α`` (see the module docstring).
DISCRETIZATIONS: dict[str, float] = {"forward": 0.0, "backward": 1.0, "tustin": 0.5}


class PICoefficients(NamedTuple):
    """What :func:`cascade_step` reads: per PI ``u = kpe e + x``, ``x += kit e`` (speed
    ``_w``, current d ``_d``, current q ``_q``; module docstring), the limits ``i_q_max``
    (A) and ``v_max`` (V), whether the MTPA map and the feed-forward are on, and the motor
    terms they use: ``ke15 = 1.5 k_e`` (N m/A), ``lambda_m`` (V s), ``dL = L_q − L_d`` (H),
    ``c_T = 1.5 n_p``, ``npLd = n_p L_d``, ``npLq = n_p L_q`` (H), ``k_e`` (V s/rad); with
    the round limit (``round``): ``U_max`` (V), the law ``fw`` (a code of
    :data:`pmsmlab.control.envelope_control.FW_CODES`), its bandwidth ``w_fw`` (rad/s),
    ``T_s`` (s) and the reference generator's model ``drive`` (its ``U_max`` the regulated
    ``U_ref``, V)."""

    kpe_w: float
    kit_w: float
    kpe_d: float
    kit_d: float
    kpe_q: float
    kit_q: float
    i_q_max: float
    v_max: float
    mtpa: bool
    feedforward: bool
    ke15: float
    lambda_m: float
    dL: float
    c_T: float
    npLd: float
    npLq: float
    k_e: float
    round: bool
    U_max: float
    fw: int
    w_fw: float
    T_s: float
    drive: DriveModel


class PIState(NamedTuple):
    """The cascade's state: the integrator states ``x_w`` (A), ``x_d``, ``x_q`` (V) of the
    state-space form (module docstring), the last ``i_q*`` (A; the start of the next
    MTPA solve), the voltage law's ``Δi_d`` ``x_fw`` (A) and the last ``i_d*`` (A)."""

    x_w: float = 0.0
    x_d: float = 0.0
    x_q: float = 0.0
    i_q_ref: float = 0.0
    x_fw: float = 0.0
    i_d_ref: float = 0.0


def pi_coefficients(
    motor: Motor,
    T_s: float,
    design: CascadeDesign,
    settings: PISettings,
    U_max: float | None = None,
) -> PICoefficients:
    """The coefficient record of the cascade designed by ``design`` at the period ``T_s``.

    Parameters
    ----------
    motor : Motor
        Either form; gives the feed-forward terms and, with saliency, the MTPA map.
    T_s : float
        Control period (s).
    design : CascadeDesign
        Continuous-time gains (:func:`pmsmlab.control.pi_design.design_imc`).
    settings : PISettings
        Discretization, limits, feed-forward and field weakening.
    U_max : float, optional
        The inverter's round limit ``k_u V_dc/√3`` (V); default that of
        :class:`~pmsmlab.params.InverterParams`.
    """
    model = drive_model(motor, None, None, U_max)
    round_limit = settings.v_max is None
    ke15 = 1.5 * motor.k_e
    alpha = DISCRETIZATIONS[settings.discretization]
    kit_w = design.speed.K_i * T_s
    kit_d = design.current.K_i * T_s
    kit_q = design.q_current.K_i * T_s
    return PICoefficients(
        kpe_w=design.speed.K_p + alpha * kit_w,
        kit_w=kit_w,
        kpe_d=design.current.K_p + alpha * kit_d,
        kit_d=kit_d,
        kpe_q=design.q_current.K_p + alpha * kit_q,
        kit_q=kit_q,
        i_q_max=demand_limit(model, ke15, settings.i_q_max),
        v_max=model.U_max if settings.v_max is None else float(settings.v_max),
        mtpa=bool(motor.L_d != motor.L_q),
        feedforward=bool(settings.feedforward),
        ke15=ke15,
        lambda_m=float(motor.lambda_m),
        dL=motor.L_q - motor.L_d,
        c_T=1.5 * motor.n_p,
        npLd=motor.n_p * motor.L_d,
        npLq=motor.n_p * motor.L_q,
        k_e=float(motor.k_e),
        round=round_limit,
        U_max=model.U_max,
        fw=FW_CODES[settings.fw],
        w_fw=float(settings.w_fw),
        T_s=float(T_s),
        drive=model._replace(U_max=model.U_max * (1.0 - FW_HEADROOM)),
    )
