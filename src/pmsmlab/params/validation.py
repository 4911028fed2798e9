"""Small validators shared by the parameter dataclasses.

Each raises :class:`pmsmlab.errors.ParameterError` naming the field and the reason.
"""

from __future__ import annotations

import math
from typing import Any

from pmsmlab.errors import ParameterError


def finite(field: str, value: Any) -> float:
    """Return ``value`` as float, refusing non-numbers, NaN and infinities.

    Parameters
    ----------
    field : str
        Field name, for the error.
    value : object
        The value.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(field, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(field, f"must be finite, got {value}")
    return value


def positive(field: str, value: Any) -> float:
    """Finite and > 0.

    Parameters
    ----------
    field : str
        Field name, for the error.
    value : object
        The value.
    """
    value = finite(field, value)
    if value <= 0.0:
        raise ParameterError(field, f"must be > 0, got {value:g}")
    return value


def non_negative(field: str, value: Any) -> float:
    """Finite and >= 0.

    Parameters
    ----------
    field : str
        Field name, for the error.
    value : object
        The value.
    """
    value = finite(field, value)
    if value < 0.0:
        raise ParameterError(field, f"must be >= 0, got {value:g}")
    return value


def whole(field: str, value: Any, minimum: int = 0) -> int:
    """``value`` as an int, refusing non-integers (bools and 1.5 included) and values below
    ``minimum``; an integral float (2.0) is accepted.

    Parameters
    ----------
    field : str
        Name for the error message (``"sensors.N_lines"``).
    value : object
        The value given.
    minimum : int
        Smallest allowed value.
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value != int(value)
    ):
        raise ParameterError(field, f"must be a whole number, got {value!r}")
    if value < minimum:
        raise ParameterError(field, f"must be >= {minimum}, got {int(value)}")
    return int(value)


def check_fields(obj: Any, prefix: str, kinds: dict[str, str]) -> None:
    """Validate dataclass fields in place by kind (``finite|positive|non_negative``).

    Frozen dataclasses call this from ``__post_init__``; values are normalised to float.

    Parameters
    ----------
    obj : dataclass
        The instance (fields replaced by floats in place).
    prefix : str
        Prefix of the field names in errors (``motor``).
    kinds : dict
        Field name → ``finite``, ``positive`` or ``non_negative``.
    """
    checks = {"finite": finite, "positive": positive, "non_negative": non_negative}
    for name, kind in kinds.items():
        value = checks[kind](f"{prefix}.{name}", getattr(obj, name))
        object.__setattr__(obj, name, value)
