"""Start-up of a salient motor from standstill with an unknown rotor angle: square-wave
injection finds the d axis, a torque pulse finds the magnet's polarity, then the
injection observer carries on (docs/model.md, "Observers: start-up").

The injection's error signal nulls at ``δ = 0`` and ``δ = π`` alike: with linear
magnetics the currents at standstill are the same for ``θ_e`` and ``θ_e + π`` (the magnet
enters the motor's equations only through its back-EMF), so the polarity is read from a
motion: a voltage pulse ``+u_p`` on the estimated q axis gives a torque of the sign of
``cos δ`` (positive when the polarity is right); the injection tracks the d axis while the
rotor turns, and the sign of the angle change decides. A pulse ``−u_p`` of the same length
then brakes the rotor. Stages (``status`` of the step):

0. injection alone for ``n_converge`` periods;
1. ``+u_p`` for ``n_pulse`` periods; then the angle change ``Δθ̂``: negative, the estimate
   is turned by ``π`` (and the flux estimate re-set to the model's at the new angle);
   smaller than ``min_motion``, the start-up fails (a locked or loaded rotor: nothing is
   guessed);
2. ``−u_p`` for ``n_pulse`` periods;
3. zero for ``n_rest`` periods while the current decays;
4. done: the injection observer's estimate is the angle, the controller takes over
   (status 1); a failure is status −1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.errors import ParameterError
from pmsmlab.observers import injection
from pmsmlab.observers.base import ObserverSettings, wrap
from pmsmlab.observers.injection import (
    InjectionCoefficients,
    InjectionSettings,
    InjectionState,
)
from pmsmlab.packed import pack
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import whole
from pmsmlab.plant.transforms import inverse_park, park

__all__ = [
    "DONE",
    "FAILED",
    "PositionCoefficients",
    "PositionSettings",
    "PositionState",
    "coefficients",
    "initial_state",
    "step",
    "update",
]

#: Stage of a finished start-up and of a failed one (no motion under the pulse).
DONE = 4
FAILED = 5


@dataclass(frozen=True)
class PositionSettings(ObserverSettings):
    """Settings of the initial-position start-up.

    Parameters
    ----------
    u_p : float
        Polarity pulse on the estimated q axis (V), below the voltage limit.
    n_converge : int
        Periods of injection before the pulse.
    n_pulse : int
        Periods of each pulse (``+u_p``, then ``−u_p``).
    n_rest : int
        Periods of rest after the pulses.
    min_motion : float
        Smallest electrical angle change (rad) the first pulse must produce.
    injection : InjectionSettings
        The injection observer.
    """

    prefix: ClassVar[str] = "position"
    checks: ClassVar[dict[str, str]] = {"u_p": "positive", "min_motion": "positive"}

    u_p: float = 10.0
    n_converge: int = 200
    n_pulse: int = 20
    n_rest: int = 60
    min_motion: float = 0.02
    injection: InjectionSettings = field(default_factory=InjectionSettings)

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("n_converge", "n_pulse", "n_rest"):
            object.__setattr__(self, name, whole(f"{self.prefix}.{name}", getattr(self, name), 1))
        if isinstance(self.injection, dict):
            object.__setattr__(self, "injection", InjectionSettings.from_mapping(self.injection))


class PositionCoefficients(NamedTuple):
    """The injection observer's coefficients ``inj`` and the start-up's: ``u_p`` (V),
    ``n_converge``, ``n_pulse``, ``n_rest`` (periods, as floats), ``min_motion`` (rad)."""

    inj: InjectionCoefficients
    u_p: float
    n_converge: float
    n_pulse: float
    n_rest: float
    min_motion: float


class PositionState(NamedTuple):
    """The injection observer's state ``inj`` and the start-up's: ``stage`` (0-5, module
    docstring), ``periods`` (periods in the stage), ``theta_0`` (rad, the estimate when the
    pulse began), ``motion`` (rad, its change over the pulse), ``flipped`` (1 when the
    polarity was turned)."""

    inj: InjectionState
    stage: float
    periods: float
    theta_0: float
    motion: float
    flipped: float


def coefficients(
    motor: Motor, inverter: InverterParams, settings: PositionSettings | None = None
) -> np.ndarray:
    """The packed coefficient record (:class:`PositionCoefficients`).

    Parameters
    ----------
    motor : Motor
        The motor model (salient: see :func:`pmsmlab.observers.injection.usable`).
    inverter : InverterParams
        Gives ``T_s`` and the voltage limit.
    settings : PositionSettings, optional
        Defaults when omitted.

    Raises
    ------
    ParameterError
        ``position.u_p`` at or above the voltage limit; the injection's errors.
    """
    s = settings or PositionSettings()
    inj = injection.coefficients(motor, inverter, s.injection)
    if s.u_p >= inverter.v_linear_max:
        raise ParameterError(
            f"{s.prefix}.u_p",
            f"must be below the voltage limit V_dc/sqrt(3) = {inverter.v_linear_max:.6g} V, "
            f"got {s.u_p:g} V",
        )
    rec = PositionCoefficients(
        inj[0].tolist(),  # the nested record as nested tuples, field by field
        float(s.u_p),
        float(s.n_converge),
        float(s.n_pulse),
        float(s.n_rest),
        float(s.min_motion),
    )
    return pack(rec)


def initial_state(c: np.ndarray, theta_e: float = 0.0) -> np.ndarray:
    """The packed state (:class:`PositionState`): at rest, the angle guessed at
    ``theta_e``.

    Parameters
    ----------
    c : numpy.ndarray
        The coefficients of :func:`coefficients`.
    theta_e : float
        The initial guess (rad); any value.
    """
    inj_c = np.array([c[0]["inj"]], dtype=c.dtype["inj"])
    inj = injection.initial_state(inj_c, theta_e, 0.0)[0]
    return pack(PositionState(inj.tolist(), 0.0, 0.0, theta_e, 0.0, 0.0))


@nb.njit(cache=True, inline="always")
def _flip(c, s, i_a, i_b):
    """Turn the estimate by π and re-set the flux to the model's there."""
    ro, k = s.inj.ro, c.inj.ro
    ro.theta = wrap(ro.theta + math.pi)
    i_d, i_q = park(i_a, i_b, ro.theta)
    ro.psi_a, ro.psi_b = inverse_park(k.psi_f + k.L_d * i_d, k.L_q * i_q, ro.theta)
    ro.c_a = 0.0
    ro.c_b = 0.0
    s.inj.u_inj_a = -s.inj.u_inj_a
    s.inj.u_inj_b = -s.inj.u_inj_b
    s.flipped = 1.0


@nb.njit(cache=True, inline="always")
def update(c, s, i_a, i_b, u_a, u_b):
    """One step on the records ``c = coefficients[0]``, ``s = state[0]``. Arguments and
    returns as :func:`step`.

    Parameters
    ----------
    c, s : numpy.record
        Coefficient and state records.
    i_a, i_b, u_a, u_b : float
        As :func:`step`.
    """
    theta, w_m = injection.update(c.inj, s.inj, i_a, i_b, u_a, u_b)
    s.periods += 1.0
    if s.stage == 0.0 and s.periods >= c.n_converge:
        s.stage, s.periods, s.theta_0 = 1.0, 0.0, theta
    elif s.stage == 1.0 and s.periods >= c.n_pulse:
        s.motion = wrap(theta - s.theta_0)
        s.stage, s.periods = 2.0, 0.0
        if abs(s.motion) < c.min_motion:
            s.stage = float(FAILED)
        elif s.motion < 0.0:
            _flip(c, s, i_a, i_b)
            theta = s.inj.ro.theta
    elif s.stage == 2.0 and s.periods >= c.n_pulse:
        s.stage, s.periods = 3.0, 0.0
    elif s.stage == 3.0 and s.periods >= c.n_rest:
        s.stage = float(DONE)
    v_q = c.u_p if s.stage == 1.0 else (-c.u_p if s.stage == 2.0 else 0.0)
    p_a, p_b = inverse_park(0.0, v_q, theta + 0.5 * c.inj.ro.T_s * s.inj.ro.w)
    status = 1 if s.stage == DONE else (-1 if s.stage == FAILED else 0)
    return theta, w_m, s.inj.u_inj_a + p_a, s.inj.u_inj_b + p_b, status


@nb.njit(cache=True)
def step(c, s, i_alpha, i_beta, u_alpha, u_beta):
    """One sample of the start-up.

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
        Estimated electrical angle (rad), polarity resolved once ``status`` is 1.
    w_m_est : float
        Estimated mechanical speed (rad/s).
    u_alpha_next, u_beta_next : float
        The voltage to apply over the next period (V): injection and pulse; after the
        start-up the injection alone (the controller adds its own).
    status : int
        0 running, 1 done (hand over), −1 failed (the pulse moved nothing).
    """
    return update(c[0], s[0], i_alpha, i_beta, u_alpha, u_beta)
