"""Controllers by name: the presets the command line offers.

A new controller is one new module plus one entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pmsmlab.control.base import Controller
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.errors import PmsmlabError
from pmsmlab.params import InverterParams, MotorParams

Factory = Callable[..., Controller]


def _open_loop(motor: MotorParams, inverter: InverterParams, **options: Any) -> Controller:
    if options.get("replay") is not None:
        return OpenLoop.from_csv(options["replay"])
    return OpenLoop(v_d=options.get("v_d", 0.0), v_q=options.get("v_q", 100.0))


FACTORIES: dict[str, Factory] = {"open-loop": _open_loop}


def names() -> list[str]:
    """Valid controller names."""
    return list(FACTORIES)


def make_controller(name: str, motor: MotorParams | None = None,
                    inverter: InverterParams | None = None, **options: Any) -> Controller:
    """Build the controller ``name`` for ``motor`` at the inverter's control period.

    Options not used by the controller are ignored; ``None`` values mean "default".
    """
    key = name.lower()
    if key not in FACTORIES:
        raise PmsmlabError(f"controller: unknown {name!r} (valid: {', '.join(FACTORIES)})")
    options = {k: v for k, v in options.items() if v is not None}
    return FACTORIES[key](motor or MotorParams(), inverter or InverterParams(), **options)
