"""Reduced-order flux observer in estimated rotor coordinates with speed adaptation
(Hinkkanen, Saarakkala, Awan, Mölsä and Tuovinen, IEEE TIA 2018) (docs/model.md,
"Observers: reduced-order flux observer").

Continuous form, in the coordinates of the estimated rotor (angle ``θ̂_e``, turning at
``ω_c``), ``ψ̂`` the stator-flux estimate, ``î``, ``û`` the measured current and the applied
voltage turned into those coordinates::

    e_o = L î + ψ_f − ψ̂                    (flux error: current model minus estimate)
    ψ_a = ψ_f + (L_d − L_q) conj(î)         (auxiliary flux)
    dψ̂/dt = û − R î − j ω_c ψ̂ + 2 σ ψ_a Re(e_o/ψ_a)
    ε = −Im(e_o/ψ_a)                        (≈ −δ: the angle error signal)
    dθ̂_e/dt = ω_c = ω̂_r + k_1 ε,   dω̂_r/dt = k_2 ε

The correction ``k_o1 e_o + k_o2 conj(e_o)`` with ``k_o1 = σ``, ``k_o2 = σ ψ_a/conj(ψ_a)``
is ``2 σ ψ_a Re(e_o/ψ_a)``: it decouples the flux error from the angle error, whose
linearized dynamics are then ``s² + 2 σ s + ω_r²`` (flux) and the double pole of the angle
and speed loop. ``σ = σ_0 + ζ_∞ |ω̂_r|``, ``σ_0 = R/4 (1/L_d + 1/L_q)`` by default (poles at
zero speed ``0`` and ``−2 σ_0``); ``ω̂_r`` is the electrical speed.

Discretization at the control period: turned back to the stationary frame the observer is
the voltage model plus the correction (the frame's rotation ``−j ω_c ψ̂`` is the change of
coordinates), so the flux integrates exactly as :func:`pmsmlab.observers.base.flux_increment`
plus the correction of the previous sample held over the period (forward Euler); the angle
and speed follow :func:`pmsmlab.observers.base.track` with the error of the previous sample
(double pole at ``e^{−w_o T_s}``), so the angle used at sample ``k`` is known before its
current is read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.errors import ParameterError
from pmsmlab.observers.base import (
    ObserverSettings,
    auxiliary_flux,
    check_rate,
    double_pole_gains,
    flux_error,
    flux_increment,
    model_flux,
    track,
    wrap,
)
from pmsmlab.observers.linear import ErrorDynamics, complex_matrix, rotation
from pmsmlab.packed import pack
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import non_negative
from pmsmlab.plant.transforms import inverse_park, park

__all__ = [
    "ReducedOrderCoefficients",
    "ReducedOrderSettings",
    "ReducedOrderState",
    "coefficients",
    "error_dynamics",
    "error_state",
    "initial_state",
    "step",
    "update",
]


@dataclass(frozen=True)
class ReducedOrderSettings(ObserverSettings):
    """Settings of the reduced-order flux observer.

    Parameters
    ----------
    sigma_0 : float or None
        Flux-observer attenuation at zero speed (rad/s); None: ``R/4 (1/L_d + 1/L_q)`` of
        the motor.
    zeta_inf : float
        Damping of the flux-error poles at high speed: ``σ = σ_0 + ζ_∞ |ω̂_r|``.
    w_o : float
        Angle and speed estimation pole (rad/s), a double pole, below ``π/T_s``.
    """

    prefix: ClassVar[str] = "reduced_order"
    checks: ClassVar[dict[str, str]] = {"zeta_inf": "non_negative", "w_o": "positive"}

    sigma_0: float | None = None
    zeta_inf: float = 0.2
    w_o: float = 2.0 * math.pi * 50.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.sigma_0 is not None:
            object.__setattr__(
                self, "sigma_0", non_negative(f"{self.prefix}.sigma_0", self.sigma_0)
            )

    def sigma(self, motor: Motor) -> float:
        """``σ_0`` (rad/s) for ``motor``.

        Parameters
        ----------
        motor : Motor
            Gives ``R, L_d, L_q`` for the default.
        """
        if self.sigma_0 is not None:
            return self.sigma_0
        return 0.25 * motor.R * (1.0 / motor.L_d + 1.0 / motor.L_q)


class ReducedOrderCoefficients(NamedTuple):
    """What the compiled step reads: ``T_s`` (s), ``R`` (Ω), ``L_d``, ``L_q`` (H),
    ``psi_f`` (V s), ``n_p``, ``sigma_0`` (rad/s), ``zeta``, ``sigma_max = 1/(2 T_s)``
    (rad/s: the sampled correction is dead-beat there), angle/speed gains ``k_1`` (rad/s),
    ``k_2`` (rad²/s²)."""

    T_s: float
    R: float
    L_d: float
    L_q: float
    psi_f: float
    n_p: float
    sigma_0: float
    zeta: float
    sigma_max: float
    k_1: float
    k_2: float


class ReducedOrderState(NamedTuple):
    """The state after the step of sample ``k``: flux estimate ``psi_a, psi_b`` (V s, αβ,
    at the sample), the sample ``i_a, i_b`` (A), the correction ``c_a, c_b`` for the next
    period (V, αβ), the angle ``theta`` (rad) and electrical speed ``w`` (rad/s) used at
    the sample, and the error signal ``eps`` (rad) the next step integrates."""

    psi_a: float
    psi_b: float
    i_a: float
    i_b: float
    c_a: float
    c_b: float
    theta: float
    w: float
    eps: float


def coefficients(
    motor: Motor, inverter: InverterParams, settings: ReducedOrderSettings | None = None
) -> np.ndarray:
    """The packed coefficient record (:class:`ReducedOrderCoefficients`).

    Parameters
    ----------
    motor : Motor
        The observer's motor model (nominal parameters).
    inverter : InverterParams
        Gives the control period ``T_s``.
    settings : ReducedOrderSettings, optional
        Defaults when omitted.

    Raises
    ------
    ParameterError
        ``reduced_order.w_o`` at or above ``π/T_s``; ``reduced_order.sigma_0`` above
        ``1/(2 T_s)``.
    """
    s = settings or ReducedOrderSettings()
    T_s = inverter.T_s
    check_rate(f"{s.prefix}.w_o", s.w_o, T_s)
    sigma_0 = s.sigma(motor)
    if 2.0 * sigma_0 * T_s > 1.0:
        raise ParameterError(
            f"{s.prefix}.sigma_0",
            f"must be at most 1/(2 T_s) = {0.5 / T_s:g} rad/s, got {sigma_0:g} rad/s",
        )
    k_1, k_2 = double_pole_gains(s.w_o, T_s)
    return pack(
        ReducedOrderCoefficients(
            T_s=float(T_s),
            R=float(motor.R),
            L_d=float(motor.L_d),
            L_q=float(motor.L_q),
            psi_f=float(motor.lambda_m),
            n_p=float(motor.n_p),
            sigma_0=float(sigma_0),
            zeta=float(s.zeta_inf),
            sigma_max=0.5 / T_s,
            k_1=k_1,
            k_2=k_2,
        )
    )


def initial_state(
    c: np.ndarray,
    theta_e: float = 0.0,
    w_m: float = 0.0,
    i_alpha: float = 0.0,
    i_beta: float = 0.0,
) -> np.ndarray:
    """The packed state (:class:`ReducedOrderState`) for a rotor believed at ``theta_e``.

    Parameters
    ----------
    c : numpy.ndarray
        The coefficients of :func:`coefficients`.
    theta_e : float
        Angle estimate at the first sample (rad).
    w_m : float
        Speed estimate (rad/s, mechanical).
    i_alpha, i_beta : float
        Current at the first sample (A); the flux starts at the model's ``ψ_f + L i``.
    """
    k = c[0]
    psi_a, psi_b = model_flux(
        theta_e, i_alpha, i_beta, float(k["psi_f"]), float(k["L_d"]), float(k["L_q"])
    )
    w_r = float(k["n_p"]) * w_m
    return pack(ReducedOrderState(psi_a, psi_b, i_alpha, i_beta, 0.0, 0.0, theta_e, w_r, 0.0))


@nb.njit(cache=True, inline="always")
def propagate(c, s, i_a, i_b, u_a, u_b):
    """The flux to this sample and the angle and speed to use at it (in place on ``s``).

    Parameters
    ----------
    c, s : numpy.record
        Coefficient and state records.
    i_a, i_b : float
        Current sampled now (A, αβ).
    u_a, u_b : float
        Voltage applied over the previous period (V, αβ).
    """
    d_a, d_b = flux_increment(s.i_a, s.i_b, i_a, i_b, u_a, u_b, c.R, c.T_s)
    s.psi_a += d_a + c.T_s * s.c_a
    s.psi_b += d_b + c.T_s * s.c_b
    s.i_a = i_a
    s.i_b = i_b
    s.theta, s.w = track(s.theta, s.w, s.eps, c.k_1, c.k_2, c.T_s)


@nb.njit(cache=True, inline="always")
def innovate(c, s):
    """The flux error at this sample in estimated rotor coordinates; sets the correction
    ``c_a, c_b`` of the next period and returns the model's angle error signal.

    Parameters
    ----------
    c, s : numpy.record
        Coefficient and state records (after :func:`propagate`).

    Returns
    -------
    eps : float
        ``−Im(e_o/ψ_a)`` (rad).
    """
    i_d, i_q = park(s.i_a, s.i_b, s.theta)
    p_d, p_q = park(s.psi_a, s.psi_b, s.theta)
    e_d = c.L_d * i_d + c.psi_f - p_d
    e_q = c.L_q * i_q - p_q
    a_d = c.psi_f + (c.L_d - c.L_q) * i_d  # ψ_a = ψ_f + (L_d − L_q) conj(î)
    a_q = (c.L_q - c.L_d) * i_q
    n = a_d * a_d + a_q * a_q
    q_re = (e_d * a_d + e_q * a_q) / n  # e_o / ψ_a
    q_im = (e_q * a_d - e_d * a_q) / n
    sigma = min(c.sigma_0 + c.zeta * abs(s.w), c.sigma_max)
    s.c_a, s.c_b = inverse_park(2.0 * sigma * q_re * a_d, 2.0 * sigma * q_re * a_q, s.theta)
    return -q_im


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
    propagate(c, s, i_a, i_b, u_a, u_b)
    s.eps = innovate(c, s)
    return s.theta, s.w / c.n_p


@nb.njit(cache=True)
def step(c, s, i_alpha, i_beta, u_alpha, u_beta):
    """One sample of the observer.

    Parameters
    ----------
    c : numpy.ndarray
        Coefficients (:func:`coefficients`).
    s : numpy.ndarray
        State (:func:`initial_state`), advanced in place.
    i_alpha, i_beta : float
        Stationary-frame current sampled now (A).
    u_alpha, u_beta : float
        Stationary-frame voltage applied over the previous period (V).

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
    settings: ReducedOrderSettings | None,
    w_m: float,
    i_d: float,
    i_q: float,
) -> ErrorDynamics:
    """The step's error dynamics linearized at a constant-speed operating point.

    States: the flux error normalized by the auxiliary flux, ``w = (ψ̂ − ψ)/ψ_a``
    (``w_d, w_q``, true rotor frame, at the sample), the angle error ``δ`` (rad) and the
    electrical speed error ``dw_r`` (rad/s) used at the sample. With ``φ = ω_r T_s``::

        w_{k+1}   = e^{−jφ} diag(1 − 2 σ T_s, 1) w_k + f_k/ψ_a
        ε_k       = w_q,k − δ_k
        δ_{k+1}   = δ_k + T_s (dw_r,k + k_1 ε_k)
        dw_r,k+1  = dw_r,k + T_s k_2 ε_k

    (``e_o ≈ −ψ_a w + j δ ψ_a``: the correction acts on ``w_d`` alone and the angle loop is
    driven by ``w_q``; the flux poles are those of ``s² + 2 σ s + ω_r²`` sampled).

    Parameters
    ----------
    motor : Motor
        Nominal parameters.
    inverter : InverterParams
        Gives ``T_s``.
    settings : ReducedOrderSettings or None
        Defaults when None.
    w_m : float
        Mechanical speed of the operating point (rad/s).
    i_d, i_q : float
        Sampled dq current (A).
    """
    st = settings or ReducedOrderSettings()
    T_s = inverter.T_s
    k_1, k_2 = double_pole_gains(check_rate("reduced_order.w_o", st.w_o, T_s), T_s)
    w_r = motor.n_p * w_m
    psi_a = auxiliary_flux(motor.lambda_m, motor.L_d, motor.L_q, i_d, i_q)
    sigma = min(st.sigma(motor) + st.zeta_inf * abs(w_r), 0.5 / T_s)
    A = np.zeros((4, 4))
    A[0:2, 0:2] = rotation(w_r * T_s) @ np.diag([1.0 - 2.0 * sigma * T_s, 1.0])
    A[2] = [0.0, T_s * k_1, 1.0 - T_s * k_1, T_s]
    A[3] = [0.0, T_s * k_2, -T_s * k_2, 1.0]
    B = np.zeros((4, 2))
    B[0:2] = complex_matrix(1.0 / psi_a)
    C = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0 / motor.n_p]])
    return ErrorDynamics(A, B, C, T_s, ("w_d", "w_q", "delta", "dw_r"))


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
    k, x = c[0], s[0]
    L_d, L_q, psi_f = float(k["L_d"]), float(k["L_q"]), float(k["psi_f"])
    i_a, i_b = float(x["i_a"]), float(x["i_b"])
    e = complex(
        *flux_error(float(x["psi_a"]), float(x["psi_b"]), i_a, i_b, theta_e, psi_f, L_d, L_q)
    )
    w = e / auxiliary_flux(psi_f, L_d, L_q, *park(i_a, i_b, theta_e))
    delta = float(wrap(float(x["theta"]) - theta_e))
    return np.array([w.real, w.imag, delta, float(x["w"]) - float(k["n_p"]) * w_m])
