"""Process pools whose every exit is bounded (used by :mod:`pmsmlab.analysis.executor` and
:mod:`pmsmlab.analysis.batch`).

On an exception (Ctrl-C included) the workers are terminated at once; on a normal exit
the pool is shut down and its workers get :data:`SHUTDOWN_TIMEOUT` to exit before they
are terminated, so no wait of a sweep or a batch is unbounded.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor

#: Seconds the workers of a pool whose work is done have to exit before they are
#: terminated (a healthy worker exits within milliseconds of its shutdown sentinel).
SHUTDOWN_TIMEOUT = 10.0


@contextlib.contextmanager
def process_pool(
    n_workers: int, ctx: multiprocessing.context.BaseContext, initializer: Callable | None = None
) -> Iterator[ProcessPoolExecutor]:
    """A :class:`~concurrent.futures.ProcessPoolExecutor` whose every exit is bounded.

    On an exception (Ctrl-C included) the workers are terminated at once
    (:func:`_terminate`); on a normal exit the pool is shut down and its workers are given
    :data:`SHUTDOWN_TIMEOUT` to exit, then terminated (:func:`_shutdown`).

    Parameters
    ----------
    n_workers : int
        Worker processes.
    ctx : multiprocessing.context.BaseContext
        Start-method context.
    initializer : callable, optional
        Run in each worker when it starts.
    """
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx, initializer=initializer)
    try:
        yield pool
    except BaseException:
        _terminate(pool, before)
        raise
    _shutdown(pool, before)


def _shutdown(pool: ProcessPoolExecutor, before: set[multiprocessing.process.BaseProcess]) -> None:
    """Shut down a pool whose work is done, waiting at most :data:`SHUTDOWN_TIMEOUT`.

    ``shutdown(wait=True)`` can wait forever on CPython (seen on 3.11.7, about 1 run in 40
    of ``tests/cli/test_faults.py``'s killed worker): a worker killed while it holds the call
    queue's read lock, at a moment when the pool's manager thread takes a result or a
    wakeup first and so does not notice the death, leaves the surviving workers blocked on
    that lock for ever, and the manager's shutdown joins them. Every result is in by now,
    so a worker still alive at the deadline is terminated, which also ends that join.
    """
    workers = [p for p in multiprocessing.active_children() if p not in before]
    pool.shutdown(wait=False)
    deadline = time.monotonic() + SHUTDOWN_TIMEOUT
    for process in workers:
        process.join(timeout=max(0.0, deadline - time.monotonic()))
    for process in workers:
        if process.is_alive():
            with contextlib.suppress(Exception):
                process.terminate()
                process.join(timeout=5)


def _terminate(pool: ProcessPoolExecutor, before: set[multiprocessing.process.BaseProcess]) -> None:
    """Stop a pool now: cancel what has not started and kill the running workers.

    ``shutdown(wait=False)`` alone would leave running points to finish (the interpreter
    joins the pool at exit), which makes Ctrl-C on a long sweep hang for a whole point.
    The workers are the child processes started since the pool was made (``before``: the
    children until then), found with the public :func:`multiprocessing.active_children`
    (the pool starts its workers as points are submitted, all before the first wait).
    """
    terminate_workers = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if callable(terminate_workers):
        terminate_workers()
        return
    workers = [p for p in multiprocessing.active_children() if p not in before]
    pool.shutdown(wait=False, cancel_futures=True)
    for process in workers:
        with contextlib.suppress(Exception):
            process.terminate()
    for process in workers:
        with contextlib.suppress(Exception):
            process.join(timeout=5)
