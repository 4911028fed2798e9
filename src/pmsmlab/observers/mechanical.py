"""Speed and load-torque observer: a Luenberger observer on the rigid mechanics (docs/model.md,
"Observers: speed and load torque").

Model, the load torque a constant to be estimated (``θ_e`` electrical, ``ω_m``
mechanical)::

    dθ_e/dt = n_p ω_m,   J dω_m/dt = T_e − T_L − B_m ω_m,   dT_L/dt = 0

sampled exactly for the electrical torque ``T_e`` held over the period (zero-order hold:
``x_{k+1} = Φ x_k + Γ T_e,k``), with ``T_e = 1.5 n_p (ψ_f i_q + (L_d − L_q) i_d i_q)`` from
the current at the sample, turned at the measured angle. The measurement is an angle
``θ_e,k`` (an encoder's, or a flux observer's estimate). Current-estimator form::

    ν_k = wrap(θ_e,k − θ̂⁻_k),   x̄_k = x̂⁻_k + M ν_k,   x̂⁻_{k+1} = Φ x̄_k + Γ T_e,k

so the estimate at a sample uses that sample's angle. ``L = Φ M`` places the three error
poles of ``Φ − L C`` at ``z = e^{−α T_s}`` (Ackermann's formula); with exact parameters the
steady state at constant speed and load is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import control
import numba as nb
import numpy as np

from pmsmlab.observers.base import ObserverSettings, check_rate, wrap
from pmsmlab.observers.linear import ErrorDynamics
from pmsmlab.packed import pack
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor
from pmsmlab.plant.transforms import park

__all__ = [
    "MechanicalCoefficients",
    "MechanicalSettings",
    "MechanicalState",
    "coefficients",
    "error_dynamics",
    "initial_state",
    "step",
    "update",
]


@dataclass(frozen=True)
class MechanicalSettings(ObserverSettings):
    """Settings of the speed and load-torque observer.

    Parameters
    ----------
    alpha : float
        The triple error pole (rad/s), below ``π/T_s``.
    """

    prefix: ClassVar[str] = "mechanical"
    checks: ClassVar[dict[str, str]] = {"alpha": "positive"}

    alpha: float = 2.0 * math.pi * 20.0


class MechanicalCoefficients(NamedTuple):
    """What the compiled step reads: ``T_s`` (s), ``n_p``, ``psi_f`` (V s), ``dL = L_d − L_q``
    (H), the transition ``Φ = [[1, p01, p02], [0, p11, p12], [0, 0, 1]]``, the torque input
    ``Γ = [g0, g1, 0]``, the gain ``M = [m0, m1, m2]``."""

    T_s: float
    n_p: float
    psi_f: float
    dL: float
    p01: float
    p02: float
    p11: float
    p12: float
    g0: float
    g1: float
    m0: float
    m1: float
    m2: float


class MechanicalState(NamedTuple):
    """The predicted estimate for the next sample: ``theta`` (rad, electrical), ``w_m``
    (rad/s), ``T_L`` (N m); and the filtered load torque at the last sample ``T_L_est``
    (N m)."""

    theta: float
    w_m: float
    T_L: float
    T_L_est: float


def _model(motor: Motor, T_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``Φ`` (3×3) and ``Γ`` (3,) of the sampled mechanics."""
    F = np.zeros((4, 4))  # [θ_e, ω_m, T_L, T_e]
    F[0, 1] = motor.n_p
    F[1, 1:4] = [-motor.B_m / motor.J, -1.0 / motor.J, 1.0 / motor.J]
    from scipy.linalg import expm  # heavy (0.4 s): imported by the analyses that use it

    P = expm(F * T_s)
    return P[0:3, 0:3], P[0:3, 3]


def _gain(Phi: np.ndarray, alpha: float, T_s: float) -> np.ndarray:
    """``M`` with the poles of ``Φ (I − M C)`` at ``e^{−α T_s}`` (triple)."""
    C = np.array([[1.0, 0.0, 0.0]])
    p = math.exp(-alpha * T_s)
    L = np.asarray(control.acker(Phi.T, C.T, [p, p, p])).reshape(3)
    return np.linalg.solve(Phi, L)


def coefficients(
    motor: Motor, inverter: InverterParams, settings: MechanicalSettings | None = None
) -> np.ndarray:
    """The packed coefficient record (:class:`MechanicalCoefficients`).

    Parameters
    ----------
    motor : Motor
        The observer's model (``J``, ``B_m``, ``n_p``, ``lambda_m``, ``L_d``, ``L_q``).
    inverter : InverterParams
        Gives ``T_s``.
    settings : MechanicalSettings, optional
        Defaults when omitted.

    Raises
    ------
    ParameterError
        ``mechanical.alpha`` at or above ``π/T_s``.
    """
    s = settings or MechanicalSettings()
    T_s = inverter.T_s
    check_rate(f"{s.prefix}.alpha", s.alpha, T_s)
    Phi, Gam = _model(motor, T_s)
    M = _gain(Phi, s.alpha, T_s)
    return pack(
        MechanicalCoefficients(
            T_s=float(T_s),
            n_p=float(motor.n_p),
            psi_f=float(motor.lambda_m),
            dL=float(motor.L_d - motor.L_q),
            p01=float(Phi[0, 1]),
            p02=float(Phi[0, 2]),
            p11=float(Phi[1, 1]),
            p12=float(Phi[1, 2]),
            g0=float(Gam[0]),
            g1=float(Gam[1]),
            m0=float(M[0]),
            m1=float(M[1]),
            m2=float(M[2]),
        )
    )


def initial_state(
    c: np.ndarray, theta_e: float = 0.0, w_m: float = 0.0, T_L: float = 0.0
) -> np.ndarray:
    """The packed state (:class:`MechanicalState`): the prediction for the first sample.

    Parameters
    ----------
    c : numpy.ndarray
        The coefficients (unused: every observer's ``initial_state`` takes them).
    theta_e : float
        Angle (rad, electrical).
    w_m : float
        Speed (rad/s, mechanical).
    T_L : float
        Load torque (N m).
    """
    return pack(MechanicalState(float(theta_e), float(w_m), float(T_L), float(T_L)))


@nb.njit(cache=True, inline="always")
def update(c, s, theta_e, i_a, i_b):
    """One step on the records ``c = coefficients[0]``, ``s = state[0]`` (``s`` updated in
    place); for composing inside other compiled code. Arguments and returns as
    :func:`step`.

    Parameters
    ----------
    c, s : numpy.record
        Coefficient and state records.
    theta_e, i_a, i_b : float
        As :func:`step`.
    """
    nu = wrap(theta_e - s.theta)
    th = s.theta + c.m0 * nu
    w = s.w_m + c.m1 * nu
    T_L = s.T_L + c.m2 * nu
    i_d, i_q = park(i_a, i_b, theta_e)
    T_e = 1.5 * c.n_p * (c.psi_f + c.dL * i_d) * i_q
    s.theta = wrap(th + c.p01 * w + c.p02 * T_L + c.g0 * T_e)
    s.w_m = c.p11 * w + c.p12 * T_L + c.g1 * T_e
    s.T_L = T_L
    s.T_L_est = T_L
    return wrap(th), w


@nb.njit(cache=True)
def step(c, s, theta_e, i_alpha, i_beta):
    """One sample of the observer.

    Parameters
    ----------
    c : numpy.ndarray
        Coefficients (:func:`coefficients`).
    s : numpy.ndarray
        State (:func:`initial_state`), advanced in place.
    theta_e : float
        Measured (or flux-observed) electrical angle at this sample (rad).
    i_alpha, i_beta : float
        Stationary-frame current sampled now (A): with ``theta_e`` it gives the torque
        held over the coming period.

    Returns
    -------
    theta_e_est : float
        Filtered electrical angle (rad, in ``[−π, π)``).
    w_m_est : float
        Estimated mechanical speed (rad/s); the load torque is the state's ``T_L_est``.
    """
    return update(c[0], s[0], theta_e, i_alpha, i_beta)


def error_dynamics(
    motor: Motor,
    inverter: InverterParams,
    settings: MechanicalSettings | None = None,
    w_m: float = 0.0,
    i_d: float = 0.0,
    i_q: float = 0.0,
) -> ErrorDynamics:
    """The observer's error dynamics (linear: the same at every operating point).

    States: the predicted errors of ``θ_e`` (rad), ``ω_m`` (rad/s), ``T_L`` (N m),
    ``e_{k+1} = Φ (I − M C) e_k + B [ΔT_e, Δθ]``: inputs an error of the torque the model
    is given (N m, ``T_e`` model minus truth) and an error of the measured angle (rad);
    outputs the filtered errors ``(I − M C) e + M Δθ`` of the angle and the speed.

    Parameters
    ----------
    motor : Motor
        Nominal parameters.
    inverter : InverterParams
        Gives ``T_s``.
    settings : MechanicalSettings, optional
        Defaults when omitted.
    w_m, i_d, i_q : float
        The operating point (unused: the model is linear).
    """
    st = settings or MechanicalSettings()
    T_s = inverter.T_s
    Phi, Gam = _model(motor, T_s)
    M = _gain(Phi, check_rate("mechanical.alpha", st.alpha, T_s), T_s)
    I_MC = np.eye(3) - np.outer(M, [1.0, 0.0, 0.0])
    A = Phi @ I_MC
    B = np.column_stack([Gam, Phi @ M])
    D = np.column_stack([np.zeros(2), M[0:2]])
    return ErrorDynamics(A, B, I_MC[0:2], T_s, ("d_theta", "d_w_m", "d_T_L"), D)
