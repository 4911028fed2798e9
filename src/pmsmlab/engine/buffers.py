"""Memory for a run's two large arrays, reused from one run to the next.

A 3 s run logs 21 000 phase-current rows and 3000 state records (1.4 MB). Allocated
fresh, that memory comes from the operating system at every run: ``malloc`` hands blocks
this large back when they are freed (``munmap``, or a trim of the heap), and the next run's
first write to each 4 KiB page faults, about 0.7 µs a page here, some 0.25 ms a run, more
than everything else ``simulate()`` does outside the compiled loop. :func:`take` keeps
the last few such arrays and hands one out again once nothing but this module refers to
it, so a run writes into memory already mapped.

An array is reused only when its reference count shows that no other object holds it:
not the run that took it, not a result's views of it (``t_fine`` and ``i_abc`` are views
of the phase-current log), not a view of those. So two results never share memory, and a
result keeps its arrays for as long as it lives. A lock makes taking an array atomic
between threads.
"""

from __future__ import annotations

import math
import os
import sys
import threading

import numpy as np

#: Largest array kept for reuse (bytes); longer runs allocate as before (their page
#: faults are a small part of their time).
MAX_BYTES = 8 * 1024**2
#: Arrays kept at most (the oldest is forgotten first, in use or not).
MAX_KEPT = 4

_kept: list[np.ndarray] = []
_lock = threading.Lock()


def _new_lock() -> None:  # a fork while another thread held the lock would leave it held
    global _lock
    _lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_new_lock)
#: ``sys.getrefcount`` of a kept array nothing else holds: the list, the loop variable
#: and the call's argument.
_FREE = 3


def take(shape: tuple[int, ...], dtype: np.dtype | type, fill: float | None = 0.0) -> np.ndarray:
    """A C-ordered array of ``shape`` and ``dtype``, reused when one is free.

    Parameters
    ----------
    shape : tuple of int
        The shape.
    dtype : numpy.dtype
        The element type.
    fill : float or None
        Every element set to this value (as ``np.full``); None: a reused array keeps its
        old contents (for a scratch array every element of which the run writes before
        anything reads it), a new one is zeros.

    Returns
    -------
    numpy.ndarray
        Owned by the caller until it drops every reference to it and its views.
    """
    dtype = np.dtype(dtype)
    nbytes = math.prod(shape) * dtype.itemsize
    if nbytes == 0 or nbytes > MAX_BYTES:
        return _new(shape, dtype, fill)
    with _lock:
        for a in _kept:
            if a.shape == shape and a.dtype == dtype and sys.getrefcount(a) == _FREE:
                out = a  # the caller's reference makes it busy before the lock is released
                break
        else:
            out = _new(shape, dtype, fill)
            _kept.append(out)
            if len(_kept) > MAX_KEPT:
                del _kept[0]
            return out
    if fill is not None:
        out.fill(fill)
    return out


def _new(shape: tuple[int, ...], dtype: np.dtype, fill: float | None) -> np.ndarray:
    return np.zeros(shape, dtype) if fill is None or fill == 0.0 else np.full(shape, fill, dtype)


def clear() -> None:
    """Forget every kept array (the memory of those no longer in use is freed)."""
    with _lock:
        _kept.clear()
