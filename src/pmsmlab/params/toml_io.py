"""Load parameter dataclasses from TOML, refusing unknown keys.

A file may give only some fields; the others take the paper's values (the dataclass
defaults). That is said in one warning naming them, unless the file says so itself with
``base = "paper"`` (at top level or in the table), which is the only base there is.
"""

from __future__ import annotations

import dataclasses
import tomllib
import warnings
from pathlib import Path
from typing import Any, TypeVar

from pmsmlab.errors import ParameterError, PmsmlabError, PmsmlabWarning

T = TypeVar("T")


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
    data = _read(path)
    for name in ignore:
        if isinstance(data.get(name), dict):
            del data[name]
    base = data.pop("base", None)
    if set(data) == {section} and isinstance(data[section], dict):
        data = dict(data[section])
        base = data.pop("base", base)
    if base is not None and base != "paper":
        raise ParameterError(
            f"{section}.base", f'must be "paper" (the only base), got {base!r} (in {path})'
        )
    try:
        obj = from_mapping(cls, data, section)
    except ParameterError as exc:
        raise ParameterError(exc.field, f"{exc.reason} (in {path})") from None
    except TypeError as exc:  # e.g. a table where a number belongs
        raise PmsmlabError(f"{path}: {exc}") from None
    # the fields of the class built (a motor file's form decides it); an optional field
    # (default None, e.g. a motor's ratings) takes no paper value
    missing = [
        f.name
        for f in dataclasses.fields(type(obj))  # type: ignore[arg-type]
        if f.name not in data and f.default is not None
    ]
    if missing and base is None:
        warnings.warn(
            f"{path}: {section} fields not in the file take the paper's values: "
            f'{", ".join(missing)} (add base = "paper" to the file to say so)',
            PmsmlabWarning,
            stacklevel=2,
        )
    return obj


def _read(path: Path) -> dict[str, Any]:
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
