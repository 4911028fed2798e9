"""Load parameter dataclasses from TOML, refusing unknown keys."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any, TypeVar

from pmsmlab.errors import ParameterError, PmsmlabError

T = TypeVar("T")


def from_mapping(cls: type[T], data: dict[str, Any], section: str) -> T:
    """Build ``cls`` from a mapping; a key that is not a field is an error (a typo must not
    be silently ignored). A class with its own ``from_mapping(data, section)`` classmethod
    (the motor, which takes either of two forms) builds itself."""
    custom = getattr(cls, "from_mapping", None)
    if custom is not None:
        return custom(data, section)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - names)
    if unknown:
        raise ParameterError(
            f"{section}.{unknown[0]}",
            f"unknown key (valid keys: {', '.join(sorted(names))})")
    return cls(**data)


def load_toml(path: str | Path, cls: type[T], section: str) -> T:
    """Read ``cls`` from a TOML file.

    The file holds the fields either at top level or in a table named ``section``
    (e.g. ``[motor]``).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PmsmlabError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PmsmlabError(f"{path}: not valid TOML ({exc})") from None
    if set(data) == {section} and isinstance(data[section], dict):
        data = data[section]
    try:
        return from_mapping(cls, data, section)
    except ParameterError as exc:
        raise ParameterError(exc.field, f"{exc.reason} (in {path})") from None
