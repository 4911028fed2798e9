"""Controllers by name: the presets the command line offers.

A new controller is one new module plus one entry here.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from pmsmlab.control.base import Controller
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_qp import ConstrainedMPC
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.control.pi import CascadedPI
from pmsmlab.control.pi_design import PI_PRESETS, design_imc
from pmsmlab.errors import ParameterError, PmsmlabError, PmsmlabWarning
from pmsmlab.params import InverterParams, MotorParams, SalientMotorParams

Factory = Callable[..., Controller]


def _open_loop(motor: MotorParams, inverter: InverterParams, **options: Any) -> Controller:
    if options.get("replay") is not None:
        both = [k for k in ("v_d", "v_q") if k in options]
        if both:
            raise ParameterError(f"open_loop.{both[0]}", "has no effect with replay (the "
                                 "replayed file gives v_d and v_q); give one or the other")
        return OpenLoop.from_csv(options["replay"])
    return OpenLoop(v_d=options.get("v_d", 0.0), v_q=options.get("v_q", 100.0))


#: Options each family reads (the command line passes them through by these names).
PI_OPTIONS = ("w_ci", "w_cw", "w_z_factor", "v_max", "i_q_max", "feedforward",
              "discretization")
MPC_OPTIONS = ("N", "M", "lam_id", "lam_w", "gam_vd", "gam_vq", "v_max", "prediction")
#: Options the constrained MPC reads besides :data:`MPC_OPTIONS` (it has no ``v_max``: the
#: hexagon of the inverter's V_dc replaces the clip).
MPC_QP_OPTIONS = ("i_max", "margin")
OPEN_LOOP_OPTIONS = ("v_d", "v_q", "replay")
#: A user controller (:mod:`pmsmlab.control.reference`) receives the options given.
ALL_OPTIONS = tuple(dict.fromkeys(PI_OPTIONS + MPC_OPTIONS + MPC_QP_OPTIONS
                                  + OPEN_LOOP_OPTIONS))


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


def _mpc_qp(preview: bool) -> Factory:
    name = "MPC-2c" if preview else "MPC-1c"

    def factory(motor: MotorParams, inverter: InverterParams, **options: Any) -> Controller:
        keys = tuple(k for k in MPC_OPTIONS if k != "v_max") + MPC_QP_OPTIONS
        kw = {k: options[k] for k in keys if k in options}
        n_delay = int(getattr(inverter, "n_delay", int(inverter.delay)))
        return ConstrainedMPC(motor, inverter.T_s, name=name, preview=preview,
                              V_dc=inverter.V_dc, n_delay=n_delay, **kw)
    factory.__doc__ = (f"{name}: constrained MPC (SVM hexagon, soft |i_dq| limit, DAQP), "
                       + ("future references over the horizon" if preview
                          else "reference held over the horizon")
                       + "; the inverter's computation delay compensated")
    return factory


FACTORIES: dict[str, Factory] = {
    "open-loop": _open_loop,
    "pi-1": _pi("pi-1"),
    "pi-2": _pi("pi-2"),
    "mpc-1": _mpc(False),
    "mpc-2": _mpc(True),
    "mpc-1d": _mpc(False, delay=True),
    "mpc-2d": _mpc(True, delay=True),
    "mpc-1c": _mpc_qp(False),
    "mpc-2c": _mpc_qp(True),
}


def options_of(name: str) -> tuple[str, ...]:
    """The options controller ``name`` reads.

    Parameters
    ----------
    name : str
        A registry name (``"pi-1"``, ``"mpc-1d"``, ``"open-loop"``, ...) or a user
        controller reference (which may read any option).
    """
    from pmsmlab.control.reference import is_reference

    key = _key(name)
    if is_reference(key):
        return ALL_OPTIONS
    if key == "open-loop":
        return OPEN_LOOP_OPTIONS
    if key.startswith("pi-"):
        return PI_OPTIONS
    if key in ("mpc-1c", "mpc-2c"):
        return tuple(o for o in MPC_OPTIONS if o != "v_max") + MPC_QP_OPTIONS
    return MPC_OPTIONS


def check_options(controllers: Iterable[str], options: Mapping[str, Any],
                  label: Callable[[str], str] = str) -> None:
    """Refuse an option (not None) that none of ``controllers`` reads.

    Parameters
    ----------
    controllers : iterable of str
        Registry names.
    options : mapping
        Option name to value; None means "not given".
    label : callable, optional
        How to name an option in the message (the command line gives its flag).

    Raises
    ------
    ParameterError
        Naming the option and the controllers.
    """
    names_ = [_key(n) for n in controllers]
    used = {o for n in names_ for o in options_of(n)}
    for opt, value in options.items():
        if value is not None and opt not in used:
            which = names_[0] if len(names_) == 1 else ", ".join(names_)
            takes = ", ".join(sorted({label(o) for o in used}, key=str.lower))
            raise ParameterError(label(opt), f"does not apply to {which} (it takes: {takes})")


def options_for(name: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """The subset of ``options`` (None values dropped) that controller ``name`` reads.

    Parameters
    ----------
    name : str
        A registry name.
    options : mapping
        Options for a run of several controllers.
    """
    own = options_of(name)
    return {k: v for k, v in options.items() if v is not None and k in own}


def _key(name: Any) -> str:
    """The registry key of ``name`` (lower case), or a user reference as written."""
    from pmsmlab.control.reference import is_reference

    if not isinstance(name, str):
        raise TypeError(f"controller name must be a str such as 'pi-1', got "
                        f"{type(name).__name__} {name!r}")
    if is_reference(name.strip()):
        return name.strip()
    key = name.strip().lower()
    if key not in FACTORIES:
        raise PmsmlabError(f"controller: unknown {name!r} (valid: {', '.join(FACTORIES)})")
    return key


def names(closed_loop_only: bool = False) -> list[str]:
    """Valid controller names (``closed_loop_only``: without the open-loop source).

    Parameters
    ----------
    closed_loop_only : bool
        Leave out the open-loop source.
    """
    return [n for n in FACTORIES if not (closed_loop_only and n == "open-loop")]


def parse_names(text: str, closed_loop_only: bool = False) -> list[str]:
    """``"pi-1,mpc-1"`` → ``["pi-1", "mpc-1"]``, checking every name.

    Parameters
    ----------
    text : str
        Comma-separated registry names or user controller references
        (``my_ctrl.py:make``, kept as written).
    closed_loop_only : bool
        List only closed-loop controllers as the valid ones (a sweep needs one).
    """
    out = [t.strip() for t in text.split(",") if t.strip()]
    if not out:
        raise PmsmlabError("controllers: give at least one name (valid: "
                           f"{', '.join(names(closed_loop_only))})")
    return [_key(n) for n in out]


def make_controller(name: str, motor: MotorParams | None = None,
                    inverter: InverterParams | None = None, **options: Any) -> Controller:
    """Build the controller ``name`` for ``motor`` at the inverter's control period.

    Parameters
    ----------
    name : str
        A registry name, see :func:`names`, or a user controller, ``file.py:factory`` or
        ``package.module:factory`` (:mod:`pmsmlab.control.reference`), which receives the
        options given.
    motor : MotorParams, optional
        The paper's motor when omitted.
    inverter : InverterParams, optional
        The paper's inverter when omitted.
    **options
        Controller settings (:data:`PI_OPTIONS`, :data:`MPC_OPTIONS`,
        :data:`MPC_QP_OPTIONS`, :data:`OPEN_LOOP_OPTIONS`); ``None`` means "default".

    Raises
    ------
    TypeError
        ``name`` is not a string, or ``motor``/``inverter`` is not the parameter class.
    PmsmlabError
        An unknown name, or an option the controller does not read (named, with the
        controller).
    """
    from pmsmlab.control import reference

    key = _key(name)
    motor = _params_arg("motor", motor, (MotorParams, SalientMotorParams))
    inverter = _params_arg("inverter", inverter, InverterParams)
    options = {k: v for k, v in options.items() if v is not None}
    if reference.is_reference(key):
        return reference.build(key, motor, inverter, **options)
    check_options([key], options)
    if key in ("mpc-1d", "mpc-2d") and not inverter.delay:
        warnings.warn(f"{key} compensates one period of computation delay, but the inverter "
                      "has none (delay=False, --delay not given): it will predict a delay "
                      "that is not there", PmsmlabWarning, stacklevel=2)
    return FACTORIES[key](motor, inverter, **options)


def _params_arg(arg: str, value: Any, cls: type | tuple[type, ...]) -> Any:
    """``value`` or the default (the first class's ``cls()``), refusing another type (a
    dict, a path...)."""
    classes = cls if isinstance(cls, tuple) else (cls,)
    if value is None:
        return classes[0]()
    if not isinstance(value, classes):
        name = " or ".join(c.__name__ for c in classes)
        first = classes[0].__name__
        raise TypeError(f"{arg} must be a {name} (e.g. {first}(**fields) or "
                        f"load_toml(path, {first}, {arg!r})), got {type(value).__name__}")
    return value
