"""The ``pmsmlab`` command: a thin layer over the Python API.

Exit status: 0 success; 2 user error or unusable output folder (one line on stderr);
3 a simulation diverged or tripped, or sweep points failed (what was computed is written);
130 interrupted (Ctrl-C; finished sweep points are cached); 1 an internal error (a bug:
one line, the traceback with ``PMSMLAB_DEBUG=1``). Errors and warnings go to stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections.abc import Sequence

from pmsmlab.cli.common import EXIT_BUG, EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_USER
from pmsmlab.cli.parser import build_parser
from pmsmlab.errors import PmsmlabError, SimulationDiverged
from pmsmlab.params.validation import positive


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings as one line on stderr: ``pmsmlab: warning: ...``."""
    text = " ".join(str(message).split())
    if not issubclass(category, UserWarning) or category.__module__ != "pmsmlab.errors":
        text = f"{category.__name__}: {text}"
    print(f"pmsmlab: warning: {text}", file=sys.stderr)


def _one_line(exc: BaseException) -> str:
    """An OS-level failure (unwritable folder, full disk, ...) as one line."""
    if isinstance(exc, OSError) and exc.strerror:
        where = exc.filename if exc.filename is not None else ""
        return f"{where}: {exc.strerror}" if where else exc.strerror
    return " ".join(str(exc).split()) or type(exc).__name__


def _dispatch(args: argparse.Namespace) -> int:
    from pmsmlab.analysis.dask_backend import dask_timeout
    from pmsmlab.engine.loop import ENGINE_ENV

    if getattr(args, "python_loop", False):  # read by simulate(engine="auto"), workers too
        os.environ[ENGINE_ENV] = "python"
    timeout = getattr(args, "dask_timeout", None)
    if timeout is not None:
        positive("--dask-timeout", timeout)
    with dask_timeout(timeout) if timeout is not None else contextlib.nullcontext():
        return int(args.func(args))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    try:
        return _dispatch(args)
    except SimulationDiverged as exc:
        print(f"pmsmlab: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except PmsmlabError as exc:
        print(f"pmsmlab: error: {exc}", file=sys.stderr)
        return EXIT_USER
    except KeyboardInterrupt:
        resumable = args.command in (
            "stiffness",
            "bode",
            "reproduce",
            "robustness",
        ) and not getattr(args, "no_cache", True)
        print(
            "pmsmlab: interrupted"
            + (
                " (finished sweep points are cached; rerun the same command to resume)"
                if resumable
                else ""
            ),
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except OSError as exc:
        print(f"pmsmlab: error: cannot write or read {_one_line(exc)}", file=sys.stderr)
        return EXIT_USER
    except MemoryError as exc:
        print(f"pmsmlab: error: out of memory ({_one_line(exc)}); shorten the run", file=sys.stderr)
        return EXIT_USER
    except Exception as exc:  # a bug: one line, the traceback on request
        if os.environ.get("PMSMLAB_DEBUG"):
            raise
        from pmsmlab.analysis.executor import format_error

        print(
            f"pmsmlab: internal error: {format_error(exc)} (a bug; PMSMLAB_DEBUG=1 shows "
            "the traceback)",
            file=sys.stderr,
        )
        return EXIT_BUG


if __name__ == "__main__":
    sys.exit(main())
