"""Open-loop I-f start of a surface motor from standstill with an unknown rotor angle, handing
over to a model-based observer (docs/model.md, "Observers: start-up").

A current of magnitude ``i_f`` is held on the q axis of a frame at angle ``θ_f`` that the
start-up turns itself: first at rest (``t_align``, the current ramped up over its first
half: the rotor's d axis swings onto the current), then with the frame speed ``ω_f``
ramped from 0 to ``w_r_end`` over ``t_ramp``, then held. The rotor follows the current
with a load angle ``λ`` (the torque is ``1.5 n_p ψ_f i_f sin λ``): its angle is
``θ_f + π/2 − λ``, ``0 ≤ λ < π/2`` while it keeps step.

The current regulator works in the frame: the feed-forward ``(R + j ω_f L) i*`` and a PI on
the error with the internal-model gains ``k_p = α_c L``, ``k_i = α_c R`` (closed loop
``α_c``). ``α_c`` is kept well below the shaft's swing frequency on purpose: the current is
then voltage-fed on that time scale and the back-EMF of a swinging rotor drives currents that
damp the swing (a current held stiff would leave the rotor's oscillation undamped).

Hand-over: while ``ω_f = w_r_end`` the observer run beside the start-up (it sees the same
currents and voltages) must agree for ``n_ok`` consecutive periods: its speed within
``tol`` of ``ω_f`` and its angle on the physical side, ``λ̂ = θ_f + π/2 − θ̂_e`` in
``[−0.1, π/2)`` rad; then ``status`` 1 (the controller takes the observer's angle). No
agreement within ``t_hold``: status −1 (failed, nothing is guessed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.observers.base import ObserverSettings, check_rate, wrap
from pmsmlab.packed import pack
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import whole
from pmsmlab.plant.transforms import inverse_park, park

__all__ = [
    "IfCoefficients",
    "IfSettings",
    "IfState",
    "coefficients",
    "initial_state",
    "step",
    "update",
]

HALF_PI = 0.5 * math.pi


@dataclass(frozen=True)
class IfSettings(ObserverSettings):
    """Settings of the I-f start.

    Parameters
    ----------
    i_f : float
        Current magnitude (A).
    t_align : float
        Alignment at rest (s).
    t_ramp : float
        Frequency ramp (s).
    w_r_end : float
        Frame speed at the end of the ramp (rad/s, electrical).
    t_hold : float
        Longest wait for the observer at ``w_r_end`` (s).
    alpha_c : float
        Current-regulator bandwidth (rad/s), below ``π/T_s``.
    tol : float
        Relative speed agreement of the hand-over.
    n_ok : int
        Consecutive periods of agreement.
    """

    prefix: ClassVar[str] = "if_start"
    checks: ClassVar[dict[str, str]] = {
        "i_f": "positive",
        "t_align": "positive",
        "t_ramp": "positive",
        "w_r_end": "positive",
        "t_hold": "positive",
        "alpha_c": "positive",
        "tol": "positive",
    }

    i_f: float = 2.0
    t_align: float = 0.5
    t_ramp: float = 1.0
    w_r_end: float = 2.0 * math.pi * 10.0
    t_hold: float = 1.0
    alpha_c: float = 20.0
    tol: float = 0.05
    n_ok: int = 50

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "n_ok", whole(f"{self.prefix}.n_ok", self.n_ok, 1))


class IfCoefficients(NamedTuple):
    """What the compiled step reads: ``T_s`` (s), ``R`` (Ω), ``L_d``, ``L_q`` (H), ``n_p``,
    ``i_f`` (A), ``n_align``, ``n_ramp``, ``n_hold`` (periods, as floats), ``w_r_end``
    (rad/s), PI gains ``k_p`` (Ω) and ``k_i`` (Ω/s, per axis: ``α_c L_d`` and ``α_c L_q``
    for the proportional, ``α_c R`` for the integral), ``tol``, ``n_ok``."""

    T_s: float
    R: float
    L_d: float
    L_q: float
    n_p: float
    i_f: float
    n_align: float
    n_ramp: float
    n_hold: float
    w_r_end: float
    k_pd: float
    k_pq: float
    k_i: float
    tol: float
    n_ok: float


class IfState(NamedTuple):
    """The start-up's state: ``k`` (periods since the start), frame angle ``theta_f``
    (rad) and speed ``w_f`` (rad/s, electrical), the PI integrators ``x_d, x_q`` (V), the
    count of agreeing periods ``ok``, ``status`` (0 running, 1 handed over, −1 failed)."""

    k: float
    theta_f: float
    w_f: float
    x_d: float
    x_q: float
    ok: float
    status: float


def coefficients(
    motor: Motor, inverter: InverterParams, settings: IfSettings | None = None
) -> np.ndarray:
    """The packed coefficient record (:class:`IfCoefficients`).

    Parameters
    ----------
    motor : Motor
        The motor model (``R, L_d, L_q, n_p``).
    inverter : InverterParams
        Gives ``T_s``.
    settings : IfSettings, optional
        Defaults when omitted.

    Raises
    ------
    ParameterError
        ``if_start.alpha_c`` at or above ``π/T_s``.
    """
    s = settings or IfSettings()
    T_s = inverter.T_s
    check_rate(f"{s.prefix}.alpha_c", s.alpha_c, T_s)
    return pack(
        IfCoefficients(
            T_s=float(T_s),
            R=float(motor.R),
            L_d=float(motor.L_d),
            L_q=float(motor.L_q),
            n_p=float(motor.n_p),
            i_f=float(s.i_f),
            n_align=float(max(1, round(s.t_align / T_s))),
            n_ramp=float(max(1, round(s.t_ramp / T_s))),
            n_hold=float(max(1, round(s.t_hold / T_s))),
            w_r_end=float(s.w_r_end),
            k_pd=s.alpha_c * float(motor.L_d),
            k_pq=s.alpha_c * float(motor.L_q),
            k_i=s.alpha_c * float(motor.R),
            tol=float(s.tol),
            n_ok=float(s.n_ok),
        )
    )


def initial_state(c: np.ndarray, theta_f: float = 0.0) -> np.ndarray:
    """The packed state (:class:`IfState`): at rest, the frame at ``theta_f``.

    Parameters
    ----------
    c : numpy.ndarray
        The coefficients (unused: every start-up's ``initial_state`` takes them).
    theta_f : float
        The frame's initial angle (rad); any value, the rotor's angle being unknown.
    """
    return pack(IfState(0.0, float(theta_f), 0.0, 0.0, 0.0, 0.0, 0.0))


@nb.njit(cache=True, inline="always")
def update(c, s, i_a, i_b, theta_obs, w_m_obs):
    """One step on the records ``c = coefficients[0]``, ``s = state[0]``. Arguments and
    returns as :func:`step`.

    Parameters
    ----------
    c, s : numpy.record
        Coefficient and state records.
    i_a, i_b, theta_obs, w_m_obs : float
        As :func:`step`.
    """
    k = s.k
    if k < c.n_align:  # current ramped up over the first half of the alignment
        i_ref = c.i_f * min(1.0, 2.0 * (k + 1.0) / c.n_align)
        w_f = 0.0
    else:
        i_ref = c.i_f
        w_f = c.w_r_end * min(1.0, (k - c.n_align + 1.0) / c.n_ramp)
    if s.status == 0.0 and k >= c.n_align + c.n_ramp:
        lam = wrap(s.theta_f + HALF_PI - theta_obs)
        agree = abs(c.n_p * w_m_obs - w_f) <= c.tol * abs(w_f) and -0.1 <= lam < HALF_PI
        s.ok = s.ok + 1.0 if agree else 0.0
        if s.ok >= c.n_ok:
            s.status = 1.0
        elif k >= c.n_align + c.n_ramp + c.n_hold:
            s.status = -1.0
    i_d, i_q = park(i_a, i_b, s.theta_f)
    e_d = -i_d
    e_q = i_ref - i_q
    v_d = c.k_pd * e_d + s.x_d - w_f * c.L_q * i_ref
    v_q = c.k_pq * e_q + s.x_q + c.R * i_ref
    s.x_d += c.T_s * c.k_i * e_d
    s.x_q += c.T_s * c.k_i * e_q
    u_a, u_b = inverse_park(v_d, v_q, s.theta_f + 0.5 * c.T_s * w_f)
    s.theta_f = wrap(s.theta_f + c.T_s * w_f)
    s.w_f = w_f
    s.k = k + 1.0
    return u_a, u_b, int(s.status)


@nb.njit(cache=True)
def step(c, s, i_alpha, i_beta, theta_obs, w_m_obs):
    """One sample of the I-f start.

    Parameters
    ----------
    c : numpy.ndarray
        Coefficients (:func:`coefficients`).
    s : numpy.ndarray
        State (:func:`initial_state`), advanced in place.
    i_alpha, i_beta : float
        Stationary-frame current sampled now (A).
    theta_obs : float
        The observer's angle estimate at this sample (rad).
    w_m_obs : float
        The observer's speed estimate (rad/s, mechanical).

    Returns
    -------
    u_alpha, u_beta : float
        Voltage to apply over the next period (V).
    status : int
        0 running, 1 handed over (the observer's angle is the one to use from now on),
        −1 failed.
    """
    return update(c[0], s[0], i_alpha, i_beta, theta_obs, w_m_obs)
