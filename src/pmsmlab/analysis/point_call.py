"""What a point function is and how one call of it is run, shared by every executor
(:mod:`pmsmlab.analysis.executor` and its Dask backend :mod:`pmsmlab.analysis.dask_backend`):
a point is a JSON-able dict, the function returns a JSON-able dict, and a failure becomes
one line of text that travels back instead of the exception.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pmsmlab.analysis.cache import to_jsonable
from pmsmlab.errors import ParameterError
from pmsmlab.user_code import location, one_line

#: A point function: one JSON-able point in, one JSON-able dict out.
PointFn = Callable[[dict[str, Any]], dict[str, Any]]
#: What an executor calls as each point ends: ``finish(index, result, error)``.
Finish = Callable[[int, dict[str, Any] | None, str | None], None]


def format_error(exc: BaseException) -> str:
    """Describe an exception on one line, ``"ExceptionType: message"``.

    Parameters
    ----------
    exc : BaseException
        The exception.

    Returns
    -------
    str
        The type name and the message with all whitespace runs (newlines included) collapsed
        to single spaces; just the type name if the message is empty; for an exception from
        the user's code, its innermost user frame (:func:`pmsmlab.user_code.location`).
    """
    return one_line(exc) + location(exc)


def call_point(fn: PointFn, point: dict[str, Any]) -> tuple[dict[str, Any] | None, str | None]:
    """Run ``fn`` on one point wherever the executor puts it; never raises for a point error.

    Exceptions are turned into strings here, in the worker, so that an exception that does
    not pickle cannot break the transport back to the parent.

    Parameters
    ----------
    fn : callable
        The point function.
    point : dict
        The point (JSON types).

    Returns
    -------
    (dict or None, str or None)
        The result normalized to JSON types and None, or None and :func:`format_error`.
    """
    try:
        result = fn(point)
        if not isinstance(result, dict):
            raise TypeError(f"fn returned {type(result).__name__}, expected a dict")
        return to_jsonable(result), None
    except Exception as exc:  # any failure of fn belongs to its point
        return None, format_error(exc)


def check_executor_name(executor: str) -> str:
    """Refuse an executor that is neither ``"process"``, ``"serial"``, ``"local"`` nor a
    Dask scheduler address.

    Parameters
    ----------
    executor : str
        The executor.

    Returns
    -------
    str
        ``executor``.

    Raises
    ------
    ParameterError
        Naming ``executor``.
    """
    if isinstance(executor, str) and executor:
        if executor in ("process", "serial", "local") or "://" in executor:
            return executor
        host, sep, port = executor.rpartition(":")
        if sep and host and port.isdigit():
            return executor
    raise ParameterError(
        "executor",
        "must be 'process', 'serial', 'local' or a Dask scheduler address "
        f"such as tcp://host:8786, got {executor!r}",
    )
