"""The ``pmsmlab`` command: a thin layer over the Python API.

Exit status: 0 success (``pmsmlab`` alone prints the help); 2 user error or unusable output
folder (one line on stderr), or an exception raised in the user's own code (its line, then
the user's frames); 3 a simulation diverged or tripped, or sweep points failed (what was
computed is written); 130 interrupted (Ctrl-C; finished sweep points are cached); 1 an
internal error (a bug: one line, the traceback with ``PMSMLAB_DEBUG=1``). Errors and
warnings go to stderr.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from pmsmlab.cli.common import EXIT_BUG, EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_OK, EXIT_USER
from pmsmlab.cli.parser import build_parser, command_of
from pmsmlab.errors import PmsmlabError, PmsmlabWarning, SimulationDiverged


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
    if getattr(args, "python_loop", False):  # read by simulate(engine="auto"), workers too
        from pmsmlab.engine.loop import ENGINE_ENV

        os.environ[ENGINE_ENV] = "python"
    timeout = getattr(args, "dask_timeout", None)
    if timeout is None:
        return int(args.func(args))
    from pmsmlab.analysis.dask_backend import dask_timeout
    from pmsmlab.params.validation import positive  # not on the --help path

    positive("--dask-timeout", timeout)
    with dask_timeout(timeout):
        return int(args.func(args))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(only=command_of(argv))
    if not argv:
        parser.print_help()
        return EXIT_OK
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.simplefilter("default", PmsmlabWarning)  # shown as lines, never raised
        warnings.showwarning = _show_warning
        return _run(args)


def _interrupted(args: argparse.Namespace) -> int:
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


def _say_error(lines: list[str]) -> None:
    print(f"pmsmlab: error: {lines[0]}", *lines[1:], sep="\n", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    try:
        return _dispatch(args)
    except (Exception, KeyboardInterrupt) as exc:
        return _failed(args, exc)


def _failed(args: argparse.Namespace, exc: BaseException) -> int:
    """The exit status of a failed command, its one line said (the user-code reports are
    imported here, off the path of ``--help`` and of a run that succeeds)."""
    from pmsmlab.user_code import location, one_line, report

    if isinstance(exc, SimulationDiverged):
        print(f"pmsmlab: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    if isinstance(exc, PmsmlabError):
        _say_error(report(exc) or [str(exc)])
        return EXIT_USER
    if isinstance(exc, KeyboardInterrupt):
        return _interrupted(args)
    if isinstance(exc, OSError):  # one line, where it happened if it was in the user's code
        where = location(exc)
        print(f"pmsmlab: error: cannot write or read {_one_line(exc)}{where}", file=sys.stderr)
        return EXIT_USER
    if isinstance(exc, MemoryError):
        print(f"pmsmlab: error: out of memory ({_one_line(exc)}); shorten the run", file=sys.stderr)
        return EXIT_USER
    # the user's code, or a bug: one line, the traceback on request
    if (lines := report(exc)) is not None:
        _say_error(lines)
        return EXIT_USER
    if os.environ.get("PMSMLAB_DEBUG"):
        raise exc
    print(
        f"pmsmlab: internal error: {one_line(exc)} (a bug; PMSMLAB_DEBUG=1 shows the traceback)",
        file=sys.stderr,
    )
    return EXIT_BUG


if __name__ == "__main__":
    sys.exit(main())
