"""A parameter dataclass as a plain dict, fast: every result carries its settings.

:func:`dataclasses.asdict` recurses into every value and deep-copies it; the parameter classes hold
numbers, strings and booleans, for which the deep copy is the value itself. :func:`plain_dict`
returns the same dict by reading the fields, and falls back to :func:`dataclasses.asdict` whenever a
value is anything else (a tuple, a nested dataclass, a NumPy scalar).
"""

from __future__ import annotations

import dataclasses
from typing import Any

#: Values whose deep copy is the value itself (:func:`copy.deepcopy` returns them as is).
ATOMS = frozenset({float, int, bool, str, type(None)})


_names: dict[type, tuple[str, ...]] = {}


def _field_names(obj: Any) -> tuple[str, ...]:
    names = _names.get(type(obj))
    if names is None:
        names = _names[type(obj)] = tuple(f.name for f in dataclasses.fields(obj))
    return names


def plain_dict(obj: Any) -> dict[str, Any]:
    """``dataclasses.asdict(obj)``, the same dict (keys, order, values), a new one per call.

    Parameters
    ----------
    obj : dataclass instance
        E.g. a :class:`~pmsmlab.params.MotorParams`.
    """
    out = {name: getattr(obj, name) for name in _field_names(obj)}
    for value in out.values():
        if type(value) not in ATOMS:
            return dataclasses.asdict(obj)
    return out
