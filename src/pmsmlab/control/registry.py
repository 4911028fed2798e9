"""Controllers by name: the presets the command line offers.

A new controller is one new module plus one entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pmsmlab.control.base import Controller
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.control.pi import CascadedPI
from pmsmlab.control.pi_design import PI_PRESETS, design_imc
from pmsmlab.errors import PmsmlabError
from pmsmlab.params import InverterParams, MotorParams

Factory = Callable[..., Controller]


def _open_loop(motor: MotorParams, inverter: InverterParams, **options: Any) -> Controller:
    if options.get("replay") is not None:
        return OpenLoop.from_csv(options["replay"])
    return OpenLoop(v_d=options.get("v_d", 0.0), v_q=options.get("v_q", 100.0))


#: Options each family reads (the command line passes them through by these names).
PI_OPTIONS = ("w_ci", "w_cw", "w_z_factor", "v_max", "i_q_max", "feedforward",
              "discretization")
MPC_OPTIONS = ("N", "M", "lam_id", "lam_w", "gam_vd", "gam_vq", "v_max")


def _pi(preset: str) -> Factory:
    def factory(motor: MotorParams, inverter: InverterParams, **options: Any) -> Controller:
        design = design_imc(motor, w_ci=options.get("w_ci", 628.0),
                            w_cw=options.get("w_cw", 62.8),
                            w_z_factor=options.get("w_z_factor", PI_PRESETS[preset]),
                            T_s=inverter.T_s)
        kw = {k: options[k] for k in ("v_max", "i_q_max", "feedforward", "discretization")
              if k in options}
        return CascadedPI(motor, inverter.T_s, design, name=preset.upper(), **kw)
    factory.__doc__ = f"{preset.upper()}: IMC-designed cascade, w_z = {PI_PRESETS[preset]:g} B_m/J"
    return factory


def _mpc(preview: bool, delay: bool = False) -> Factory:
    name = ("MPC-2" if preview else "MPC-1") + ("d" if delay else "")
    cls = DelayCompensatedMPC if delay else MPC

    def factory(motor: MotorParams, inverter: InverterParams, **options: Any) -> Controller:
        kw = {k: options[k] for k in MPC_OPTIONS if k in options}
        return cls(motor, inverter.T_s, name=name, preview=preview, **kw)
    factory.__doc__ = f"{name}: cascade-free MPC, " + (
        "future references over the horizon" if preview else "reference held over the horizon")
    if delay:
        factory.__doc__ += ", one period of computation delay compensated (inverter delay=True)"
    return factory


FACTORIES: dict[str, Factory] = {
    "open-loop": _open_loop,
    "pi-1": _pi("pi-1"),
    "pi-2": _pi("pi-2"),
    "mpc-1": _mpc(False),
    "mpc-2": _mpc(True),
    "mpc-1d": _mpc(False, delay=True),
    "mpc-2d": _mpc(True, delay=True),
}


def names(closed_loop_only: bool = False) -> list[str]:
    """Valid controller names (``closed_loop_only``: without the open-loop source).

    Parameters
    ----------
    closed_loop_only : bool
        Leave out the open-loop source.
    """
    return [n for n in FACTORIES if not (closed_loop_only and n == "open-loop")]


def parse_names(text: str) -> list[str]:
    """``"pi-1,mpc-1"`` → ``["pi-1", "mpc-1"]``, checking every name.

    Parameters
    ----------
    text : str
        Comma-separated registry names.
    """
    out = [t.strip().lower() for t in text.split(",") if t.strip()]
    if not out:
        raise PmsmlabError("controllers: give at least one name (valid: "
                           f"{', '.join(names(True))})")
    for n in out:
        if n not in FACTORIES:
            raise PmsmlabError(f"controller: unknown {n!r} (valid: {', '.join(FACTORIES)})")
    return out


def make_controller(name: str, motor: MotorParams | None = None,
                    inverter: InverterParams | None = None, **options: Any) -> Controller:
    """Build the controller ``name`` for ``motor`` at the inverter's control period.

    Options not used by the controller are ignored; ``None`` values mean "default".

    Parameters
    ----------
    name : str
        Registry name (``pi-1``, ``mpc-2``, ...) or a user factory.
    motor : MotorParams, optional
        Default: Table I.
    inverter : InverterParams, optional
        Default: the paper's inverter.
    **options
        Settings of the controller's family (refused if unknown).
    """
    key = name.lower()
    if key not in FACTORIES:
        raise PmsmlabError(f"controller: unknown {name!r} (valid: {', '.join(FACTORIES)})")
    options = {k: v for k, v in options.items() if v is not None}
    return FACTORIES[key](motor or MotorParams(), inverter or InverterParams(), **options)
