"""What the ``pmsmlab`` commands share: exit statuses, parameters from the common options,
the recorded run settings, the claim on the output folder, and a study command's run,
files and summary with the command line that repeats it."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from pmsmlab.errors import PmsmlabError

#: Exit statuses (documented in the README and docs/errors.md).
EXIT_OK, EXIT_BUG, EXIT_USER, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


#: Options that change how a run is executed or shown, not what it computes (--single-file
#: only embeds the same figures in report.html).
_NOT_SETTINGS = (
    "func",
    "command_parser",
    "out",
    "force",
    "quiet",
    "workers",
    "serial",
    "dask",
    "dask_timeout",
    "no_cache",
    "single_file",
    "python_loop",
)


def run_settings(args: argparse.Namespace) -> dict:
    """The options that decide what a command writes (recorded in the folder's manifest).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    return {k: v for k, v in sorted(vars(args).items()) if k not in _NOT_SETTINGS}


@contextlib.contextmanager
def claimed(args: argparse.Namespace, subdirs: Sequence[str] = ()) -> Iterator:
    """The output folder claimed for the run that starts now; numba's compiling is said
    (:mod:`pmsmlab.compiling`) while it runs.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``command``, ``force``).
    subdirs : sequence of str
        Sub-folders the run writes (:func:`pmsmlab.outdir.claim`).
    """
    from pmsmlab import compiling
    from pmsmlab.outdir import claim

    with claim(args.out, args.command, run_settings(args), force=args.force, subdirs=subdirs) as od:
        compiling.watch(args.command)
        try:
            yield od
        finally:
            compiling.finish()


def note(line: str) -> None:
    """Say ``line`` on stderr, ``pmsmlab: ...``.

    Parameters
    ----------
    line : str
        One line.
    """
    print(f"pmsmlab: {line}", file=sys.stderr)


def executor_of(args: argparse.Namespace) -> str:
    """Where a command's points run: ``serial``, a Dask address or ``process``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``serial``, ``dask``).
    """
    return "serial" if args.serial else (args.dask or "process")


def check_executor(executor: str) -> None:
    """Refuse a Dask scheduler that does not answer, before any point is computed; the
    local executors (``serial``, ``process``, ``local``) need no check.

    Parameters
    ----------
    executor : str
        What :func:`executor_of` (or a study's own rule) gave.
    """
    if executor not in ("serial", "process", "local"):
        from pmsmlab.analysis.dask_backend import check_dask_scheduler

        check_dask_scheduler(executor)


def point_run_options(args: argparse.Namespace, executor: str) -> dict:
    """How a command's points run: the ``executor``, ``workers``, ``cache_dir`` and
    ``progress`` arguments of the point-running studies (the point cache is ``--out/.cache``
    unless ``--no-cache``; no progress bar with ``--quiet``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``workers``, ``no_cache``, ``out``, ``quiet``).
    executor : str
        The checked executor (:func:`executor_of`).
    """
    return {
        "executor": executor,
        "workers": args.workers,
        "cache_dir": None if args.no_cache else Path(args.out) / ".cache",
        "progress": not args.quiet,
    }


def float_list(text: str | None, field: str) -> tuple[float, ...]:
    """``"1,2.5"`` -> ``(1.0, 2.5)``.

    Parameters
    ----------
    text : str or None
        Comma-separated numbers.
    field : str
        The option, for the error message.
    """
    if not text:
        return ()
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise PmsmlabError(f"{field}: expected comma-separated numbers, got {text!r}") from None


def csv_list(text: str) -> tuple[str, ...]:
    """``"pi-1, MPC-1"`` -> ``("pi-1", "mpc-1")``.

    Parameters
    ----------
    text : str
        Comma-separated names.
    """
    return tuple(t.strip().lower() for t in text.split(",") if t.strip())


def plant_from_args(args: argparse.Namespace):
    """Motor, inverter and simulation parameters from the common options.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    from pmsmlab.cli.motors import motor_from_args
    from pmsmlab.params import InverterParams, SimulationParams, load_toml

    inverter = (
        load_toml(args.inverter, InverterParams, "inverter") if args.inverter else InverterParams()
    )
    changes: dict = {}
    if args.v_dc is not None:
        changes["V_dc"] = args.v_dc
    for name in ("k_u", "delay", "dead_time", "V_0", "r_on"):
        if getattr(args, name, None) is not None:
            changes[name] = getattr(args, name)
    if changes:
        inverter = dataclasses.replace(inverter, **changes)
    motor = motor_from_args(args.motor, inverter)
    sim_changes = {"modulation": args.modulation}
    if getattr(args, "i_trip", None) is not None:
        sim_changes["i_trip"] = args.i_trip
    if getattr(args, "integrator", None) is not None:
        sim_changes["integrator"] = args.integrator
    return motor, inverter, SimulationParams(**sim_changes)


def mechanics_from_args(args: argparse.Namespace):
    """The shaft of ``--mechanics FILE``, or None (rigid).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (``mechanics``: a TOML path with a ``[mechanics]`` table, or None).
    """
    from pmsmlab.params import MechanicsParams, load_toml

    path = getattr(args, "mechanics", None)
    return load_toml(path, MechanicsParams, "mechanics") if path else None


def sensors_from_args(args: argparse.Namespace):
    """Sensor parameters from ``--sensors FILE`` and the sensor options (which override the
    file's values).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of a command that has the sensor options.
    """
    from pmsmlab.params import SensorParams, load_toml

    sensors = (
        load_toml(args.sensors, SensorParams, "sensors")
        if getattr(args, "sensors", None)
        else SensorParams()
    )
    names = ("N_lines", "tau_w", "adc_bits", "I_range", "sigma_i", "seed")
    changes = {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
    return dataclasses.replace(sensors, **changes) if changes else sensors


def observer_from_args(args: argparse.Namespace):
    """The :class:`~pmsmlab.observers.config.ObserverConfig` of ``--observer`` (a kind, or
    a TOML file's ``[observer]`` table), or None.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of a command that has ``--observer``.
    """
    value = getattr(args, "observer", None)
    if value is None:
        return None
    from pmsmlab.observers.config import KINDS, ObserverConfig, observer_from_mapping

    if value.endswith(".toml"):
        import tomllib

        from pmsmlab.errors import ParameterError

        try:
            with open(value, "rb") as f:
                data = tomllib.load(f)
        except OSError as exc:
            raise ParameterError("--observer", f"cannot read {value}: {exc.strerror}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError("--observer", f"{value} is not TOML: {exc}") from None
        if "observer" not in data:
            raise ParameterError("--observer", f"{value} has no [observer] table")
        return observer_from_mapping(data["observer"])
    if value not in KINDS or value == "encoder":
        from pmsmlab.cli.options import OBSERVERS
        from pmsmlab.errors import ParameterError

        raise ParameterError(
            "--observer",
            f"unknown observer {value!r} (one of {', '.join(OBSERVERS)}, or a .toml file)",
        )
    return ObserverConfig(value)


def controller_options(args: argparse.Namespace, names: Sequence[str]) -> dict:
    """The controller settings given on the command line or in --controller-file (None =
    default), checked once for the controllers ``names``
    (:func:`pmsmlab.cli.controller_options.options_from_args`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    names : sequence of str
        The command's controllers.
    """
    from pmsmlab.cli.controller_options import options_from_args

    return options_from_args(args, list(names))


def command_line(command: str, options: Iterable[tuple[str, Any]], out: str) -> str:
    """The command that repeats a study (its settings, not how it was executed):
    ``pmsmlab COMMAND``, each option with a value (None and False left out, True the flag
    alone, a float as ``%g``), then ``--out``.

    Parameters
    ----------
    command : str
        The command's name (``"envelope"``).
    options : iterable of (str, object)
        Each option's flag and value, in the order written.
    out : str
        The output folder.
    """
    parts = [f"pmsmlab {command}"]
    for option, value in options:
        if value is None or value is False:
            continue
        if value is True:
            parts.append(option)
        else:
            parts.append(f"{option} {value:g}" if isinstance(value, float) else f"{option} {value}")
    return " ".join(parts + [f"--out {out}"])


def study_command(
    args: argparse.Namespace,
    run: Callable[[], Any],
    report: Callable[[Any], tuple[Any, Any]],
    summary: Callable[[Any, Any, Path], str],
    failure: Callable[[dict], str] | None = None,
) -> int:
    """A study command after its checks: claim ``--out``, run the study, write its files
    (and the report with ``--report``), print its summary, and each failed point on stderr.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``force``, ``report``).
    run : callable
        ``run() -> result``: the study.
    report : callable
        ``report(result) -> (study, claims)``.
    summary : callable
        ``summary(result, claims, out) -> str``: the terminal summary.
    failure : callable, optional
        ``failure(point) -> str``, the line of a failed point of ``result.meta
        ["failed_points"]``; None: the study has no failed points.

    Returns
    -------
    int
        :data:`EXIT_DIVERGED` if a point failed, else :data:`EXIT_OK`.
    """
    from pmsmlab.report.writer import write_study

    out = Path(args.out)
    with claimed(args) as od:
        result = run()
        study, claims = report(result)
        paths = write_study(study, out, report=args.report)
        failed = [] if failure is None else [failure(f) for f in result.meta["failed_points"]]
        if failed:
            od.status = "points failed"
    print(summary(result, claims, out))
    if args.report:
        print(f"report: {paths[-2]}")
    for line in failed:
        print(f"pmsmlab: failed: {line}", file=sys.stderr)
    return EXIT_DIVERGED if failed else EXIT_OK
