"""The time-domain figure (:func:`~pmsmlab.report.figures.plot_tracking`) drawn in a child
process forked before the simulation: the child imports matplotlib while the parent imports
numba and simulates (with a second core free the figure costs little more wall time than
its drawing), then receives the runs through a pipe and writes the PNG atomically.

The fork happens before numpy, numba or any thread exists in the parent (``pmsmlab
simulate`` has imported only its command-line modules by then), so the child starts from a
single-threaded process and imports what it needs itself. Where ``os.fork`` does not exist
the figure is drawn in the parent (:meth:`FigureProcess.start` returns None).

Protocol: the parent writes one pickled job, ``{"results", "path_stem", "events",
"title"}``, to the child's job pipe; the child writes one JSON line to the reply pipe,
``{"paths": [...], "warnings": [...]}``, or ``{"error": TEXT}``, with ``errno``,
``strerror`` and ``filename`` for an OSError, and exits. A job pipe closed without a job:
the parent needs no figure; the child exits at once.
"""

from __future__ import annotations

import json
import os
import pickle
import select
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

from pmsmlab.errors import PmsmlabError

#: Wait for the figure at least this long (s) once the runs are sent ...
WAIT_S = 60.0
#: ... plus this long per million plotted samples (s).
WAIT_S_PER_MSAMPLE = 30.0
#: Wait this long (s) for a child sent SIGTERM to exit (then SIGKILL), and for the thread
#: that writes the job.
CLOSE_WAIT_S = 5.0
#: The exit status of a child whose own code failed outside the drawing.
EXIT_CHILD_FAILED = 70

#: What the child runs: ``target(job_pipe, reply_pipe)`` returns its exit status.
Target = Callable[[IO[bytes], IO[bytes]], int]


class FigureProcessError(PmsmlabError):
    """The child process did not draw the figure: it exited, crashed or did not answer in
    time. Its message names the figure and the reason in one line."""


class FigureProcess:
    """A forked child process that draws one :func:`~pmsmlab.report.figures.plot_tracking`
    figure.

    Use :meth:`start` (before numba is imported, so that the child's matplotlib import
    overlaps it), :meth:`send` the runs as soon as they exist, write the other files, then
    :meth:`wait` for the paths; :meth:`close` (or the ``with`` block) ends a child that was
    sent nothing or not waited for.

    Parameters
    ----------
    pid : int
        The child's process id.
    jobs, replies : file
        The parent's ends of the job pipe (written) and of the reply pipe (read).
    """

    def __init__(self, pid: int, jobs: IO[bytes], replies: IO[bytes]) -> None:
        self.pid = pid
        self.returncode: int | None = None
        self._jobs: IO[bytes] | None = jobs
        self._replies = replies
        self._writer: threading.Thread | None = None
        self._stem = ""
        self._wait_s = WAIT_S

    @classmethod
    def start(cls, target: Target | None = None) -> FigureProcess | None:
        """Fork the child; None where it cannot be forked (then draw in this process).

        Parameters
        ----------
        target : callable, optional
            What the child runs (default :func:`main`, which draws).
        """
        if not hasattr(os, "fork"):
            return None
        fds: list[int] = []
        try:
            job_r, job_w = os.pipe()
            fds += [job_r, job_w]
            reply_r, reply_w = os.pipe()
            fds += [reply_r, reply_w]
            for stream in (sys.stdout, sys.stderr):  # the child must not repeat them
                stream.flush()
            pid = os.fork()
        except OSError:
            for fd in fds:
                os.close(fd)
            return None
        if pid == 0:  # the child: never returns
            code = EXIT_CHILD_FAILED
            try:
                os.close(job_w)
                os.close(reply_r)
                with open(job_r, "rb") as jobs, open(reply_w, "wb") as replies:
                    code = (target or main)(jobs, replies)
            finally:
                os._exit(code)
        os.close(job_r)
        os.close(reply_w)
        return cls(pid, open(job_w, "wb"), open(reply_r, "rb"))

    def send(
        self,
        results: Sequence[Any],
        path_stem: str | Path,
        events: Sequence[float] = (),
        title: str | None = None,
    ) -> None:
        """Send the figure's job (the arguments of
        :func:`~pmsmlab.report.figures.plot_tracking`); returns at once, the pipe is
        written by a thread.

        Parameters
        ----------
        results : sequence of SimulationResult
            The runs.
        path_stem : str or Path
            Output path without suffix (``.png`` is written).
        events : sequence of float
            Times (s) to mark.
        title : str, optional
            The figure's title.
        """
        job = {
            "results": list(results),
            "path_stem": str(path_stem),
            "events": [float(t) for t in events],
            "title": title,
        }
        data = pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL)
        samples = sum(r.t.size + r.t_fine.size for r in results)
        self._wait_s = WAIT_S + WAIT_S_PER_MSAMPLE * samples / 1e6
        self._stem = f"{path_stem}.png"
        pipe, self._jobs = self._jobs, None
        assert pipe is not None

        def write() -> None:
            try:
                with pipe:
                    pipe.write(data)
            except OSError:  # the child is gone: wait() says why
                pass

        self._writer = threading.Thread(target=write, daemon=True)
        self._writer.start()

    def wait(self, timeout: float | None = None) -> list[Path]:
        """The paths the child wrote, once it is done.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait (default: :data:`WAIT_S` plus :data:`WAIT_S_PER_MSAMPLE` per
            million samples sent); then the child is stopped.

        Returns
        -------
        list of Path

        Raises
        ------
        OSError
            The child could not write the file (as if it were written here).
        FigureProcessError
            The child failed, exited without an answer, or did not answer in time.
        """
        wait_s = self._wait_s if timeout is None else timeout
        out = self._read(time.monotonic() + wait_s)
        if out is None:
            self._end()
            raise self._failed(f"the figure process did not answer in {wait_s:g} s")
        self._replies.close()
        self._reap(CLOSE_WAIT_S)
        if self._writer is not None:
            self._writer.join(timeout=CLOSE_WAIT_S)
        reply = _reply(out)
        if reply is None:
            raise self._failed(f"the figure process exited with status {self.returncode}")
        for text in reply.get("warnings", []):
            warnings.warn(f"figure: {text}", UserWarning, stacklevel=2)
        if "error" in reply:
            if reply.get("strerror"):
                raise OSError(reply["errno"], reply["strerror"], reply["filename"])
            raise self._failed(reply["error"])
        return [Path(p) for p in reply["paths"]]

    def _read(self, deadline: float) -> bytes | None:
        """Everything the child writes to the reply pipe until it closes it; None if that
        does not happen before ``deadline`` (``time.monotonic``)."""
        chunks: list[bytes] = []
        fd = self._replies.fileno()
        while (left := deadline - time.monotonic()) > 0:
            if not select.select([fd], [], [], left)[0]:
                return None
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)
        return None

    def _reap(self, wait_s: float) -> bool:
        """Collect the child's exit status within ``wait_s``; False if it still runs."""
        deadline = time.monotonic() + wait_s
        while self.returncode is None:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
            elif time.monotonic() > deadline:
                return False
            else:
                time.sleep(0.005)
        return True

    def _failed(self, why: str) -> FigureProcessError:
        return FigureProcessError(f"{self._stem or 'the figure'} was not drawn: {why}")

    def close(self) -> None:
        """End the child if it still runs (a job not waited for, or none sent), close the
        pipes."""
        if self.returncode is None:
            self._end()
        self._close_pipes()

    def _close_pipes(self) -> None:
        for pipe in (self._jobs, self._replies):
            if pipe is not None:
                pipe.close()
        self._jobs = None

    def _end(self) -> None:
        """Stop the child: SIGTERM (it removes its temporary file and exits), SIGKILL after
        :data:`CLOSE_WAIT_S`; then remove a temporary PNG a killed child left."""
        if not self._reap(0.0):
            os.kill(self.pid, signal.SIGTERM)
            if not self._reap(CLOSE_WAIT_S):
                os.kill(self.pid, signal.SIGKILL)
                self._reap(CLOSE_WAIT_S)
        self._close_pipes()
        if self._stem:
            png = Path(self._stem)
            for tmp in png.parent.glob(f".{png.name}.*.tmp"):
                tmp.unlink(missing_ok=True)

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _reply(out: bytes) -> dict | None:
    """The child's JSON answer, None if it wrote none."""
    try:
        reply = json.loads(out.decode().strip().splitlines()[-1])
    except (ValueError, IndexError):
        return None
    return reply if isinstance(reply, dict) else None


def main(jobs: IO[bytes], replies: IO[bytes]) -> int:
    """The child: import matplotlib, read the job, draw, answer (module docstring).
    SIGTERM exits through Python, so that a half-written PNG's temporary file is removed;
    Ctrl-C is left to the parent, which ends the child.

    Parameters
    ----------
    jobs, replies : file
        The child's ends of the job pipe (read) and of the reply pipe (written).

    Returns
    -------
    int
        The exit status (0: answered, or sent no job).
    """
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        warnings.simplefilter("ignore", ResourceWarning)  # the parent's files, inherited
        reply = _draw(jobs)
    if reply is None:
        return 0
    reply["warnings"] = [" ".join(str(w.message).split()) for w in caught]
    replies.write((json.dumps(reply) + "\n").encode())
    return 0


def _draw(jobs: IO[bytes]) -> dict[str, Any] | None:
    """The child's reply to the job read from ``jobs``; None if it was sent none."""
    try:
        import matplotlib.backends.backend_agg  # noqa: F401  (the slow part, before the job)
        import matplotlib.figure  # noqa: F401

        # imported here, in the child: at module level it would bring numpy (and its
        # threads) into the parent before the fork
        from pmsmlab.report.figures import plot_tracking
    except ImportError as exc:
        return {"error": f"ImportError: {exc}"}
    try:
        job = pickle.load(jobs)
    except EOFError:
        return None
    try:
        paths = plot_tracking(
            job["results"], job["path_stem"], events=job["events"], title=job["title"]
        )
    except OSError as exc:
        filename = None if exc.filename is None else str(exc.filename)
        return {
            "error": str(exc),
            "errno": exc.errno,
            "strerror": exc.strerror,
            "filename": filename,
        }
    except Exception as exc:
        return {"error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
    return {"paths": [str(p) for p in paths]}
