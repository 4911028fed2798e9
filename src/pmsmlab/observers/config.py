"""Which observer a run puts between the sensors and the controller, and its settings
(docs/model.md, "Observers in the loop").

:class:`ObserverConfig` names the kind and carries that kind's settings dataclass; the
engine builds the observer from it (:mod:`pmsmlab.engine.observer_stage`). The kinds:

- ``ortega``: the nonlinear flux observer with a PLL (:mod:`pmsmlab.observers.ortega`);
- ``reduced-order``: the reduced-order flux observer with speed adaptation
  (:mod:`pmsmlab.observers.reduced_order`);
- ``injection``: square-wave injection blended with the reduced-order observer
  (:mod:`pmsmlab.observers.injection`; a salient motor only);
- ``encoder``: the observer path with the sensed angle and speed passed through as the
  estimate, the check that the path itself changes nothing (a run with it equals the run
  without an observer bit for bit).

An ``[observer]`` table in a TOML file gives ``kind`` and the kind's settings as keys
(``kind = "ortega"``, ``w_pll = 314.0``), plus ``theta_error_0`` (rad), the initial angle
error of the estimate, and ``start`` (``"position"`` or ``"if"``) for a start-up from standstill
with the rotor angle unknown.

Start-ups (:data:`STARTS`): ``position`` (with ``injection``, a salient motor) finds the d
axis by the injection and the magnet's polarity by a pulse
(:mod:`pmsmlab.observers.position`) from the guess 0; ``if`` (with ``ortega`` or
``reduced-order``, a surface motor) turns a current vector open loop
(:mod:`pmsmlab.observers.if_start`), the observer starting at the alignment's angle
``π/2``. Until the hand-over the start-up's voltage replaces the controller's command; at
the hand-over the controller restarts from its initial state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from pmsmlab.errors import ParameterError
from pmsmlab.observers.base import ObserverSettings
from pmsmlab.observers.injection import InjectionSettings
from pmsmlab.observers.ortega import OrtegaSettings
from pmsmlab.observers.reduced_order import ReducedOrderSettings

__all__ = ["KINDS", "MODEL_BASED", "ObserverConfig", "observer_from_mapping", "with_model"]

#: Observer kinds and their settings classes (``encoder`` has none).
KINDS: dict[str, type[ObserverSettings] | None] = {
    "ortega": OrtegaSettings,
    "reduced-order": ReducedOrderSettings,
    "injection": InjectionSettings,
    "encoder": None,
}
#: The model-based kinds (those that need a speed to see the angle).
MODEL_BASED = ("ortega", "reduced-order")
#: Start-ups and the observer kinds each hands over to.
STARTS = {"none": tuple(KINDS), "position": ("injection",), "if": MODEL_BASED}


@dataclass(frozen=True)
class ObserverConfig:
    """The observer of a run.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    settings : ObserverSettings or None
        The kind's settings dataclass; None: its defaults (``encoder``: must be None).
    theta_error_0 : float
        Initial angle error of the estimate, ``θ̂_e(0) − θ_e(0)`` (rad, electrical); the
        speed estimate starts at the true speed.
    motor : Motor or None
        The observer's model of the motor; None: the controller's design motor (as
        :func:`pmsmlab.api.run_simulation` fills in), or the plant's in a bare
        :func:`pmsmlab.engine.simulate.simulate`.
    start : str
        ``"none"``, ``"position"`` or ``"if"`` (module docstring); with a start-up the
        estimate does not start from the true angle (``theta_error_0`` is not used).
    start_settings : PositionSettings or IfSettings or None
        The start-up's settings; None: its defaults (the position start-up's injection is
        ``settings``).
    """

    kind: str = "ortega"
    settings: ObserverSettings | None = None
    theta_error_0: float = 0.0
    motor: Any = None
    start: str = "none"
    start_settings: Any = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(
                "observer.kind",
                f"unknown observer {self.kind!r} (known: {', '.join(KINDS)})",
            )
        cls = KINDS[self.kind]
        if cls is None:
            if self.settings is not None:
                raise ParameterError("observer.settings", f"{self.kind} takes no settings")
        elif self.settings is None:
            object.__setattr__(self, "settings", cls())
        elif not isinstance(self.settings, cls):
            raise ParameterError(
                "observer.settings",
                f"must be a {cls.__name__} for {self.kind}, got {type(self.settings).__name__}",
            )
        if not math.isfinite(float(self.theta_error_0)):
            raise ParameterError(
                "observer.theta_error_0", f"must be finite, got {self.theta_error_0}"
            )
        object.__setattr__(self, "theta_error_0", float(self.theta_error_0))
        if self.start not in STARTS:
            raise ParameterError(
                "observer.start", f"unknown start-up {self.start!r} (known: {', '.join(STARTS)})"
            )
        if self.kind not in STARTS[self.start]:
            raise ParameterError(
                "observer.start",
                f"the {self.start} start-up hands over to {' or '.join(STARTS[self.start])}, "
                f"not {self.kind}",
            )

    def describe(self) -> dict:
        """The configuration as JSON-able data (kind, settings, initial error)."""
        out: dict[str, Any] = {"kind": self.kind, "theta_error_0": self.theta_error_0}
        if self.settings is not None:
            out["settings"] = _as_dict(self.settings)
        if self.motor is not None:
            out["motor"] = {f.name: getattr(self.motor, f.name) for f in fields(self.motor)}
        if self.start != "none":
            out["start"] = self.start
        return out


def with_model(config: ObserverConfig | None, motor: Any) -> ObserverConfig | None:
    """``config`` with ``motor`` as its model where it names none (None stays None).

    Parameters
    ----------
    config : ObserverConfig or None
        The observer.
    motor : Motor
        The controller's design motor.
    """
    if config is None or config.motor is not None:
        return config
    return replace(config, motor=motor)


def _as_dict(obj: Any) -> dict:
    """A settings dataclass as a dict, nested settings as dicts."""
    out: dict[str, Any] = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = _as_dict(v) if isinstance(v, ObserverSettings) else v
    return out


def observer_from_mapping(data: dict[str, Any], where: str = "observer") -> ObserverConfig:
    """An :class:`ObserverConfig` from an ``[observer]`` table (module docstring),
    refusing unknown keys.

    Parameters
    ----------
    data : dict
        The table: ``kind``, optional ``theta_error_0`` and the kind's settings fields.
    where : str
        Prefix of the field names in errors.
    """
    table = dict(data)
    kind = table.pop("kind", None)
    if kind is None:
        raise ParameterError(f"{where}.kind", f"missing (one of {', '.join(KINDS)})")
    if kind not in KINDS:
        raise ParameterError(
            f"{where}.kind", f"unknown observer {kind!r} (known: {', '.join(KINDS)})"
        )
    theta0 = table.pop("theta_error_0", 0.0)
    start = table.pop("start", "none")
    cls = KINDS[kind]
    if cls is None:
        if table:
            raise ParameterError(
                f"{where}.{sorted(table)[0]}",
                f"unknown key ({kind} takes only kind, theta_error_0)",
            )
        return ObserverConfig(kind, None, theta0, start=start)
    try:
        settings = cls.from_mapping(table)
    except TypeError as exc:
        raise ParameterError(where, str(exc)) from None
    return ObserverConfig(kind, settings, theta0, start=start)
