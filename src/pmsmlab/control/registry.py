"""Controllers by name: the presets the command line offers, and the names a user gives
a factory of their own (:func:`register`).

A new controller is one new module plus one entry here.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import warnings
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from pmsmlab.control.base import Controller
from pmsmlab.control.defaults import defaults_for
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_qp import ConstrainedMPC
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.control.pi import CascadedPI
from pmsmlab.control.pi_design import design_imc
from pmsmlab.control.settings import (
    BUILTIN_SETTINGS,
    FAMILIES,
    PI_PRESETS,
    ConstrainedMPCSettings,
    MPCSettings,
    OpenLoopSettings,
    PISettings,
)
from pmsmlab.control.settings_fields import option_names
from pmsmlab.control.user_controller import build, canonical, is_reference, source_hash
from pmsmlab.errors import ParameterError, PmsmlabError, PmsmlabWarning
from pmsmlab.params import InverterParams, MotorParams, SalientMotorParams
from pmsmlab.params.motor import Motor

Factory = Callable[..., Controller]

#: Sides of the constrained MPC's current polygon when its limit is the motor's ``I_max``
#: (the drive defaults): inscribed at ``cos(π/24) = 0.991 I_max`` (the 12-gon with the paper's
#: explicit 20 A: 0.966), so that the envelope it reaches is within 1 % of the motor's.
MOTOR_LIMIT_SIDES = 24


def _open_loop(
    motor: MotorParams, inverter: InverterParams, settings: OpenLoopSettings
) -> Controller:
    if settings.replay is not None:
        return OpenLoop.from_csv(settings.replay)
    return OpenLoop(v_d=settings.v_d, v_q=settings.v_q)


def _pi(preset: str) -> Factory:
    def factory(motor: MotorParams, inverter: InverterParams, settings: PISettings) -> Controller:
        design = design_imc(
            motor,
            w_ci=settings.w_ci,
            w_cw=settings.w_cw,
            w_z_factor=settings.w_z_factor,
            T_s=inverter.T_s,
            w_z=None if settings.w_z_ratio is None else settings.w_z_ratio * settings.w_cw,
        )
        return CascadedPI(
            motor,
            inverter.T_s,
            design,
            name=preset.upper(),
            settings=settings,
            U_max=inverter.U_max,
        )

    factory.__doc__ = f"{preset.upper()}: IMC-designed cascade, w_z = {PI_PRESETS[preset]:g} B_m/J"
    return factory


def _mpc(preview: bool, delay: bool = False) -> Factory:
    name = ("MPC-2" if preview else "MPC-1") + ("d" if delay else "")
    cls = DelayCompensatedMPC if delay else MPC

    def factory(motor: MotorParams, inverter: InverterParams, settings: MPCSettings) -> Controller:
        return cls(
            motor,
            inverter.T_s,
            name=name,
            preview=preview,
            settings=settings,
            U_max=inverter.U_max,
        )

    factory.__doc__ = f"{name}: cascade-free MPC, " + (
        "future references over the horizon" if preview else "reference held over the horizon"
    )
    if delay:
        factory.__doc__ += ", one period of computation delay compensated (inverter delay=True)"
    return factory


def _mpc_qp(preview: bool) -> Factory:
    name = "MPC-2c" if preview else "MPC-1c"

    def factory(
        motor: MotorParams, inverter: InverterParams, settings: ConstrainedMPCSettings
    ) -> Controller:
        n_delay = int(getattr(inverter, "n_delay", int(inverter.delay)))
        return ConstrainedMPC(
            motor,
            inverter.T_s,
            name=name,
            preview=preview,
            settings=settings,
            V_dc=inverter.V_dc,
            n_delay=n_delay,
            U_max=inverter.U_max,
            n_sides=12 if settings.i_max is not None else MOTOR_LIMIT_SIDES,
        )

    factory.__doc__ = (
        f"{name}: constrained MPC (SVM hexagon, soft |i_dq| limit, DAQP), "
        + ("future references over the horizon" if preview else "reference held over the horizon")
        + "; the inverter's computation delay compensated"
    )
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

#: The default settings of each controller (a copy: :func:`~pmsmlab.control.reference.register`
#: adds to it). A new controller is a factory above plus an entry in BUILTIN_SETTINGS.
SETTINGS: dict[str, Any] = dict(BUILTIN_SETTINGS)

#: The names whose factories take ``(motor, inverter, settings)``; a controller added by
#: :func:`register` takes ``(motor, inverter, **options)``.
_BUILTIN = frozenset(FACTORIES)
#: The factories given by :func:`register`, by name.
_REGISTERED: dict[str, Factory] = {}

#: Every option some built-in controller reads; a user controller
#: (:mod:`pmsmlab.control.user_controller`) receives those given.
ALL_OPTIONS = tuple(dict.fromkeys(n for cls in FAMILIES for n in option_names(cls)))


def options_of(name: str) -> tuple[str, ...]:
    """The options controller ``name`` reads.

    Parameters
    ----------
    name : str
        A registry name (``"pi-1"``, ``"mpc-1d"``, ``"open-loop"``, ...) or a user
        controller reference (which may read any option).
    """
    key = _key(name)
    if is_reference(key) or key not in SETTINGS:  # a user controller without settings class
        return ALL_OPTIONS
    return option_names(type(SETTINGS[key]))


def settings_for(name: str, options: Mapping[str, Any] | None = None, motor: Any = None) -> Any:
    """The settings object of controller ``name``: its defaults on ``motor``
    (:func:`~pmsmlab.control.settings.defaults_for`: the paper's limits on the paper's
    motor) with ``options`` applied.

    Parameters
    ----------
    name : str
        A registry name.
    motor : Motor, optional
        The design motor (None: the paper's).
    options : mapping, optional
        Option name to value (None values mean "default"); an unknown option, or one the
        controller does not read, is an error naming the option and the controller.
        ``settings`` (an object of the controller's settings class) replaces the defaults
        the other options apply to.

    Raises
    ------
    ParameterError
        An unknown or inapplicable option, or an invalid value (``pi.w_ci: must be > 0``).
    """
    key = _key(name)
    given = {k: v for k, v in (options or {}).items() if v is not None}
    base = given.pop("settings", None)
    if base is None:
        base = defaults_for(SETTINGS[key], motor, given)
    if type(base) is not type(SETTINGS[key]):
        raise ParameterError(
            "settings", f"{key} takes {type(SETTINGS[key]).__name__}, got {type(base).__name__}"
        )
    check_options([key], given)
    return dataclasses.replace(base, **given)


def check_options(
    controllers: Iterable[str],
    options: Mapping[str, Any],
    label: Callable[[str], str] = str,
    takes_label: Callable[[str], str] | None = None,
) -> None:
    """Refuse an option (not None) that none of ``controllers`` reads.

    Parameters
    ----------
    controllers : iterable of str
        Registry names.
    options : mapping
        Option name to value; None means "not given".
    label : callable, optional
        How to name an option in the message (the command line gives its flag).
    takes_label : callable, optional
        How to name the valid options in the message [``label``].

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
            show = takes_label or label
            takes = ", ".join(sorted({show(o) for o in used}, key=str.lower))
            what = "does not apply to" if opt in ALL_OPTIONS else "is not an option of"
            raise ParameterError(label(opt), f"{what} {which} (it takes: {takes})")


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
    if not isinstance(name, str):
        raise TypeError(
            f"controller name must be a str such as 'pi-1', got {type(name).__name__} {name!r}"
        )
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
        raise PmsmlabError(
            f"controllers: give at least one name (valid: {', '.join(names(closed_loop_only))})"
        )
    return [_key(n) for n in out]


def make_controller(
    name: str,
    motor: Motor | None = None,
    inverter: InverterParams | None = None,
    **options: Any,
) -> Controller:
    """Build the controller ``name`` for ``motor`` at the inverter's control period.

    Parameters
    ----------
    name : str
        A registry name, see :func:`names`, or a user controller, ``file.py:factory`` or
        ``package.module:factory`` (:mod:`pmsmlab.control.user_controller`), which receives the
        options given.
    motor : MotorParams, optional
        The paper's motor when omitted.
    inverter : InverterParams, optional
        The paper's inverter when omitted.
    **options
        Controller settings: the fields of the controller's settings dataclass
        (:mod:`pmsmlab.control.settings`, :data:`SETTINGS`); ``None`` means "default".
        ``settings=`` an object of that class gives them all at once (the other options
        override its fields).

    Raises
    ------
    TypeError
        ``name`` is not a string, or ``motor``/``inverter`` is not the parameter class.
    PmsmlabError
        An unknown name, an unknown option or one the controller does not read (named,
        with the controller), or an invalid value (:class:`~pmsmlab.errors.ParameterError`).

    Examples
    --------
    >>> make_controller("pi-1").name
    'PI-1'
    >>> make_controller("mpc-1", N=10).settings.N  # a setting of MPCSettings
    10
    """
    key = _key(name)
    motor = _params_arg("motor", motor, (MotorParams, SalientMotorParams))
    inverter = _params_arg("inverter", inverter, InverterParams)
    options = {k: v for k, v in options.items() if v is not None}
    if is_reference(key):
        return build(key, motor, inverter, **options)
    if key == "open-loop" and options.get("replay") is not None:
        both = [k for k in ("v_d", "v_q") if k in options]
        if both:
            raise ParameterError(
                f"open_loop.{both[0]}",
                "has no effect with replay (the "
                "replayed file gives v_d and v_q); give one or the other",
            )
    if key in SETTINGS:
        settings = settings_for(key, options, motor)
    else:  # registered without a settings class: the options given, if some controller reads them
        check_options([key], options)
        settings = None
    if key in ("mpc-1d", "mpc-2d") and not inverter.delay:
        warnings.warn(
            f"{key} compensates one period of computation delay, but the inverter "
            "has none (delay=False, --delay not given): it will predict a delay "
            "that is not there",
            PmsmlabWarning,
            stacklevel=2,
        )
    if key in _BUILTIN:
        ctrl = FACTORIES[key](motor, inverter, settings)
    elif settings is not None:  # registered with a settings class: every field, validated
        fields = {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)}
        ctrl = FACTORIES[key](motor, inverter, **fields)
    else:
        ctrl = FACTORIES[key](motor, inverter, **options)
    if isinstance(ctrl, Controller) and settings is not None:
        ctrl.settings = settings
    return ctrl


def _params_arg(arg: str, value: Any, cls: type | tuple[type, ...]) -> Any:
    """``value`` or the default (the first class's ``cls()``), refusing another type (a
    dict, a path...)."""
    classes = cls if isinstance(cls, tuple) else (cls,)
    if value is None:
        return classes[0]()
    if not isinstance(value, classes):
        name = " or ".join(c.__name__ for c in classes)
        first = classes[0].__name__
        raise TypeError(
            f"{arg} must be a {name} (e.g. {first}(**fields) or "
            f"load_toml(path, {first}, {arg!r})), got {type(value).__name__}"
        )
    return value


def register(name: str, factory: Factory, *, settings: Any = None, replace: bool = False) -> None:
    """Offer ``factory`` under ``name`` wherever a registry name is accepted (Python API).

    Parameters
    ----------
    name : str
        Short name, e.g. ``"my-pi"`` (lower case, no ``:``).
    factory : callable
        ``factory(motor, inverter, **options) -> Controller``. Sweeps with worker processes
        or Dask import it by ``factory.__module__:factory.__qualname__``, so for those it
        must be defined at the top level of an importable module.
    settings : dataclass instance, optional
        The controller's default settings (a frozen dataclass, best a
        :class:`pmsmlab.control.settings_fields.Settings` subclass, which validates its fields).
        With it, ``make_controller`` refuses an option that is not one of its fields and
        calls the factory with every field; without it, the factory receives the options
        given.
    replace : bool
        Allow replacing an existing name (never a built-in one).

    Raises
    ------
    PmsmlabError
        A bad name, a built-in name, an existing name without ``replace``, or a factory
        that is not callable.
    """
    if not isinstance(name, str) or not name or ":" in name or name != name.lower():
        raise PmsmlabError(f"register: name must be lower case without ':', got {name!r}")
    if not callable(factory):
        raise PmsmlabError(f"register {name}: factory must be callable, got {factory!r}")
    if name in FACTORIES and name not in _REGISTERED:
        raise PmsmlabError(f"register {name}: a built-in controller has that name")
    if name in _REGISTERED and not replace:
        raise PmsmlabError(f"register {name}: already registered (pass replace=True)")
    if settings is not None and (
        not dataclasses.is_dataclass(settings) or isinstance(settings, type)
    ):
        raise PmsmlabError(
            f"register {name}: settings must be a dataclass instance (the "
            f"defaults), got {settings!r}"
        )
    FACTORIES[name] = factory
    SETTINGS.pop(name, None)
    if settings is not None:
        SETTINGS[name] = settings
    _REGISTERED[name] = factory


def unregister(name: str) -> None:
    """Remove a name given by :func:`register` (built-in names stay).

    Parameters
    ----------
    name : str
        A registered name; unknown names are ignored.
    """
    if _REGISTERED.pop(name, None) is not None:
        FACTORIES.pop(name, None)
        SETTINGS.pop(name, None)


def point_reference(name: str, executor: str = "serial") -> tuple[str, str | None]:
    """How a sweep point names its controller, and the source hash that keys its cache.

    Parameters
    ----------
    name : str
        A registry name, a registered name or a reference.
    executor : str
        ``"serial"`` or another executor (worker processes, Dask), whose workers must be
        able to import a registered factory.

    Returns
    -------
    reference : str
        A built-in name unchanged; a registered factory as ``module:qualname`` (as the name
        itself when running serially and it is not importable); a reference made absolute.
    source_sha256 : str or None
        :func:`source_hash` for user controllers, None for built-in ones.
    """
    if is_reference(name):
        ref = canonical(name)
        return ref, source_hash(ref)
    factory = _REGISTERED.get(name)
    if factory is None:
        return name, None
    module, qual = getattr(factory, "__module__", None), getattr(factory, "__qualname__", "")
    importable = module not in (None, "__main__") and qual.isidentifier()
    source = inspect.getsourcefile(factory)
    digest = hashlib.sha256(Path(source).read_bytes()).hexdigest() if source else None
    if importable:
        return f"{module}:{qual}", digest
    if executor != "serial":
        raise PmsmlabError(
            f"controller {name}: its factory {qual or factory!r} is defined "
            f"in {module or '?'}, which worker processes cannot import; run "
            "serially or register a top-level function of a module"
        )
    return name, digest
