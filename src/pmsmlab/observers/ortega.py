"""Nonlinear flux observer with a PLL (Ortega, Praly, Astolfi, Lee and Nam, IEEE TCST 2011),
with the active flux for a salient motor (docs/model.md, "Observers: nonlinear flux
observer").

Continuous form, stationary frame, ``x̂`` the stator-flux estimate::

    η = x̂ − L_q i                      (active flux; magnitude m = ψ_f + (L_d − L_q) i_d)
    dx̂/dt = u − R i + (g/2) η (1 − |η|²/m²)
    θ̂_e = arg η + π/2                  (η lies on the d axis, at θ_e − π/2)

``g = γ m²`` is the rate at which the magnitude error decays (rad/s), scheduled with the
speed as ``g = g_0 + 2 ζ |ω̂_r|`` (capped at ``1/T_s``); on a surface motor its
linearized error poles are the roots of ``s² + g s + ω_r²`` (damping ``ζ`` at high speed).
``i_d`` in ``m`` is the current on the estimated d axis. The speed comes from a PLL on
``θ̂_e``: ``e = sin(θ̂_e − θ_pll)``, the loop of :func:`pmsmlab.observers.base.track`
with its double pole at ``e^{−ω_pll T_s}``.

Discretization at the control period: the flux integrates the voltage model of
:func:`pmsmlab.observers.base.flux_increment` (the applied voltage exactly, the resistive
drop by the trapezoid) plus the magnitude correction computed at the previous sample
(forward Euler); the angle is read from the flux at the sample itself.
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
from pmsmlab.observers.linear import ErrorDynamics, rotation
from pmsmlab.packed import pack
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor

__all__ = [
    "OrtegaCoefficients",
    "OrtegaSettings",
    "OrtegaState",
    "coefficients",
    "error_dynamics",
    "error_state",
    "initial_state",
    "step",
    "update",
]

HALF_PI = 0.5 * math.pi


@dataclass(frozen=True)
class OrtegaSettings(ObserverSettings):
    """Settings of the nonlinear flux observer with a PLL.

    Parameters
    ----------
    g_0 : float
        Decay rate of the flux-magnitude error at zero speed (rad/s), ``g_0 T_s <= 1``.
    zeta : float
        Damping of the flux-error poles at high speed: ``g = g_0 + 2 ζ |ω̂_r|``
        (``ζ = 0.5`` gives the angle error of a resistance error the classical
        ``ΔR i_q / (ω_r ψ_f)`` at high speed).
    w_pll : float
        PLL bandwidth (rad/s): its double pole, below the Nyquist rate ``π/T_s``.
    """

    prefix: ClassVar[str] = "ortega"
    checks: ClassVar[dict[str, str]] = {
        "g_0": "positive",
        "zeta": "non_negative",
        "w_pll": "positive",
    }

    g_0: float = 50.0
    zeta: float = 0.5
    w_pll: float = 2.0 * math.pi * 50.0


class OrtegaCoefficients(NamedTuple):
    """What the compiled step reads: ``T_s`` (s), ``R`` (Ω), ``L_q`` (H), ``psi_f`` (V s),
    ``dL = L_d − L_q`` (H), ``n_p``, ``g_0`` (rad/s), ``two_zeta``, ``g_max = 1/T_s``
    (rad/s), PLL gains ``k_1`` (rad/s), ``k_2`` (rad²/s²)."""

    T_s: float
    R: float
    L_q: float
    psi_f: float
    dL: float
    n_p: float
    g_0: float
    two_zeta: float
    g_max: float
    k_1: float
    k_2: float


class OrtegaState(NamedTuple):
    """The observer's state after the step of sample ``k``: flux estimate ``psi_a, psi_b``
    (V s, αβ, at the sample), the sample ``i_a, i_b`` (A), the correction ``c_a, c_b`` for
    the next period (V), the flux angle ``theta`` (rad), the PLL's angle ``theta_pll``
    (rad) and speed ``w_pll`` (rad/s, electrical) at the sample and its phase error
    ``e_pll`` (rad), which the next step integrates."""

    psi_a: float
    psi_b: float
    i_a: float
    i_b: float
    c_a: float
    c_b: float
    theta: float
    theta_pll: float
    w_pll: float
    e_pll: float


def coefficients(
    motor: Motor, inverter: InverterParams, settings: OrtegaSettings | None = None
) -> np.ndarray:
    """The packed coefficient record (:class:`OrtegaCoefficients`).

    Parameters
    ----------
    motor : Motor
        The observer's motor model (nominal parameters).
    inverter : InverterParams
        Gives the control period ``T_s``.
    settings : OrtegaSettings, optional
        Defaults when omitted.

    Raises
    ------
    ParameterError
        ``ortega.w_pll`` at or above ``π/T_s``; ``ortega.g_0`` above ``1/T_s``.
    """
    s = settings or OrtegaSettings()
    T_s = inverter.T_s
    check_rate(f"{s.prefix}.w_pll", s.w_pll, T_s)
    if s.g_0 * T_s > 1.0:
        raise ParameterError(
            f"{s.prefix}.g_0",
            f"must be at most 1/T_s = {1.0 / T_s:g} rad/s (the sampled correction "
            f"overshoots beyond), got {s.g_0:g} rad/s",
        )
    k_1, k_2 = double_pole_gains(s.w_pll, T_s)
    return pack(
        OrtegaCoefficients(
            T_s=float(T_s),
            R=float(motor.R),
            L_q=float(motor.L_q),
            psi_f=float(motor.lambda_m),
            dL=float(motor.L_d - motor.L_q),
            n_p=float(motor.n_p),
            g_0=float(s.g_0),
            two_zeta=2.0 * float(s.zeta),
            g_max=1.0 / T_s,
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
    """The packed state (:class:`OrtegaState`) for a rotor believed at ``theta_e``.

    Parameters
    ----------
    c : numpy.ndarray
        The coefficients of :func:`coefficients`.
    theta_e : float
        Initial angle estimate (rad).
    w_m : float
        Initial speed estimate (rad/s, mechanical).
    i_alpha, i_beta : float
        The current at the first sample (A); the flux starts at the model's
        ``ψ_f + L i`` at ``theta_e``.
    """
    k = c[0]
    L_q = float(k["L_q"])
    L_d = float(k["dL"]) + L_q
    psi_a, psi_b = model_flux(theta_e, i_alpha, i_beta, float(k["psi_f"]), L_d, L_q)
    w_r = float(k["n_p"]) * w_m
    return pack(OrtegaState(psi_a, psi_b, i_alpha, i_beta, 0.0, 0.0, theta_e, theta_e, w_r, 0.0))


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
    d_a, d_b = flux_increment(s.i_a, s.i_b, i_a, i_b, u_a, u_b, c.R, c.T_s)
    psi_a = s.psi_a + d_a + c.T_s * s.c_a
    psi_b = s.psi_b + d_b + c.T_s * s.c_b
    eta_a = psi_a - c.L_q * i_a
    eta_b = psi_b - c.L_q * i_b
    theta = wrap(math.atan2(eta_b, eta_a) + HALF_PI)
    i_d = i_a * math.sin(theta) - i_b * math.cos(theta)  # park(i, θ̂)[0]
    m = c.psi_f + c.dL * i_d
    theta_pll, w_pll = track(s.theta_pll, s.w_pll, s.e_pll, c.k_1, c.k_2, c.T_s)
    g = min(c.g_0 + c.two_zeta * abs(w_pll), c.g_max)
    h = 0.5 * g * (1.0 - (eta_a * eta_a + eta_b * eta_b) / (m * m))
    s.psi_a = psi_a
    s.psi_b = psi_b
    s.i_a = i_a
    s.i_b = i_b
    s.c_a = h * eta_a
    s.c_b = h * eta_b
    s.theta = theta
    s.theta_pll = theta_pll
    s.w_pll = w_pll
    s.e_pll = math.sin(theta - theta_pll)
    return theta, w_pll / c.n_p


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
        Estimated mechanical speed (rad/s): the PLL's at this sample (its phase error at
        this sample enters at the next).
    """
    return update(c[0], s[0], i_alpha, i_beta, u_alpha, u_beta)


def error_dynamics(
    motor: Motor,
    inverter: InverterParams,
    settings: OrtegaSettings | None,
    w_m: float,
    i_d: float,
    i_q: float,
) -> ErrorDynamics:
    """The step's error dynamics linearized at a constant-speed operating point.

    States: flux error ``e_d, e_q`` (V s, true rotor frame, at the sample), PLL angle
    error ``d_pll`` (rad), PLL speed error ``dw_r`` (rad/s, electrical). With
    ``ψ_A = ψ_f + (L_d − L_q) i_d``, ``κ = (L_d − L_q) i_q / ψ_A``, ``φ = ω_r T_s``::

        e_{k+1} = e^{−jφ} [[1 − g T_s, g κ T_s], [0, 1]] e_k + f_k
        δ_k     = e_q,k / ψ_A
        d_pll,k+1 = d_pll,k + T_s (dw_r,k + k_1 (δ_k − d_pll,k))
        dw_r,k+1  = dw_r,k + T_s k_2 (δ_k − d_pll,k)

    (the correction is radial, along the d axis, and through ``m(î_d)`` also feels the
    tangential error: ``κ``). On a surface motor the flux-error poles are those of
    ``s² + g s + ω_r²`` sampled.

    Parameters
    ----------
    motor : Motor
        Nominal parameters.
    inverter : InverterParams
        Gives ``T_s``.
    settings : OrtegaSettings or None
        Defaults when None.
    w_m : float
        Mechanical speed of the operating point (rad/s).
    i_d, i_q : float
        Sampled dq current (A).
    """
    st = settings or OrtegaSettings()
    T_s = inverter.T_s
    k_1, k_2 = double_pole_gains(check_rate("ortega.w_pll", st.w_pll, T_s), T_s)
    w_r = motor.n_p * w_m
    psi_A = auxiliary_flux(motor.lambda_m, motor.L_d, motor.L_q, i_d, i_q).real
    kappa = (motor.L_d - motor.L_q) * i_q / psi_A
    g = min(st.g_0 + 2.0 * st.zeta * abs(w_r), 1.0 / T_s)
    A = np.zeros((4, 4))
    A[0:2, 0:2] = rotation(w_r * T_s) @ np.array([[1.0 - g * T_s, g * kappa * T_s], [0.0, 1.0]])
    A[2] = [0.0, T_s * k_1 / psi_A, 1.0 - T_s * k_1, T_s]
    A[3] = [0.0, T_s * k_2 / psi_A, -T_s * k_2, 1.0]
    B = np.zeros((4, 2))
    B[0:2] = np.eye(2)
    C = np.array([[0.0, 1.0 / psi_A, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0 / motor.n_p]])
    return ErrorDynamics(A, B, C, T_s, ("e_d", "e_q", "d_pll", "dw_r"))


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
    L_q = float(k["L_q"])
    L_d = float(k["dL"]) + L_q
    e_d, e_q = flux_error(
        float(x["psi_a"]),
        float(x["psi_b"]),
        float(x["i_a"]),
        float(x["i_b"]),
        theta_e,
        float(k["psi_f"]),
        L_d,
        L_q,
    )
    d_pll = float(wrap(float(x["theta_pll"]) - theta_e))
    return np.array([e_d, e_q, d_pll, float(x["w_pll"]) - float(k["n_p"]) * w_m])
