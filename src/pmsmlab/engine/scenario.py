"""Scenarios are data: duration, speed reference and load torque as functions of time."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pmsmlab.errors import ParameterError, PmsmlabError
from pmsmlab.params.validation import finite, non_negative, positive
from pmsmlab.plant.dynamometer import Dynamometer
from pmsmlab.plant.load import LoadTorque, vanishing_sinusoid


@dataclass(frozen=True)
class SpeedReference:
    """Mechanical speed reference (rad/s).

    ``w_ref(t) = w_step(t) + A sin(2π f t + φ)``, where ``w_step`` is ``w_0`` and then
    ``w_i`` from each ``t_i`` of ``steps`` (totals, not increments).
    """

    w_0: float = 0.0
    steps: tuple[tuple[float, float], ...] = ()
    A: float = 0.0
    f: float = 0.0
    phi: float = 0.0

    def __post_init__(self) -> None:
        for name in ("w_0", "A", "phi"):
            object.__setattr__(self, name, finite(f"speed_ref.{name}", getattr(self, name)))
        object.__setattr__(self, "f", non_negative("speed_ref.f", self.f))
        steps = tuple(
            (finite("speed_ref.steps time", t), finite("speed_ref.steps value", w))
            for t, w in self.steps
        )
        object.__setattr__(self, "steps", steps)

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """Evaluate at time(s) ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        w = np.full(t.shape, self.w_0)
        for t_i, w_i in self.steps:
            w = np.where(t >= t_i, w_i, w)
        if vanishing_sinusoid(self.A, self.f, (self.w_0, *(v for _, v in self.steps)), t):
            return w if w.ndim else w[()]  # a 0-d input: a NumPy scalar, as the sum gives
        return w + self.A * np.sin(2 * math.pi * self.f * t + self.phi)

    def describe(self) -> dict:
        return {
            "w_0": self.w_0,
            "steps": [list(s) for s in self.steps],
            "A": self.A,
            "f": self.f,
            "phi": self.phi,
        }


@dataclass(frozen=True)
class Scenario:
    """What happens to the drive: how long, which speed reference, which load.

    Parameters
    ----------
    name : str
        Short name.
    t_end : float
        Duration (s); a whole number of control periods.
    speed_ref : SpeedReference
        Mechanical speed reference (rad/s).
    load : LoadTorque
        Load torque (N m).
    events : tuple of float
        Times (s) worth marking on plots (load steps).
    dynamometer : Dynamometer, optional
        A speed-imposed shaft (:class:`pmsmlab.plant.dynamometer.Dynamometer`): the shaft
        follows its profile whatever the drive's torque; it is the load, so ``load`` must
        be none.
    """

    name: str
    t_end: float
    speed_ref: SpeedReference = field(default_factory=SpeedReference)
    load: LoadTorque = field(default_factory=LoadTorque)
    events: tuple[float, ...] = ()
    dynamometer: Dynamometer | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_end", positive("scenario.t_end", self.t_end))
        if self.dynamometer is not None and self.load != LoadTorque():
            raise ParameterError(
                "scenario.load",
                "a dynamometer holds the shaft's speed and takes the drive's torque; "
                "give no load with it",
            )

    def describe(self) -> dict:
        d = {
            "name": self.name,
            "t_end": self.t_end,
            "speed_ref": self.speed_ref.describe(),
            "load": self.load.describe(),
            "events": list(self.events),
        }
        if self.dynamometer is not None:
            d["dynamometer"] = self.dynamometer.describe()
        return d


def tracking(
    t_end: float = 3.0, w_ref: float = 10.0, T_1: float = 20.0, T_2: float = 30.0
) -> Scenario:
    """The paper's tracking experiment (Figs. 2, 3, 5; docs/model.md "Experiments").

    Speed reference step 0 → ``w_ref`` (rad/s) at t = 0; load torque ``T_1`` (N m) from
    t = 1 s and ``T_2`` from t = 2 s (totals); ``t_end`` = 3 s.

    Parameters
    ----------
    t_end : float
        Duration (s).
    w_ref : float
        Speed step (rad/s).
    T_1 : float
        Load from 1 s (N m).
    T_2 : float
        Load from 2 s (N m).

    Examples
    --------
    >>> sc = tracking()
    >>> sc.t_end, sc.speed_ref.w_0, sc.load.steps  # s, rad/s, (s, N m)
    (3.0, 10.0, ((1.0, 20.0), (2.0, 30.0)))
    """
    return Scenario(
        name="tracking",
        t_end=t_end,
        speed_ref=SpeedReference(w_0=w_ref),
        load=LoadTorque.step_profile([(1.0, T_1), (2.0, T_2)]),
        events=(1.0, 2.0),
    )


def startup(t_end: float = 3.0) -> Scenario:
    """No-load start-up: zero reference, zero load (for open-loop runs).

    Parameters
    ----------
    t_end : float
        Duration (s).
    """
    return Scenario(name="startup", t_end=t_end)


def large_step(t_end: float = 1.5, w_ref: float = 25.0, T_L: float = 30.0) -> Scenario:
    """A large-signal run where the voltage and current limits bind.

    Speed reference step 0 → ``w_ref`` at t = 0, load torque ``T_L`` from t = 1 s.

    Parameters
    ----------
    t_end : float
        Duration (s), default 1.5.
    w_ref : float
        Speed reference after the step (rad/s), default 25.
    T_L : float
        Load torque from t = 1 s (N m), default 30.

    Returns
    -------
    Scenario
        Named ``"large-step"``, one event at 1 s.
    """
    return Scenario(
        name="large-step",
        t_end=t_end,
        speed_ref=SpeedReference(w_0=w_ref),
        load=LoadTorque.step_profile([(1.0, T_L)]),
        events=(1.0,),
    )


SCENARIOS = {"tracking": tracking, "startup": startup, "large-step": large_step}


def get_scenario(name: str, t_end: float | None = None) -> Scenario:
    """A built-in scenario by name, optionally with another duration (s).

    Parameters
    ----------
    name : str
        Scenario name.
    t_end : float, optional
        Another duration (s).
    """
    try:
        factory = SCENARIOS[name]
    except KeyError:
        raise PmsmlabError(f"scenario: unknown {name!r} (valid: {', '.join(SCENARIOS)})") from None
    if t_end is None:
        return factory()

    return factory(t_end=positive("t_end", t_end))
