"""Square-wave high-frequency injection (Yoon, Sul, Morimoto and Ide, IEEE TIA 2011) blended
with the reduced-order flux observer above a crossover speed (docs/model.md, "Observers:
square-wave injection").

A square voltage ``±u_h`` at half the sampling rate is added on the estimated d axis (the
sign alternates every period; the loop adds ``u_inj_a, u_inj_b`` of the state to its
command). At standstill a voltage ``v`` held over one period changes the current by
``b v`` per axis, ``b = (1 − e^{−R T_s/L})/R``; in the estimated frame, at an angle error
``δ``, a d-axis voltage change ``Δû_d`` gives the q-current response
``Δ²î_q = −(b_d − b_q) Δû_d sin(2δ)/2``, where ``Δ²î`` is the second difference of
successive current samples and ``Δû`` the change of the applied voltage between the two
periods (both turned into the frame of the present estimate ``θ̂_k``). The q axis' own
response to the voltage (``b_q Δû_q``) and the resistive decay of the previous increment
are subtracted, so the error signal

    ε_inj = [Δ²î_q − b_q Δû_q − (e^{−R T_s/L_q} − 1) Δî_q,prev] / ((b_d − b_q) Δû_d)
          = −sin(2δ)/2  (≈ −δ, the same sign and slope as the model's ``ε``)

measures the angle error through the saliency alone: it vanishes for ``L_d = L_q``, and
the coefficients refuse such a motor (:func:`usable`). ``δ = 0`` and ``δ = π`` both null
the signal: the magnet's polarity is not seen (:mod:`pmsmlab.observers.position`).

Blending: with the weight ``w = 1`` below ``w_r_lo``, ``0`` above ``w_r_hi`` and linear
between (on ``|ω̂_r|``), the angle loop of the reduced-order observer is driven by
``w ε_inj + (1 − w) ε_model`` and the injection amplitude is ``w u_h``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.errors import ParameterError
from pmsmlab.observers import reduced_order
from pmsmlab.observers.base import ObserverSettings
from pmsmlab.observers.linear import ErrorDynamics
from pmsmlab.observers.reduced_order import (
    ReducedOrderCoefficients,
    ReducedOrderSettings,
    ReducedOrderState,
)
from pmsmlab.packed import pack
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor
from pmsmlab.plant.transforms import inverse_park, park

__all__ = [
    "InjectionCoefficients",
    "InjectionSettings",
    "InjectionState",
    "coefficients",
    "error_dynamics",
    "initial_state",
    "step",
    "update",
    "usable",
]


@dataclass(frozen=True)
class InjectionSettings(ObserverSettings):
    """Settings of the square-wave injection observer.

    Parameters
    ----------
    u_h : float
        Injection amplitude (V), below the voltage limit ``V_dc/√3``.
    w_r_lo, w_r_hi : float
        Crossover (electrical rad/s): injection alone below ``w_r_lo``, the model alone
        above ``w_r_hi`` (where the injection stops).
    min_saliency : float
        Smallest ``|L_q − L_d| / (L_q + L_d)`` the injection accepts.
    model : ReducedOrderSettings
        The reduced-order observer it blends with (its ``w_o`` is the angle loop's pole
        in both regimes).
    """

    prefix: ClassVar[str] = "injection"
    checks: ClassVar[dict[str, str]] = {
        "u_h": "positive",
        "w_r_lo": "non_negative",
        "w_r_hi": "positive",
        "min_saliency": "positive",
    }

    u_h: float = 40.0
    w_r_lo: float = 2.0 * math.pi * 5.0
    w_r_hi: float = 2.0 * math.pi * 10.0
    min_saliency: float = 0.05
    model: ReducedOrderSettings = field(default_factory=ReducedOrderSettings)

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.model, dict):
            object.__setattr__(self, "model", ReducedOrderSettings.from_mapping(self.model))
        if self.w_r_hi <= self.w_r_lo:
            raise ParameterError(
                f"{self.prefix}.w_r_hi",
                f"must exceed w_r_lo = {self.w_r_lo:g} rad/s, got {self.w_r_hi:g} rad/s",
            )


class InjectionCoefficients(NamedTuple):
    """The reduced-order observer's coefficients ``ro`` and the injection's: amplitude
    ``u_h`` (V), per-period admittances ``b_d``, ``b_q`` (A/V), the q axis' decay
    ``decay_q = e^{−R T_s/L_q} − 1``, crossover ``w_r_lo``, ``w_r_hi`` (rad/s)."""

    ro: ReducedOrderCoefficients
    u_h: float
    b_d: float
    b_q: float
    decay_q: float
    w_r_lo: float
    w_r_hi: float


class InjectionState(NamedTuple):
    """The reduced-order observer's state ``ro`` and the injection's: the sample and the
    applied voltage one period further back ``i_a2, i_b2`` (A), ``u_a2, u_b2`` (V), the sign
    ``sign`` and αβ value ``u_inj_a, u_inj_b`` (V) of the injection for the next period, the
    fundamental current ``i_f_a, i_f_b`` (A: the mean of the last two samples, which
    cancels the square wave), the last injection error ``eps_inj`` (rad) and the weight
    ``weight`` of the injection."""

    ro: ReducedOrderState
    i_a2: float
    i_b2: float
    u_a2: float
    u_b2: float
    sign: float
    u_inj_a: float
    u_inj_b: float
    i_f_a: float
    i_f_b: float
    eps_inj: float
    weight: float


def usable(motor: Motor, settings: InjectionSettings | None = None) -> str | None:
    """Why the injection cannot estimate the angle of ``motor``, or None when it can.

    Parameters
    ----------
    motor : Motor
        The motor (``L_d``, ``L_q``).
    settings : InjectionSettings, optional
        Gives ``min_saliency``.
    """
    s = settings or InjectionSettings()
    ratio = abs(motor.L_q - motor.L_d) / (motor.L_q + motor.L_d)
    if ratio < s.min_saliency:
        return (
            f"needs a salient motor: |L_q - L_d|/(L_q + L_d) = {ratio:.3g} is below "
            f"min_saliency = {s.min_saliency:g} (L_d = {motor.L_d:g} H, L_q = {motor.L_q:g} H): "
            f"the high-frequency current carries no angle"
        )
    return None


def coefficients(
    motor: Motor, inverter: InverterParams, settings: InjectionSettings | None = None
) -> np.ndarray:
    """The packed coefficient record (:class:`InjectionCoefficients`).

    Parameters
    ----------
    motor : Motor
        The observer's motor model (nominal parameters).
    inverter : InverterParams
        Gives ``T_s`` and the voltage limit ``V_dc/√3``.
    settings : InjectionSettings, optional
        Defaults when omitted.

    Raises
    ------
    ParameterError
        ``injection.motor`` on a motor without enough saliency (:func:`usable`);
        ``injection.u_h`` at or above the voltage limit; those of the reduced-order
        observer.
    """
    s = settings or InjectionSettings()
    reason = usable(motor, s)
    if reason is not None:
        raise ParameterError(f"{s.prefix}.motor", reason)
    if s.u_h >= inverter.v_linear_max:
        raise ParameterError(
            f"{s.prefix}.u_h",
            f"must be below the voltage limit V_dc/sqrt(3) = {inverter.v_linear_max:.6g} V, "
            f"got {s.u_h:g} V",
        )
    ro = reduced_order.coefficients(motor, inverter, s.model)
    T_s, R = inverter.T_s, motor.R
    b_d = -math.expm1(-R * T_s / motor.L_d) / R
    b_q = -math.expm1(-R * T_s / motor.L_q) / R
    return pack(
        InjectionCoefficients(
            ro=ro[0].tolist(),  # the nested record as a tuple, field by field
            u_h=float(s.u_h),
            b_d=b_d,
            b_q=b_q,
            decay_q=math.expm1(-R * T_s / motor.L_q),
            w_r_lo=float(s.w_r_lo),
            w_r_hi=float(s.w_r_hi),
        )
    )


def initial_state(
    c: np.ndarray,
    theta_e: float = 0.0,
    w_m: float = 0.0,
    i_alpha: float = 0.0,
    i_beta: float = 0.0,
) -> np.ndarray:
    """The packed state (:class:`InjectionState`) for a rotor believed at ``theta_e``; the
    first period's injection is ``+u_h`` on the estimated d axis.

    Parameters
    ----------
    c : numpy.ndarray
        The coefficients of :func:`coefficients`.
    theta_e : float
        Angle estimate at the first sample (rad).
    w_m : float
        Speed estimate (rad/s, mechanical).
    i_alpha, i_beta : float
        Current at the first sample (A).
    """
    k = c[0]
    ro_c = np.array([k["ro"]], dtype=c.dtype["ro"])
    ro = reduced_order.initial_state(ro_c, theta_e, w_m, i_alpha, i_beta)[0].tolist()
    w = _weight(abs(float(k["ro"]["n_p"]) * w_m), float(k["w_r_lo"]), float(k["w_r_hi"]))
    u_a, u_b = inverse_park(w * float(k["u_h"]), 0.0, theta_e)
    state = InjectionState(ro, i_alpha, i_beta, 0.0, 0.0, 1.0, u_a, u_b, i_alpha, i_beta, 0.0, w)
    return pack(state)


@nb.njit(cache=True, inline="always")
def _weight(w_abs, w_lo, w_hi):
    """Weight of the injection at the speed ``w_abs`` (rad/s): 1 below ``w_lo``, 0 above
    ``w_hi``, linear between."""
    return min(max((w_hi - w_abs) / (w_hi - w_lo), 0.0), 1.0)


@nb.njit(cache=True, inline="always")
def demodulate(c, s, i_a, i_b, p_a, p_b, u_a, u_b, theta):
    """The injection's angle error signal ``ε_inj ≈ −sin(2δ)/2`` (rad) at this sample, or
    NaN when the d-axis voltage changed by less than ``u_h/10`` between the last two
    periods.

    Parameters
    ----------
    c, s : numpy.record
        Coefficient and state records.
    i_a, i_b : float
        Current sampled now (A, αβ).
    p_a, p_b : float
        The previous sample (A, αβ).
    u_a, u_b : float
        Voltage applied over the previous period (V, αβ).
    theta : float
        The present angle estimate ``θ̂_k`` (rad).
    """
    d2_d, d2_q = park(i_a - 2.0 * p_a + s.i_a2, i_b - 2.0 * p_b + s.i_b2, theta)
    d1_d, d1_q = park(p_a - s.i_a2, p_b - s.i_b2, theta)
    du_d, du_q = park(u_a - s.u_a2, u_b - s.u_b2, theta)
    if abs(du_d) < 0.1 * c.u_h:
        return math.nan
    r_q = d2_q - c.b_q * du_q - c.decay_q * d1_q
    return r_q / ((c.b_d - c.b_q) * du_d)


@nb.njit(cache=True, inline="always")
def update(c, s, i_a, i_b, u_a, u_b):
    """One step on the records ``c = coefficients[0]``, ``s = state[0]`` (``s`` updated in
    place); for composing inside other compiled code. Arguments and returns as
    :func:`step`.

    Parameters
    ----------
    c, s : numpy.record
        Coefficient and state records.
    i_a, i_b, u_a, u_b : float
        As :func:`step`.
    """
    ro = s.ro
    p_a, p_b = ro.i_a, ro.i_b
    reduced_order.propagate(c.ro, ro, i_a, i_b, u_a, u_b)
    eps_inj = demodulate(c, s, i_a, i_b, p_a, p_b, u_a, u_b, ro.theta)
    eps_model = reduced_order.innovate(c.ro, ro)
    w = _weight(abs(ro.w), c.w_r_lo, c.w_r_hi)
    if math.isnan(eps_inj):
        eps_inj = 0.0  # no injection seen: its share holds the angle
    ro.eps = w * eps_inj + (1.0 - w) * eps_model
    s.eps_inj = eps_inj
    s.weight = w
    s.i_a2, s.i_b2 = p_a, p_b
    s.u_a2, s.u_b2 = u_a, u_b
    s.i_f_a = 0.5 * (i_a + p_a)
    s.i_f_b = 0.5 * (i_b + p_b)
    s.sign = -s.sign
    s.u_inj_a, s.u_inj_b = inverse_park(s.sign * w * c.u_h, 0.0, ro.theta + 0.5 * c.ro.T_s * ro.w)
    return ro.theta, ro.w / c.ro.n_p


@nb.njit(cache=True)
def step(c, s, i_alpha, i_beta, u_alpha, u_beta):
    """One sample of the observer. The loop adds the state's ``u_inj_a, u_inj_b`` to the
    voltage it applies over the next period, and gives that whole voltage back as
    ``u_alpha, u_beta`` at the next sample.

    Parameters
    ----------
    c : numpy.ndarray
        Coefficients (:func:`coefficients`).
    s : numpy.ndarray
        State (:func:`initial_state`), advanced in place.
    i_alpha, i_beta : float
        Stationary-frame current sampled now (A).
    u_alpha, u_beta : float
        Stationary-frame voltage applied over the previous period (V), injection included.

    Returns
    -------
    theta_e_est : float
        Estimated electrical angle at this sample (rad, in ``[−π, π)``).
    w_m_est : float
        Estimated mechanical speed at this sample (rad/s).
    """
    return update(c[0], s[0], i_alpha, i_beta, u_alpha, u_beta)


def error_dynamics(
    motor: Motor,
    inverter: InverterParams,
    settings: InjectionSettings | None,
    w_m: float,
    i_d: float,
    i_q: float,
) -> ErrorDynamics:
    """The linearized error dynamics: those of
    :func:`pmsmlab.observers.reduced_order.error_dynamics` with the angle loop driven by
    ``w (−δ) + (1 − w)(w_q − δ) = −δ + (1 − w) w_q`` (the injection's signal taken at its
    ideal slope ``−δ``), ``w`` the injection's weight at ``w_m``.

    Parameters
    ----------
    motor : Motor
        Nominal parameters.
    inverter : InverterParams
        Gives ``T_s``.
    settings : InjectionSettings or None
        Defaults when None.
    w_m : float
        Mechanical speed of the operating point (rad/s).
    i_d, i_q : float
        Sampled dq current (A).
    """
    st = settings or InjectionSettings()
    dyn = reduced_order.error_dynamics(motor, inverter, st.model, w_m, i_d, i_q)
    w = float(_weight(abs(motor.n_p * w_m), st.w_r_lo, st.w_r_hi))
    A = dyn.A.copy()
    A[2:4, 1] *= 1.0 - w
    return dyn._replace(A=A)


def error_state(c: np.ndarray, s: np.ndarray, theta_e: float, w_m: float) -> np.ndarray:
    """The state's error in the coordinates of :func:`error_dynamics`, given the truth.

    Parameters
    ----------
    c, s : numpy.ndarray
        Coefficients and state after a step.
    theta_e : float
        True electrical angle at that sample (rad).
    w_m : float
        True mechanical speed (rad/s).
    """
    ro_c = np.array([c[0]["ro"]], dtype=c.dtype["ro"])
    ro_s = np.array([s[0]["ro"]], dtype=s.dtype["ro"])
    return reduced_order.error_state(ro_c, ro_s, theta_e, w_m)
