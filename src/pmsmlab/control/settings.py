"""Controller settings: one frozen dataclass per controller family, the one place where every
design option and its default is written.

The registry (:mod:`pmsmlab.control.registry`) reads the options each controller takes from
these fields, ``make_controller`` builds one of these objects from its keyword options (an
unknown option is an error), the command line generates its ``--w-ci`` ... flags from the
fields and their metadata (help text, unit, flag name), and ``--controller-file FILE.toml``
is checked against them. A new field is a new option everywhere.

Each field's ``metadata`` holds ``help`` (one phrase), ``unit`` (SI, "" if none), ``check``
(how the value is validated: ``positive``, ``non_negative``, ``finite``, ``horizon``,
``fraction``, ``bool``, ``choice``, ``path``), optionally ``choices`` and ``flag`` (the
command-line flag when it is not ``--`` + the name with dashes; several fields may share one
flag, which then sets all of them, e.g. ``--gam-v``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

from pmsmlab.errors import ParameterError
from pmsmlab.params.plain import plain_dict
from pmsmlab.params.validation import finite, non_negative, positive

#: Speed-zero factor ``ω_z / (B_m/J)`` of the two PI presets (Table II).
PI_PRESETS: dict[str, float] = {"pi-1": 6000.0, "pi-2": 300.0}
#: Integrator discretizations of the PI cascade (:data:`pmsmlab.control.pi.DISCRETIZATIONS`).
PI_DISCRETIZATIONS = ("forward", "backward", "tustin")
#: Prediction models of the MPC (:data:`pmsmlab.control.prediction.PREDICTIONS`).
MPC_PREDICTIONS = ("euler", "exact")


def option(
    default: Any,
    help: str,
    unit: str = "",
    check: str = "positive",
    flag: str | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A settings field with its default and the metadata the registry and CLI read.

    Parameters
    ----------
    default : object
        The default value (the paper's).
    help : str
        One phrase for ``--help`` and the docs.
    unit : str
        SI unit, "" for none.
    check : str
        Validation applied in ``__post_init__`` (module docstring).
    flag : str, optional
        Command-line flag when it is not ``--`` + the name with dashes.
    choices : tuple of str, optional
        Valid values of a ``choice`` field.
    """
    meta = {"help": help, "unit": unit, "check": check, "flag": flag, "choices": choices}
    return field(default=default, metadata=meta)


def check_horizons(N: int, M: int) -> None:
    """Refuse a control horizon longer than the prediction horizon (eq. 19: ``M <= N``).

    Parameters
    ----------
    N, M : int
        Prediction and control horizons (samples).

    Raises
    ------
    ParameterError
        ``mpc.M`` when ``M > N``.
    """
    if M > N:
        raise ParameterError(
            "mpc.M",
            f"the control horizon must not exceed the prediction horizon N = {N}, got M = {M}",
        )


def check_field(prefix: str, f: dataclasses.Field, value: Any) -> Any:
    """``value`` of field ``f`` validated by its ``check`` metadata (numbers become float).

    Parameters
    ----------
    prefix : str
        The family's prefix for the error's field name (``"pi"`` -> ``pi.w_ci``).
    f : dataclasses.Field
        A field of a settings class.
    value : object
        The value given.

    Raises
    ------
    ParameterError
        The value's type or range is wrong (``pi.w_ci: must be > 0, got -1``).
    """
    name = f"{prefix}.{f.name}"
    kind = f.metadata["check"]
    if kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(name, f"must be true or false, got {value!r}")
        return value
    if kind == "choice":
        choices = f.metadata["choices"]
        if value not in choices:
            raise ParameterError(name, f"must be one of {', '.join(choices)}, got {value!r}")
        return value
    if kind == "path":
        if value is not None and not isinstance(value, str):
            raise ParameterError(name, f"must be a file path (a string), got {value!r}")
        return value
    if kind == "horizon":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ParameterError(name, f"must be a whole number >= 1, got {value!r}")
        return value
    if kind == "fraction":
        value = non_negative(name, value)
        if value >= 1.0:
            raise ParameterError(name, f"must be in [0, 1), got {value:g}")
        return value
    checks = {"positive": positive, "non_negative": non_negative, "finite": finite}
    return checks[kind](name, value)


class Settings:
    """Base of the settings dataclasses: ``__post_init__`` validates every field by its
    ``check`` metadata (see :func:`option`). ``prefix`` names the family in error messages
    (``pi`` -> ``pi.w_ci: must be > 0``), ``label`` in ``--help``."""

    prefix: ClassVar[str] = "controller"
    label: ClassVar[str] = "controller"

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            object.__setattr__(self, f.name, check_field(self.prefix, f, getattr(self, f.name)))


@dataclass(frozen=True)
class PISettings(Settings):
    """Settings of the IMC-designed PI cascade (PI-1, PI-2; the paper's Table II).

    Parameters
    ----------
    w_ci : float
        Current-loop bandwidth ω_ci (rad/s).
    w_cw : float
        Speed-loop bandwidth ω_cω (rad/s).
    w_z_factor : float
        Speed zero ``ω_z = w_z_factor · B_m/J`` (6000 for PI-1, 300 for PI-2).
    discretization : str
        Integrators: forward, backward or tustin.
    feedforward : bool
        Add the back-EMF and cross-coupling feed-forward.
    i_q_max : float
        Limit of ``i_q*`` (A).
    v_max : float
        Limit of ``v_d`` and ``v_q`` (V).
    """

    prefix: ClassVar[str] = "pi"
    label: ClassVar[str] = "PI"

    w_ci: float = option(628.0, "current bandwidth", "rad/s")
    w_cw: float = option(62.8, "speed bandwidth", "rad/s")
    w_z_factor: float = option(PI_PRESETS["pi-1"], "speed zero / (B_m/J)", "", check="non_negative")
    discretization: str = option(
        "forward", "integrators", check="choice", choices=PI_DISCRETIZATIONS
    )
    feedforward: bool = option(False, "add back-EMF/cross-coupling feed-forward", check="bool")
    i_q_max: float = option(20.0, "i_q* limit", "A")
    v_max: float = option(200.0, "voltage limit on v_d and v_q", "V")


@dataclass(frozen=True)
class _MPCCommon(Settings):
    """Fields shared by the clipped and the constrained MPC."""

    prefix: ClassVar[str] = "mpc"
    label: ClassVar[str] = "MPC"

    N: int = option(8, "prediction horizon N", check="horizon", flag="--horizon-n")
    M: int = option(2, "control horizon M", check="horizon", flag="--horizon-m")
    lam_id: float = option(1.0, "weight of the i_d error", check="non_negative")
    lam_w: float = option(0.1, "weight of the speed error", check="non_negative")
    gam_vd: float = option(
        0.5 / 200**2, "weight of Δv_d and Δv_q", check="non_negative", flag="--gam-v"
    )
    gam_vq: float = option(
        0.5 / 200**2, "weight of Δv_d and Δv_q", check="non_negative", flag="--gam-v"
    )
    prediction: str = option(
        "euler",
        "prediction model: the paper's Euler or the exact ZOH",
        check="choice",
        choices=MPC_PREDICTIONS,
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        check_horizons(self.N, self.M)


@dataclass(frozen=True)
class MPCSettings(_MPCCommon):
    """Settings of the cascade-free MPC (MPC-1, MPC-2 and their delay-compensated forms).

    Parameters
    ----------
    N, M : int
        Prediction and control horizons (periods), ``1 <= M <= N``.
    lam_id, lam_w : float
        Weights of the ``i_d`` and speed errors.
    gam_vd, gam_vq : float
        Weights of ``Δv_d`` and ``Δv_q`` (1/V²).
    prediction : str
        ``euler`` (the paper's) or ``exact`` (ZOH).
    v_max : float
        Clip of ``v_d`` and ``v_q`` (V).
    """

    v_max: float = option(200.0, "voltage limit on v_d and v_q", "V")


@dataclass(frozen=True)
class ConstrainedMPCSettings(_MPCCommon):
    """Settings of the constrained MPC (MPC-1c, MPC-2c): the MPC's without ``v_max`` (the
    inverter's SVM hexagon replaces the clip), plus the current limit and the margin.

    Parameters
    ----------
    N, M, lam_id, lam_w, gam_vd, gam_vq, prediction
        As :class:`MPCSettings`.
    i_max : float
        Soft limit of ``|i_dq|`` (A).
    margin : float
        Tightening of the hexagon, fraction in [0, 1).
    """

    label: ClassVar[str] = "MPC-1c/2c"

    i_max: float = option(20.0, "current limit |i_dq|", "A")
    margin: float = option(0.0, "hexagon tightening, fraction in [0, 1)", check="fraction")


@dataclass(frozen=True)
class OpenLoopSettings(Settings):
    """Settings of the open-loop voltage source.

    Parameters
    ----------
    v_d, v_q : float
        Constant voltages (V).
    replay : str or None
        CSV of ``v_d_V,v_q_V`` per period to replay instead.
    """

    prefix: ClassVar[str] = "open_loop"
    label: ClassVar[str] = "open loop"

    v_d: float = option(0.0, "constant v_d", "V", check="finite")
    v_q: float = option(100.0, "constant v_q", "V", check="finite")
    replay: str | None = option(None, "replay v_d_V,v_q_V per period from this CSV", check="path")


#: Every settings class, in the order the command line lists their options.
FAMILIES: tuple[type, ...] = (PISettings, MPCSettings, ConstrainedMPCSettings, OpenLoopSettings)

#: The built-in controllers by name, each with its default settings (PI-2 differs from PI-1
#: only in its speed zero). The registry (:mod:`pmsmlab.control.registry`) pairs each name
#: with its factory; the command line names them and shows their defaults from here, without
#: importing the controllers.
BUILTIN_SETTINGS: dict[str, Settings] = {
    "open-loop": OpenLoopSettings(),
    "pi-1": PISettings(w_z_factor=PI_PRESETS["pi-1"]),
    "pi-2": PISettings(w_z_factor=PI_PRESETS["pi-2"]),
    "mpc-1": MPCSettings(),
    "mpc-2": MPCSettings(),
    "mpc-1d": MPCSettings(),
    "mpc-2d": MPCSettings(),
    "mpc-1c": ConstrainedMPCSettings(),
    "mpc-2c": ConstrainedMPCSettings(),
}


def option_names(cls: type) -> tuple[str, ...]:
    """The option names (field names) of a settings class.

    Parameters
    ----------
    cls : type
        One of :data:`FAMILIES`.
    """
    return tuple(f.name for f in dataclasses.fields(cls))


def as_dict(settings: Any) -> dict[str, Any]:
    """A settings object as a JSON-able dict, with its class name under ``"class"``.

    Parameters
    ----------
    settings : dataclass instance
        One of the :data:`FAMILIES` classes.
    """
    out: dict[str, Any] = {"class": type(settings).__name__}
    for k, v in plain_dict(settings).items():
        out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
    return out
