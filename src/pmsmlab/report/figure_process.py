"""The time-domain figure (:func:`~pmsmlab.report.figures.plot_tracking`) drawn in a child
process started before the simulation: the child imports matplotlib while the parent
imports numba and simulates (two cores: the figure costs little more wall time than its
drawing), then receives the runs through a pipe and writes the PNG atomically.

Protocol: the child (:func:`main`) reads one pickled job,
``{"results", "path_stem", "events", "title"}``, from its standard input and writes one JSON
line on its standard output: ``{"paths": [...], "warnings": [...]}``, or ``{"error": TEXT}``,
with ``errno``, ``strerror`` and ``filename`` for an OSError. Standard input closed without
a job: the parent needs no figure; the child exits at once.
"""

from __future__ import annotations

import json
import pickle
import signal
import subprocess
import sys
import threading
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pmsmlab.errors import PmsmlabError

#: Wait for the figure at least this long (s) once the runs are sent ...
WAIT_S = 60.0
#: ... plus this long per million plotted samples (s).
WAIT_S_PER_MSAMPLE = 30.0
#: Wait this long (s) for a child sent SIGTERM to exit (then SIGKILL), and for the thread
#: that writes the job.
CLOSE_WAIT_S = 5.0


class FigureProcessError(PmsmlabError):
    """The child process did not draw the figure: it exited, crashed or did not answer in
    time. Its message names the figure and the reason in one line."""


class FigureProcess:
    """A child process that draws one :func:`~pmsmlab.report.figures.plot_tracking` figure.

    Use :meth:`start` (before numba is imported, so that the child's matplotlib import
    overlaps it), :meth:`send` the runs as soon as they exist, write the other files, then
    :meth:`wait` for the paths; :meth:`close` (or the ``with`` block) ends a child that was
    sent nothing.

    Parameters
    ----------
    proc : subprocess.Popen
        The child, its standard streams piped.
    """

    def __init__(self, proc: subprocess.Popen) -> None:
        self._proc = proc
        self._writer: threading.Thread | None = None
        self._stem = ""
        self._wait_s = WAIT_S

    @classmethod
    def start(cls, argv: Sequence[str] | None = None) -> FigureProcess | None:
        """Start the child; None if it cannot be started (then draw in this process).

        Parameters
        ----------
        argv : sequence of str, optional
            The child's command (default: this interpreter running :func:`main` of this
            pmsmlab).
        """
        root = str(Path(__file__).resolve().parents[2])  # this pmsmlab, whatever the path
        boot = f"import sys; r = {root!r}; r in sys.path or sys.path.insert(0, r); "
        boot += "from pmsmlab.report.figure_process import main; sys.exit(main())"
        cmd = list(argv or [sys.executable, "-c", boot])
        try:
            proc = subprocess.Popen(
                cmd,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
            )
        except OSError:
            return None
        return cls(proc)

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
        pipe, self._proc.stdin = self._proc.stdin, None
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
            million samples sent); then the child is killed.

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
        try:
            out, err = self._proc.communicate(timeout=wait_s)
        except subprocess.TimeoutExpired:
            self._end()
            raise self._failed(f"the figure process did not answer in {wait_s:g} s") from None
        finally:
            if self._writer is not None:
                self._writer.join(timeout=CLOSE_WAIT_S)
        reply = _reply(out)
        if reply is None:
            last = err.decode(errors="replace").strip().splitlines()[-1:] or [""]
            why = f": {last[0]}" if last[0] else ""
            raise self._failed(
                f"the figure process exited with status {self._proc.returncode}{why}"
            )
        for text in reply.get("warnings", []):
            warnings.warn(f"figure: {text}", UserWarning, stacklevel=2)
        if "error" in reply:
            if reply.get("strerror"):
                raise OSError(reply["errno"], reply["strerror"], reply["filename"])
            raise self._failed(reply["error"])
        return [Path(p) for p in reply["paths"]]

    def _failed(self, why: str) -> FigureProcessError:
        return FigureProcessError(f"{self._stem or 'the figure'} was not drawn: {why}")

    def close(self) -> None:
        """End the child if it still runs (a job not waited for, or none sent)."""
        if self._proc.returncode is None:
            self._end()

    def _end(self) -> None:
        """Stop the child: SIGTERM (it removes its temporary file and exits), SIGKILL after
        :data:`CLOSE_WAIT_S`; then remove a temporary PNG a killed child left."""
        if self._proc.poll() is None:
            self._proc.terminate()
        try:
            self._proc.communicate(timeout=CLOSE_WAIT_S)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.communicate()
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


def main() -> int:
    """The child: import matplotlib, read the job, draw, answer (module docstring).
    SIGTERM exits through Python, so that a half-written PNG's temporary file is removed."""
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    import matplotlib.backends.backend_agg  # noqa: F401  (the slow part, before the job)
    import matplotlib.figure  # noqa: F401

    from pmsmlab.report.figures import plot_tracking

    try:
        job = pickle.load(sys.stdin.buffer)
    except EOFError:
        return 0
    reply: dict[str, Any]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            paths = plot_tracking(
                job["results"], job["path_stem"], events=job["events"], title=job["title"]
            )
            reply = {"paths": [str(p) for p in paths]}
        except OSError as exc:
            reply = {"error": str(exc), "errno": exc.errno, "strerror": exc.strerror}
            reply["filename"] = None if exc.filename is None else str(exc.filename)
        except Exception as exc:
            reply = {"error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
    reply["warnings"] = [" ".join(str(w.message).split()) for w in caught]
    sys.stdout.write(json.dumps(reply) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
