"""A run's loop called over chunks of periods: the progress bar and Ctrl-C.

:func:`chunk_runner` wraps the loop of one run (:mod:`pmsmlab.engine.loop`) as
``run(k_from, k_to)``; :func:`run_in_chunks` calls it over the run's periods in chunks of
:data:`CHUNK`, with a progress bar on long runs on a terminal, and stops at the first stop
status. Ctrl-C inside a chunk raises :class:`ChunkInterruptedError` with the periods completed.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from tqdm import tqdm

from pmsmlab.control.base import CompiledStep
from pmsmlab.plant import kernel

#: Periods between progress updates (a few ms of simulation; the bar shows on long runs only).
CHUNK = 4096
#: Runs of at least this many periods show a progress bar on a terminal (about a second).
PROGRESS_PERIODS = 200_000


def progress_bar(n: int, progress: bool | None):
    """A tqdm bar on stderr for a long run on a terminal (None: no bar).

    Parameters
    ----------
    n : int
        The run's periods (a bar from :data:`PROGRESS_PERIODS` on).
    progress : bool, optional
        False: no bar; otherwise a bar when stderr is a terminal.
    """
    isatty = getattr(sys.stderr, "isatty", None)
    if progress is False or n < PROGRESS_PERIODS or not (callable(isatty) and isatty()):
        return None

    return tqdm(
        total=n,
        desc="simulate",
        unit="period",
        unit_scale=True,
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=0.5,
    )


class ChunkInterruptedError(Exception):
    """Ctrl-C inside a loop, with the number of periods completed."""

    def __init__(self, done: int) -> None:
        super().__init__(done)
        self.done = done


def chunk_runner(loop, controller, compiled: CompiledStep | None, args: tuple):
    """``run(k_from, k_to) -> (k, status)``: the loop over one chunk of periods; a compiled
    step's last flags go to ``controller.flags`` and its ``finish`` is called; Ctrl-C raises
    :class:`ChunkInterruptedError` with the periods completed.

    Parameters
    ----------
    loop : callable
        The run's loop (:func:`pmsmlab.engine.loop.compiled_loop` or
        :func:`~pmsmlab.engine.loop.interpreted_loop`).
    controller : Controller
        The run's controller.
    compiled : CompiledStep, optional
        The compiled step the loop runs (None: the interpreted loop).
    args : tuple
        The loop's arguments after ``k_from, k_to``, up to ``done``
        (:func:`pmsmlab.engine.loop.run_periods`), ``k0`` first.
    """
    k0, *rest = args
    done: Any = np.zeros(2, dtype=np.int64) if compiled else [0, 0]

    def run(k_from: int, k_to: int) -> tuple[int, int]:
        done[0] = k_from
        try:
            k, status = loop(k_from, k_to, k0, *rest, done)
            # calls inside the try: a Ctrl-C that came during the compiled call (seen when
            # it returns, at the next call) is caught here, with ``done`` complete
            k, status = int(k), int(status)
            if compiled:
                controller.flags = int(done[1])
        except KeyboardInterrupt:
            if compiled:
                controller.flags = int(done[1]) if done[0] > k_from else 0
            raise ChunkInterruptedError(int(done[0])) from None
        finally:
            if compiled and compiled.finish is not None:
                compiled.finish()
        return k, status

    return run


def run_in_chunks(run, n: int, progress: bool | None) -> tuple[int, int]:
    """``run`` over ``n`` periods in chunks of :data:`CHUNK` (a progress bar on long runs);
    returns the last period run and its status (a stop status ends it early).

    Parameters
    ----------
    run : callable
        ``run(k_from, k_to) -> (k, status)`` (:func:`chunk_runner`).
    n : int
        The run's periods.
    progress : bool, optional
        As for :func:`progress_bar`.
    """
    bar = progress_bar(n, progress)
    k, status = 0, 0
    try:
        for k_from in range(0, n, CHUNK):
            k, status = run(k_from, min(n, k_from + CHUNK))
            if status > kernel.OVERMODULATION:
                break
            if bar is not None:
                bar.update(min(n, k_from + CHUNK) - k_from)
    finally:
        if bar is not None:
            bar.close()
    return k, status
