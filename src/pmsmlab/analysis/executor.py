"""Run the points of a sweep serially, in local worker processes or on a Dask cluster.

One interface, :func:`run_points`, whatever runs the points:

``"serial"``
    A loop in this process. Easiest to debug; Ctrl-C stops it at once.
``"process"`` (default)
    A :class:`concurrent.futures.ProcessPoolExecutor` on this machine.
``"local"``
    A throw-away :class:`distributed.LocalCluster` (one single-threaded worker process per
    core), closed when the sweep ends.
any other string
    The address of a running Dask scheduler, e.g. ``"tcp://host:8786"``; the workers must
    be able to import ``pmsmlab`` (and the module that defines ``fn``) at the same version.

A point is a JSON-able dict of all the settings that determine its result; ``fn`` is a
function defined at the top level of an importable module (so that it pickles by name),
taking one point and returning a JSON-able dict. ``fn`` receives the point as it reads back
from JSON (tuples as lists, NumPy scalars as Python numbers), and its result is normalized
the same way, so a result is identical whether it was computed now, by any executor, or
read from the cache.

An exception raised by ``fn`` fails only its own point: the point's
:attr:`PointOutcome.error` is the one line ``"ExceptionType: message"`` and the other points
go on. :class:`KeyboardInterrupt` (Ctrl-C) is not a point failure: it stops the sweep,
terminates the workers and propagates; points finished until then are in the cache.

Start method of the process pool: **forkserver**. Measured on Linux with numpy and numba
imported, two workers, trivial tasks: ``fork`` 0.02 s per pool, ``forkserver`` 0.57 s for the
first pool (the server starts and imports numpy and numba once) and 0.04 s for each later
pool, ``spawn`` 0.8 s for every pool. Against points that simulate seconds of a drive the
one-off half second does not matter, while ``fork`` is only safe if the parent has started no
threads, which this module cannot know: tqdm's monitor thread, a Dask client, BLAS pools and
numba's OpenMP/TBB threading layers all start threads, and a child forked while one of them
holds a lock can deadlock. A forkserver is itself started from a clean single-threaded
process. It is also the default of Python >= 3.14 on Linux. Consequences: as with
``spawn``, ``fn`` must be importable by name (not a lambda or a function defined in
``__main__`` without an ``if __name__ == "__main__":`` guard), and numba functions are
compiled in each worker, which is why the kernels use ``cache=True``. The server preloads
numpy, numba and the module defining ``fn`` so workers start with them imported.

Workers ignore SIGINT, so Ctrl-C in a terminal reaches only the parent, which cancels what
has not started and terminates the workers.

If a worker process dies (e.g. a segmentation fault in compiled code), the process pool
breaks: every point not finished by then is reported with an error naming
``BrokenProcessPool``, and the finished ones are kept (and cached). Every exit of the pool
is bounded (:func:`pmsmlab.analysis.pool.process_pool`): a worker that does not exit
within :data:`~pmsmlab.analysis.pool.SHUTDOWN_TIMEOUT` of the end of the work is
terminated, so a death that CPython's pool does not notice cannot hang the sweep.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from typing import Any

from tqdm import tqdm

from pmsmlab.analysis.cache import PointCache, code_version, to_jsonable
from pmsmlab.analysis.pool import process_pool
from pmsmlab.errors import ParameterError
from pmsmlab.user_code import location, one_line

__all__ = [
    "START_METHOD",
    "PointOutcome",
    "check_executor",
    "format_error",
    "run_points",
    "run_simulation_points",
]


#: multiprocessing start method of the ``"process"`` executor (see the module docstring).
START_METHOD = "forkserver"


#: Modules the forkserver imports once so that forked workers start with them
#: (``"__main__"`` is multiprocessing's own default: the main script, if there is one).
_PRELOAD = ("__main__", "numpy", "numba")


PointFn = Callable[[dict[str, Any]], dict[str, Any]]


Finish = Callable[[int, dict[str, Any] | None, str | None], None]


@dataclass(frozen=True)
class PointOutcome:
    """What became of one sweep point.

    Attributes
    ----------
    point : dict
        The point as given to :func:`run_points`.
    result : dict or None
        The result of ``fn`` (normalized to JSON types), None if the point failed.
    error : str or None
        ``"ExceptionType: message"`` on one line if the point failed, else None.
    cached : bool
        True if the result was read from the cache instead of being computed.
    """

    point: dict[str, Any]
    result: dict[str, Any] | None
    error: str | None
    cached: bool

    @property
    def ok(self) -> bool:
        """True if the point has a result."""
        return self.error is None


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
    return one_line(exc) + location(exc)  # the user's file and line, if it came from there


def _call_point(fn: PointFn, point: dict[str, Any]) -> tuple[dict[str, Any] | None, str | None]:
    """Run ``fn`` on one point wherever the executor puts it; never raises for a point error.

    Exceptions are turned into strings here, in the worker, so that an exception that does
    not pickle cannot break the transport back to the parent.
    """
    try:
        result = fn(point)
        if not isinstance(result, dict):
            raise TypeError(f"fn returned {type(result).__name__}, expected a dict")
        return to_jsonable(result), None
    except Exception as exc:  # any failure of fn belongs to its point
        return None, format_error(exc)


def _ignore_sigint() -> None:
    """Worker initializer: leave Ctrl-C to the parent, which terminates the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _check_workers(workers: int | None) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", f"must be an integer >= 1, got {workers!r}")
    return workers


def _check_executor(executor: str) -> str:
    if not isinstance(executor, str) or not executor:
        raise ParameterError(
            "executor",
            "must be 'process', 'serial', 'local' or a Dask scheduler address "
            f"such as tcp://host:8786, got {executor!r}",
        )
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


def check_executor(executor: str, workers: int | None = None) -> None:
    """Refuse a bad executor or worker count before any work starts.

    Parameters
    ----------
    executor : str
        As for :func:`run_points`.
    workers : int, optional
        As for :func:`run_points`.

    Raises
    ------
    ParameterError
        Naming ``executor`` or ``workers``.
    """
    _check_executor(executor)
    _check_workers(workers)


class _Progress:
    """A tqdm bar on stderr (points done, rate, time left), silent when not a terminal."""

    def __init__(self, total: int, done: int, enabled: bool, desc: str) -> None:
        isatty = getattr(sys.stderr, "isatty", None)
        disable = not (enabled and callable(isatty) and isatty())
        self._failed = 0
        # initial= keeps the cached points out of the rate, so the time left is honest.
        self._bar = tqdm(
            total=total,
            initial=done,
            desc=desc,
            unit="pt",
            file=sys.stderr,
            disable=disable,
            dynamic_ncols=True,
        )

    def step(self, failed: bool) -> None:
        if failed:
            self._failed += 1
            self._bar.set_postfix(failed=self._failed, refresh=False)
        self._bar.update(1)

    def close(self) -> None:
        self._bar.close()


def run_points(
    fn: PointFn,
    points: Sequence[dict[str, Any]],
    *,
    executor: str = "process",
    workers: int | None = None,
    cache: PointCache | None = None,
    progress: bool = True,
    desc: str = "sweep",
    preload: Sequence[str] = (),
    dask_timeout: float | None = None,
) -> list[PointOutcome]:
    """Run ``fn`` on every point and return the outcomes in the order of ``points``.

    Parameters
    ----------
    fn : callable
        Top-level (picklable by name) function taking one point and returning a JSON-able
        dict.
    points : sequence of dict
        JSON-able dicts, each holding every setting its result depends on (they are the
        cache keys).
    executor : str, optional
        ``"process"`` (default), ``"serial"``, ``"local"`` (a temporary local Dask cluster)
        or a Dask scheduler address such as ``"tcp://host:8786"``.
    workers : int, optional
        Worker processes for ``"process"`` and ``"local"`` (default: ``os.cpu_count()``;
        never more than there are points to compute).
        Ignored for ``"serial"`` and for a remote scheduler.
    cache : PointCache, optional
        Points found there are not recomputed (``cached=True``); every point computed
        successfully is stored as soon as it finishes, so a sweep killed half-way resumes
        without recomputing them. Failed points are not stored.
    progress : bool, optional
        Show a progress bar on stderr (default True); never shown when stderr is not a
        terminal.
    desc : str, optional
        Label of the progress bar.
    preload : sequence of str, optional
        Extra modules the forkserver imports before it forks the workers (``"process"``
        only), e.g. one that warms compiled kernels so that every worker inherits them.
    dask_timeout : float, optional
        Bound (s) on connecting to a Dask scheduler, its handshake and a reconnection after
        it is lost (default :data:`~pmsmlab.analysis.dask_backend.DASK_TIMEOUT`, or the value set
        by :func:`~pmsmlab.analysis.dask_backend.dask_timeout`).

    Returns
    -------
    list of PointOutcome
        One per point, in the order of ``points``.

    Raises
    ------
    ParameterError
        If ``executor`` or ``workers`` is invalid, a point is not a JSON-able dict, or (for
        ``"process"``) ``fn`` cannot be pickled.
    PmsmlabError
        If the Dask scheduler cannot be reached or does not answer as one within
        ``dask_timeout``.
    KeyboardInterrupt
        On Ctrl-C; points finished until then are in the cache.
    """
    executor = _check_executor(executor)
    n_workers = _check_workers(workers)
    if not callable(fn):
        raise ParameterError("fn", f"must be callable, got {fn!r}")
    sent: list[dict[str, Any]] = []
    for i, point in enumerate(points):
        if not isinstance(point, dict):
            raise ParameterError(f"points[{i}]", f"must be a dict, got {type(point).__name__}")
        try:
            sent.append(to_jsonable(point))
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"points[{i}]", f"is not JSON-able: {exc}") from exc

    outcomes: list[PointOutcome | None] = [None] * len(sent)
    todo: list[int] = []
    for i, point in enumerate(sent):
        hit = cache.get(point) if cache is not None else None
        if hit is None:
            todo.append(i)
        else:
            outcomes[i] = PointOutcome(points[i], hit, None, cached=True)

    bar = _Progress(len(sent), len(sent) - len(todo), progress, desc)

    def finish(i: int, result: dict[str, Any] | None, error: str | None) -> None:
        if error is None and result is not None and cache is not None:
            cache.put(sent[i], result)
        outcomes[i] = PointOutcome(points[i], result, error, cached=False)
        bar.step(failed=error is not None)

    try:
        if todo:
            if executor == "serial":
                for i in todo:
                    finish(i, *_call_point(fn, sent[i]))
            elif executor == "process":
                _run_process_pool(fn, sent, todo, min(n_workers, len(todo)), finish, preload)
            else:
                from pmsmlab.analysis.dask_backend import _run_dask

                _run_dask(fn, sent, todo, executor, min(n_workers, len(todo)), finish, dask_timeout)
    finally:
        bar.close()
    return [outcome for outcome in outcomes if outcome is not None]


#: The module a simulation's forkserver imports first: it warms the compiled kernels once,
#: and every worker inherits them (:mod:`pmsmlab.analysis.warm`).
WARM_MODULE = "pmsmlab.analysis.warm"


def run_simulation_points(
    fn: PointFn,
    points: Sequence[dict[str, Any]],
    *,
    cache_dir: str | os.PathLike[str] | None,
    executor: str = "process",
    workers: int | None = None,
    progress: bool = True,
    desc: str = "sweep",
) -> list[PointOutcome]:
    """:func:`run_points` as every simulation study calls it: the point cache in
    ``cache_dir``, versioned by :func:`~pmsmlab.analysis.cache.code_version` (results of
    other code are never served), and the workers forked with the kernels warmed.

    Parameters
    ----------
    fn : callable
        Top-level point function (see :func:`run_points`).
    points : sequence of dict
        JSON-able points, the cache keys.
    cache_dir : path or None
        The point cache's directory; None: no cache.
    executor, workers, progress, desc
        As for :func:`run_points`.

    Returns
    -------
    list of PointOutcome
        One per point, in the order of ``points``.
    """
    cache = PointCache(cache_dir, version=code_version()) if cache_dir else None
    return run_points(
        fn,
        points,
        executor=executor,
        workers=workers,
        cache=cache,
        progress=progress,
        desc=desc,
        preload=(WARM_MODULE,),
    )


def _process_context(fn: PointFn, extra: Sequence[str] = ()) -> multiprocessing.context.BaseContext:
    ctx = multiprocessing.get_context(START_METHOD)
    if START_METHOD == "forkserver":
        module = getattr(fn, "__module__", None)
        preload = list(_PRELOAD)
        for name in (module, *extra):
            if name and name not in preload:
                preload.append(name)
        # Takes effect only when the server starts (the first pool of this process).
        ctx.set_forkserver_preload(preload)
    return ctx


def _run_process_pool(
    fn: PointFn,
    sent: list[dict[str, Any]],
    todo: list[int],
    n_workers: int,
    finish: Finish,
    preload: Sequence[str] = (),
) -> None:
    try:
        pickle.dumps(fn)
    except Exception as exc:  # whatever the reason, the remedy is the same
        raise ParameterError(
            "fn",
            f"cannot be sent to worker processes ({format_error(exc)}); define it at the "
            "top level of an importable module",
        ) from exc
    pending: dict[Future[tuple[dict[str, Any] | None, str | None]], int] = {}
    with process_pool(n_workers, _process_context(fn, preload), _ignore_sigint) as pool:
        for i in todo:
            pending[pool.submit(_call_point, fn, sent[i])] = i
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                i = pending.pop(future)
                try:
                    result, error = future.result()
                except Exception as exc:  # e.g. BrokenProcessPool
                    result, error = None, format_error(exc)
                finish(i, result, error)
