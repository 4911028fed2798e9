"""Memory budget: a run's arrays are estimated before they are allocated.

The limit is ``PMSMLAB_MEMORY_LIMIT`` if set (bytes, or a number with a ``K``/``M``/``G``
suffix, powers of 1024, e.g. ``4G``), else half of the machine's physical memory. A run
whose estimate exceeds it is refused with the estimate in the message, before any work:
``numpy`` would otherwise fail (or the machine swap) after minutes of simulation.
"""

from __future__ import annotations

import os

from pmsmlab.errors import ParameterError

ENV = "PMSMLAB_MEMORY_LIMIT"
_SUFFIX = {"K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}


def gib(n_bytes: float) -> str:
    """``n_bytes`` as ``"1.23 GiB"`` (or MiB below one GiB).

    Parameters
    ----------
    n_bytes : float
        A size in bytes.
    """
    if n_bytes >= 1024**3:
        return f"{n_bytes / 1024**3:.3g} GiB"
    return f"{n_bytes / 1024**2:.3g} MiB"


def memory_limit() -> int:
    """The memory a single run may use (bytes), see the module docstring.

    Raises
    ------
    ParameterError
        ``PMSMLAB_MEMORY_LIMIT`` is not a size.
    """
    text = os.environ.get(ENV, "").strip()
    if text:
        scale = _SUFFIX.get(text[-1].upper(), 1)
        number = text[:-1] if scale > 1 else text
        try:
            value = float(number) * scale
        except ValueError:
            value = -1.0
        if not value > 0:
            raise ParameterError(ENV, f"must be a size such as 4G or 500M, got {text!r}")
        return int(value)
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2)
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 * 1024**3


def check_memory(n_bytes: float, what: str, remedy: str, field: str = "memory") -> None:
    """Refuse a run whose estimated memory ``n_bytes`` exceeds :func:`memory_limit`.

    Parameters
    ----------
    n_bytes : float
        Estimated peak memory of the run (bytes).
    what : str
        What needs it, e.g. ``"a 1e+06 s run (1e9 periods)"``.
    remedy : str
        What the user can change.
    field : str
        The field named in the error.

    Raises
    ------
    ParameterError
        With the estimate, the limit and the remedy.
    """
    limit = memory_limit()
    if n_bytes > limit:
        raise ParameterError(
            field,
            f"{what} needs about {gib(n_bytes)} of memory, above the "
            f"limit of {gib(limit)} (half the RAM, or {ENV}); {remedy}",
        )
