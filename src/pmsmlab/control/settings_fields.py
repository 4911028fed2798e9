"""The fields of the controller settings dataclasses (:mod:`pmsmlab.control.settings`): an
option with its default and metadata, its validation by that metadata, the option names of
a settings class and its JSON form.

Each field's ``metadata`` holds ``help`` (one phrase), ``unit`` (SI, "" if none), ``check``
(how the value is validated: ``positive``, ``non_negative``, ``finite``, ``horizon``,
``fraction`` (or None), ``bool``, ``choice``, ``path``, ``optional_positive``: None or
> 0, ``optional_non_negative``), optionally ``choices`` and ``flag`` (the
command-line flag when it is not ``--`` + the name with dashes; several fields may share one
flag, which then sets all of them, e.g. ``--gam-v``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field
from typing import Any, ClassVar

from pmsmlab.errors import ParameterError
from pmsmlab.params.plain import plain_dict
from pmsmlab.params.validation import finite, non_negative, positive

__all__ = ["Settings", "as_dict", "check_field", "option", "option_names"]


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
    if kind.startswith("optional_") or kind == "fraction":  # None allowed
        if value is None:
            return None
        kind = kind.removeprefix("optional_")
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


def option_names(cls: type) -> tuple[str, ...]:
    """The option names (field names) of a settings class.

    Parameters
    ----------
    cls : type
        One of :data:`pmsmlab.control.settings.FAMILIES`.
    """
    return tuple(f.name for f in dataclasses.fields(cls))


def as_dict(settings: Any) -> dict[str, Any]:
    """A settings object as a JSON-able dict, with its class name under ``"class"``.

    Parameters
    ----------
    settings : dataclass instance
        One of the :data:`pmsmlab.control.settings.FAMILIES` classes.
    """
    out: dict[str, Any] = {"class": type(settings).__name__}
    for k, v in plain_dict(settings).items():
        out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
    return out
