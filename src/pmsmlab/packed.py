"""Named records packed for numba: one helper for the plant's and the controllers' records.

A record is a NamedTuple of plain numbers (fields annotated ``float``, ``bool`` or ``int``)
or of other records. :func:`pack` turns it into a one-element NumPy structured array of
:func:`record_dtype`; compiled code reads its fields by name (``c[0].kit_w``, or
``p.motor.L_d`` after ``p = p[0]``), so a new field is one line in its record and one in
the function that builds it, and re-indexes nothing. A packed record is passed to a
compiled function as one array (cheap to unbox), and a record that holds state is written in
place through it.

A state record whose fields are all ``float`` is also a flat float vector
(:func:`floats_of`, :func:`set_floats`): the form snapshots and worker processes exchange.
"""

from __future__ import annotations

from functools import cache
from typing import Any, NamedTuple, get_type_hints

import numpy as np

from pmsmlab.errors import ParameterError

#: NumPy types of the scalar field annotations allowed in a record.
_SCALARS = {float: np.float64, bool: np.bool_, int: np.int64}


@cache
def record_dtype(cls: type) -> np.dtype:
    """The structured dtype of a record class: one field per annotation, nested records as
    nested structures (aligned, as numba prefers).

    Parameters
    ----------
    cls : type
        A record NamedTuple class (fields annotated ``float``, ``bool``, ``int`` or another
        record class).

    Raises
    ------
    TypeError
        A field of another type.
    """
    fields: list[tuple[str, Any]] = []
    for name, typ in get_type_hints(cls).items():
        if isinstance(typ, type) and issubclass(typ, tuple) and hasattr(typ, "_fields"):
            fields.append((name, record_dtype(typ)))
        elif typ in _SCALARS:
            fields.append((name, _SCALARS[typ]))
        else:
            raise TypeError(
                f"{cls.__name__}.{name}: a record field is float, bool, int or "
                f"a record, not {typ!r}"
            )
    return np.dtype(fields, align=True)


def pack(record: NamedTuple) -> np.ndarray:
    """A record as a one-element structured array of :func:`record_dtype`.

    Parameters
    ----------
    record : NamedTuple
        A record (e.g. :class:`pmsmlab.plant.records.PlantRecord`).
    """
    # a NamedTuple of NamedTuples is a nested tuple in field order: NumPy fills the
    # structure from it position by position
    return np.array([record], dtype=record_dtype(type(record)))


def floats_of(packed: np.ndarray) -> np.ndarray:
    """A packed all-float record as a new flat float array, in field order.

    Parameters
    ----------
    packed : numpy.ndarray
        From :func:`pack`, every field float64.
    """
    return packed.view(np.float64).copy()


def set_floats(packed: np.ndarray, values: Any, field: str) -> None:
    """Write a flat float vector of :func:`floats_of` into a packed all-float record.

    Parameters
    ----------
    packed : numpy.ndarray
        From :func:`pack`, every field float64; written in place.
    values : array_like
        One number per field, in field order.
    field : str
        The field named in the error (``"pi.state"``).

    Raises
    ------
    ParameterError
        Not one number per field.
    """
    v = np.asarray(values, dtype=float)
    names = packed.dtype.names or ()
    if v.shape != (len(names),):
        raise ParameterError(
            field, f"must have {len(names)} entries ({', '.join(names)}), got shape {v.shape}"
        )
    packed.view(np.float64)[:] = v


def copy_record(a: np.ndarray) -> np.ndarray:
    """``a.copy()`` of a structured array, byte for byte: NumPy copies a record field by
    field (about 9 µs for the plant's record), bytes take well under one.

    Parameters
    ----------
    a : numpy.ndarray
        A structured array.
    """
    out = np.empty(a.shape, a.dtype)
    out.view(np.uint8)[...] = a.view(np.uint8)
    return out
