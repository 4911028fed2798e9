"""Say so when numba compiles: the first run after an install (or after the sources change)
compiles the simulator, which takes tens of seconds; later runs load it from numba's cache.

:func:`watch` installs a listener on numba's ``numba:compile`` event, which numba raises only
when it really compiles (a function loaded from the cache raises none): at the first one
a line ``pmsmlab: compiling the simulator (first run only, about N s) ...`` goes to stderr,
then progress every ten seconds while it lasts (in place, each second, on a terminal), and
:func:`finish` says how long it took. ``N`` is the time measured for the command on the
reference machine (2 cores; ``benchmarks/bench_cold_start.py``), kept in :data:`ESTIMATE_S`.

Worker processes that compile say so too: :func:`watch` sets ``PMSMLAB_COMPILE_NOTICE`` and
the worker-warming module calls :func:`watch_if_asked`.

numba itself is imported inside the functions that install and remove the listener: the
command line imports this module before it knows whether the command will run numba, and
``pmsmlab --help`` must not pay numba's import.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from typing import Any, TextIO

#: The environment variable that asks child processes to say when they compile.
ENV = "PMSMLAB_COMPILE_NOTICE"
#: Seconds between progress lines while compiling (on a terminal: one line, updated each
#: second).
EVERY_S = 10.0
#: Cold-cache compile time of each command on the reference machine, s (the first
#: ``pmsmlab simulate --controller pi-1`` and the others; re-measured by
#: ``benchmarks/bench_cold_start.py``). A command not listed uses ``simulate``'s.
ESTIMATE_S = {"simulate": 15, "compare": 30, "reproduce": 50}

_STATE: dict[str, Any] = {"listener": None}


class _Notice:
    """The numba listener: the first line, the progress, the total (module docstring)."""

    def __init__(self, estimate: float, stream: TextIO) -> None:
        self.estimate, self.stream = estimate, stream
        self.depth = 0
        self.count = 0
        self.started: float | None = None
        self.busy = 0.0  # seconds spent compiling, closed stretches
        self.since = 0.0  # start of the open stretch
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.lock = threading.Lock()
        self.stop = threading.Event()

    def seconds(self) -> float:
        with self.lock:
            return self.busy + (time.perf_counter() - self.since if self.depth else 0.0)

    def on_start(self, event: Any) -> None:
        with self.lock:
            if self.depth == 0:
                self.since = time.perf_counter()
            self.depth += 1
            self.count += 1
            first = self.started is None
            if first:
                self.started = self.since
        if first:
            self._say(
                f"compiling the simulator (first run only, about {self.estimate:.0f} s; "
                "later runs load it from the cache)",
                end="\n",
            )
            threading.Thread(target=self._tick, daemon=True).start()

    def on_end(self, event: Any) -> None:
        with self.lock:
            self.depth -= 1
            if self.depth == 0:
                self.busy += time.perf_counter() - self.since

    def _tick(self) -> None:
        while not self.stop.wait(1.0 if self.tty else EVERY_S):
            if self.depth:
                self._say(f"still compiling: {self.seconds():.0f} s, {self.count} functions")

    def _say(self, text: str, end: str | None = None) -> None:
        line = f"pmsmlab: {text}"
        if self.tty and end is None:
            self.stream.write("\r" + line + "\033[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self) -> None:
        self.stop.set()
        if self.started is not None:
            if self.tty:
                self.stream.write("\r\033[K")
            self._say(
                f"compiled {self.count} functions in {self.seconds():.0f} s "
                "(cached for the next runs)",
                end="\n",
            )


def watch(command: str = "simulate", stream: TextIO | None = None) -> None:
    """Say on ``stream`` when numba compiles, from now on in this process (and in the
    worker processes started from it); once per process.

    Parameters
    ----------
    command : str
        The command running (for the estimate, :data:`ESTIMATE_S`).
    stream : file, optional
        Where to say it [stderr].
    """
    if _STATE["listener"] is not None:
        return
    estimate = ESTIMATE_S.get(command.split()[0], ESTIMATE_S["simulate"])
    _install(estimate, stream or sys.stderr)
    os.environ[ENV] = str(estimate)


def watch_if_asked() -> None:
    """:func:`watch` in a worker process whose parent asked for it (:data:`ENV`)."""
    value = os.environ.get(ENV)
    if value and _STATE["listener"] is None:
        _install(float(value), sys.stderr)


def _install(estimate: float, stream: TextIO) -> None:
    from numba.core import event  # numba is imported by the run that follows anyway

    cls = type("NumbaNotice", (_Notice, event.Listener), {})  # numba checks the base class
    notice = cls(estimate, stream)
    event.register("numba:compile", notice)
    _STATE["listener"] = notice


def finish() -> None:
    """Stop the progress lines and, if numba compiled, say how long it took."""
    notice = _STATE["listener"]
    if notice is None:
        return
    from numba.core import event

    event.unregister("numba:compile", notice)
    notice.close()
    _STATE["listener"] = None
    os.environ.pop(ENV, None)
