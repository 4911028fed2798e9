"""Load parameter dataclasses from TOML, refusing unknown keys.

A file may give only some fields; the others take the dataclass defaults: the paper's values
for the motor (Table I) and the inverter, no load side and a rigid shaft for the mechanics,
ideal sensors. That is said in one warning naming each defaulted field and its value, unless
the file says so itself with ``base = "defaults"`` (at top level or in the table), or
``base = "paper"`` for a motor or an inverter (whose defaults are the paper's).
"""

from __future__ import annotations

import dataclasses
import tomllib
import warnings
from pathlib import Path
from typing import Any, TypeVar

from pmsmlab.errors import ParameterError, PmsmlabError, PmsmlabWarning

T = TypeVar("T")

#: Where the defaults of each parameter class come from, for the warning (module docstring).
DEFAULTS_FROM = {
    "MotorParams": "the paper's values (Table I)",
    "SalientMotorParams": "the paper's values (Table I)",
    "InverterParams": "the paper's inverter (540 V, 1 kHz, no delay, ideal devices)",
    "MechanicsParams": "the defaults (0: no load-side inertia, friction or shaft damping; "
    "K_sh = inf: a rigid shaft)",
    "SensorParams": "the defaults (0: an ideal sensor)",
}
#: The classes whose defaults are the paper's: ``base = "paper"`` may say so.
PAPER_BASED = ("MotorParams", "SalientMotorParams", "InverterParams")


def from_mapping(cls: type[T], data: dict[str, Any], section: str) -> T:
    """Build ``cls`` from a mapping; a key that is not a field is an error (a typo must not
    be silently ignored). A class with its own ``from_mapping(data, section)`` classmethod
    (the motor, which takes either of two forms) builds itself.

    Parameters
    ----------
    data : dict
        The section's keys and values.
    section : str
        Section name, for the error messages.
    """
    custom = getattr(cls, "from_mapping", None)
    if custom is not None:
        return custom(data, section)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - names)
    if unknown:
        raise ParameterError(
            f"{section}.{unknown[0]}", f"unknown key (valid keys: {', '.join(sorted(names))})"
        )
    return cls(**data)


def load_toml(path: str | Path, cls: type[T], section: str, ignore: tuple[str, ...] = ()) -> T:
    """Read ``cls`` from a TOML file.

    The file holds the fields either at top level or in a table named ``section``
    (e.g. ``[motor]``). Fields it does not give take the paper's values (module docstring).
    Top-level tables named in ``ignore`` (a motor file's ``[about]``) are not read.

    Parameters
    ----------
    path : str or Path
        The TOML file (UTF-8).
    cls : type
        The parameter dataclass, e.g. :class:`~pmsmlab.params.MotorParams`.
    section : str
        The table name and the prefix of field names in messages.
    ignore : tuple of str
        Top-level tables to leave out (descriptions, not fields).

    Raises
    ------
    PmsmlabError
        The file cannot be read, is not UTF-8, is not TOML, or a field is unknown or invalid.
    """
    path = Path(path)
    data = read_toml(path)
    for name in ignore:
        if isinstance(data.get(name), dict):
            del data[name]
    base = data.pop("base", None)
    if set(data) == {section} and isinstance(data[section], dict):
        data = dict(data[section])
        base = data.pop("base", base)
    bases = ("paper", "defaults") if cls.__name__ in PAPER_BASED else ("defaults",)
    if base is not None and base not in bases:
        allowed = " or ".join(f'"{b}"' for b in bases)
        why = "" if "paper" in bases else f" (the paper has no {section} table)"
        raise ParameterError(f"{section}.base", f"must be {allowed}{why}, got {base!r} (in {path})")
    try:
        obj = from_mapping(cls, data, section)
    except ParameterError as exc:
        reason = exc.reason
        if reason.startswith("unknown key (valid keys: "):  # base is a key of the file too
            reason = reason[:-1] + ", and base)"
        raise ParameterError(exc.field, f"{reason} (in {path})") from None
    except TypeError as exc:  # e.g. a table where a number belongs
        raise PmsmlabError(f"{path}: {exc}") from None
    built = type(obj)  # the motor's form decides which fields it has
    # an optional field (default None, e.g. a motor's ratings) takes no default value
    missing = [
        f
        for f in dataclasses.fields(built)  # type: ignore[arg-type]
        if f.name not in data and f.default is not None
    ]
    if missing and base is None:
        values = ", ".join(f"{f.name} = {_show(getattr(obj, f.name))}" for f in missing)
        source = DEFAULTS_FROM.get(built.__name__, "the defaults")
        warnings.warn(
            f"{path}: {section} fields not in the file take {source}: {values} "
            f'(add base = "{bases[0]}" to the file to say so)',
            PmsmlabWarning,
            stacklevel=2,
        )
    return obj


def _show(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def read_toml(path: Path) -> dict[str, Any]:
    """The tables of a TOML file, with one-line errors.

    Parameters
    ----------
    path : Path
        The file (UTF-8).

    Raises
    ------
    PmsmlabError
        The file cannot be read, is not UTF-8 (naming the byte and line) or not TOML.
    """
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise PmsmlabError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise PmsmlabError(
            f"{path}: not UTF-8 text (byte {raw[exc.start]:#04x} on line "
            f"{line}); save the file as UTF-8"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PmsmlabError(f"{path}: not valid TOML ({exc})") from None
