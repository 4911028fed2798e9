"""The commands that run many operating points: ``stiffness``/``bode`` sweeps, ``reproduce``
and ``study switching-frequency``."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from pmsmlab.cli import experiment
from pmsmlab.cli.common import (
    EXIT_DIVERGED,
    EXIT_OK,
    EXIT_USER,
    check_executor,
    claimed,
    controller_options,
    csv_list,
    executor_of,
    float_list,
    mechanics_from_args,
    observer_from_args,
    plant_from_args,
    point_run_options,
    sensors_from_args,
    study_command,
)
from pmsmlab.cli.export import pil_names
from pmsmlab.errors import ParameterError, PmsmlabWarning
from pmsmlab.params.validation import positive
from pmsmlab.user_code import MARK


def _sweep_frequencies(args: argparse.Namespace) -> tuple[float, ...]:
    from pmsmlab.analysis.sweep_settings import log_frequencies

    fmax = 200.0 if args.fmax is None else args.fmax
    if args.points == 1 and args.fmax is not None and args.fmax != args.fmin:
        warnings.warn(
            f"--fmax {args.fmax:g} is not used with --points 1 (the one point is at "
            f"--fmin {args.fmin:g} Hz)",
            PmsmlabWarning,
            stacklevel=1,
        )
        fmax = max(fmax, args.fmin)
    return tuple(log_frequencies(args.fmin, fmax, args.points))


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab sweep`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep
    from pmsmlab.control.registry import parse_names
    from pmsmlab.engine.scenario_refs import sweep_operating_point
    from pmsmlab.report.sweeps import rows, write_sweep

    motor, inverter, _ = plant_from_args(args)
    controllers = parse_names(args.controllers, closed_loop_only=True)
    options = controller_options(args, controllers)
    settings = SweepSettings(
        kind=args.kind,
        frequencies=_sweep_frequencies(args),
        amplitude=args.amplitude,
        w_m=args.speed,
        T_L=args.load,
        modulation=args.modulation,
        window_periods=args.window_periods,
        settle_max=args.settle_max,
        **({"integrator": args.integrator} if args.integrator else {}),
    )
    traces = tuple(
        positive("--save-traces", f) for f in float_list(args.save_traces, "--save-traces")
    )
    executor = executor_of(args)
    plant_motor = experiment.plant_motor(args)
    scenario = experiment.sweep_scenario(args)
    if scenario is not None:  # refuse a scenario without an end point before the folder
        sweep_operating_point(scenario)
    mechanics, sensors = mechanics_from_args(args), sensors_from_args(args)
    out = Path(args.out)
    with claimed(args) as od:
        result = run_sweep(
            settings,
            pil_names(controllers, args),
            motor,
            inverter,
            options,
            **point_run_options(args, executor),
            trace_frequencies=traces,
            plant_motor=plant_motor,
            scenario=scenario,
            mechanics=mechanics,
            sensors=sensors,
            observer=observer_from_args(args),
        )
        write_sweep(result, out)
        failed = result.meta["failed_points"]
        if failed:
            od.status = "points failed"
    table = rows(result)
    n_run, cached = len(result.points), result.meta["cached_points"]
    extra = f", {n_run - len(table)} for traces" if n_run > len(table) else ""
    print(
        f"{args.kind}: {len(table)} points -> {out / (args.kind + '.csv')} ({n_run} run"
        f"{extra}: {n_run - cached - failed} computed, {cached} from cache, {failed} "
        "failed)"
    )
    user = [p for p in result.points if p.error and MARK in p.error]
    if user:  # the user's controller raised: its line, exit 2 (the rest is cached)
        print(
            f"pmsmlab: error: {user[0].controller} {user[0].frequency_hz:.3g} Hz: your code "
            f"raised {user[0].error} ({len(user)} of {n_run} points)",
            file=sys.stderr,
        )
        return EXIT_USER
    for p in result.points:
        if p.error:
            print(
                f"pmsmlab: failed: {p.controller} {p.frequency_hz:.3g} Hz: {p.error}",
                file=sys.stderr,
            )
    for r in table:
        if r["flag"] and not r["flag"].startswith("failed"):
            print(f"  flagged: {r['controller']} {r['frequency_hz']:.3g} Hz: {r['flag']}")
    if result.meta.get("prediction_leaves_out"):
        noted = sum(1 for r in table if r.get("quality"))
        print(
            f"  the prediction leaves out {', '.join(result.meta['prediction_leaves_out'])}"
            f"; {noted} point(s) dominated by it (column quality)"
        )
    if failed:
        print(
            f"pmsmlab: {failed} of {n_run} points failed; rerun the same command to compute "
            f"them (the {n_run - failed} finished are cached)"
            if not args.no_cache
            else f"pmsmlab: {failed} of {n_run} points failed",
            file=sys.stderr,
        )
    return EXIT_DIVERGED if failed else EXIT_OK


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab reproduce`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.report.reproduce import reproduce

    executor = executor_of(args)
    check_executor(executor)  # before any operating point is computed
    command = ["pmsmlab", "reproduce", "--out", str(args.out)]
    command += [
        f"--{k.replace('_', '-')}"
        for k in ("quick", "serial", "no_cache", "quiet", "single_file")
        if getattr(args, k)
    ]
    command += [
        f"--{k}={getattr(args, k)}" for k in ("dask", "workers") if getattr(args, k) is not None
    ]
    with claimed(args, subdirs=("tracking", "stiffness", "bode", "evidence")) as od:
        result = reproduce(
            args.out,
            quick=args.quick,
            executor=executor,
            workers=args.workers,
            cache=not args.no_cache,
            progress=not args.quiet,
            command=command,
            single_file=args.single_file,
        )
        if result.failed_points:
            od.status = "points failed"
    print(f"report: {result.report_html}")
    print(result.table())
    if result.failed_points:
        print(
            f"pmsmlab: {result.failed_points} sweep points failed (see the report)", file=sys.stderr
        )
    return EXIT_DIVERGED if result.failed_points else EXIT_OK


def cmd_study_switching(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab study switching-frequency`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.analysis.switching import StudySettings, run_study, study_budget
    from pmsmlab.cli.motors import motor_from_args
    from pmsmlab.report.switching import switching_report, terminal_summary

    f_sw = float_list(args.fsw, "--fsw")
    motor = motor_from_args(args.motor)
    V_dc = 540.0 if args.v_dc is None else positive("--v-dc", args.v_dc)
    if args.workers is not None and args.workers < 1:
        raise ParameterError("--workers", f"must be >= 1, got {args.workers}")
    settings = StudySettings(
        f_sw=f_sw,
        controllers=csv_list(args.controllers),
        tunings=csv_list(args.tunings),
        t_end=positive("--t-end", args.t_end),
        integrator=args.integrator,
        bench_check=not args.no_bench_check,
    )
    executor = args.dask or ("process" if args.workers else "serial")
    study_budget(settings, executor, args.workers).check()  # before any file or worker
    check_executor(executor)
    command = "pmsmlab " + " ".join(sys.argv[1:]) if sys.argv[1:] else "pmsmlab study"
    return study_command(
        args,
        lambda: run_study(
            settings, motor, V_dc, executor=executor, workers=args.workers, progress=not args.quiet
        ),
        lambda result: switching_report(result, command),
        terminal_summary,
    )
