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
from collections.abc import Iterator, Sequence

from pmsmlab import __version__
from pmsmlab.cli import experiment
from pmsmlab.engine.compiled import ENGINE_ENV
from pmsmlab.errors import (
    ParameterError,
    PmsmlabError,
    PmsmlabWarning,
    RunInterrupted,
    SimulationDiverged,
)
from pmsmlab.params.validation import positive

#: Exit statuses (documented in the README and docs/errors.md).
EXIT_OK, EXIT_BUG, EXIT_USER, EXIT_DIVERGED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
#: Options that change how a run is executed or shown, not what it computes (--single-file
#: only embeds the same figures in report.html).
_NOT_SETTINGS = ("func", "out", "force", "quiet", "workers", "serial", "dask", "dask_timeout",
                 "no_cache", "single_file", "python_loop")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_plant_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--motor", metavar="FILE", help="motor parameters (TOML; L, L_m or L_d, "
                   "L_q) [paper Table I]")
    experiment.add_plant_motor_option(p)
    p.add_argument("--inverter", metavar="FILE", help="inverter parameters (TOML)")
    p.add_argument("--modulation", choices=("switched", "average"), default="switched",
                   help="inverter model [switched]")
    p.add_argument("--v-dc", type=float, help="DC-link voltage, V [540]")
    p.add_argument("--mechanics", metavar="FILE", help="two-mass shaft (TOML, [mechanics] "
                   "J_L, B_L, K_sh, D_sh; the motor file's J, B_m are the motor side) [rigid]")
    p.add_argument("--delay", nargs="?", const=1, type=float, metavar="N",
                   help="computation delay, whole periods (--delay alone: 1) [0]")
    p.add_argument("--dead-time", type=float, metavar="SECONDS",
                   help="inverter dead time, s (< T_s/4) [0]")
    p.add_argument("--v-drop", type=float, dest="V_0", metavar="VOLTS",
                   help="threshold drop of each conducting device, V [0]")
    p.add_argument("--r-on", type=float, metavar="OHMS",
                   help="on-state resistance of each conducting device, Ω [0]")
    _add_sensor_options(p)
    _add_python_loop(p)


def _add_python_loop(p: argparse.ArgumentParser) -> None:
    if "--python-loop" in p._option_string_actions:  # sweeps get it twice (plant, executor)
        return
    p.add_argument("--python-loop", action="store_true",
                   help="run the control loop in Python even for a controller with a "
                   "compiled loop (same numbers; for checking) [compiled where possible]")


def _add_sensor_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("sensors (defaults: ideal)")
    g.add_argument("--sensors", metavar="FILE", help="sensor parameters (TOML, [sensors])")
    g.add_argument("--encoder-lines", type=int, dest="N_lines", metavar="N",
                   help="encoder lines, quadrature-counted [ideal]")
    g.add_argument("--speed-filter", type=float, dest="tau_w", metavar="SECONDS",
                   help="low-pass time constant on the measured speed, s [none]")
    g.add_argument("--adc-bits", type=int, metavar="BITS",
                   help="current ADC resolution, bits [ideal]")
    g.add_argument("--adc-range", type=float, dest="I_range", metavar="AMPS",
                   help="current ADC full scale ±AMPS [50]")
    g.add_argument("--current-noise", type=float, dest="sigma_i", metavar="AMPS",
                   help="Gaussian noise on each current sensor, A rms [0]")
    g.add_argument("--seed", type=int, metavar="N", help="seed of the sensor noise [0]")


def sensors_from_args(args: argparse.Namespace):
    """Sensor parameters from ``--sensors FILE`` and the sensor options (which override the
    file's values).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options of a command that has the sensor options.
    """
    import dataclasses

    from pmsmlab.params import SensorParams, load_toml

    sensors = (load_toml(args.sensors, SensorParams, "sensors")
               if getattr(args, "sensors", None) else SensorParams())
    names = ("N_lines", "tau_w", "adc_bits", "I_range", "sigma_i", "seed")
    changes = {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
    return dataclasses.replace(sensors, **changes) if changes else sensors


def build_parser() -> argparse.ArgumentParser:
    from pmsmlab.control import registry
    from pmsmlab.control.settings import PI_PRESETS, PISettings

    parser = _Parser(prog="pmsmlab", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"pmsmlab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("simulate", help="run a scenario with one controller")
    p.add_argument("--scenario", default="tracking", help=experiment.scenario_help())
    p.add_argument("--controller", default="open-loop",
                   help=f"{' | '.join(registry.names())} | FILE.py:FACTORY | "
                   "package.module:FACTORY [open-loop]")
    p.add_argument("--from-result", metavar="JSON", help="repeat the run recorded in a "
                   "simulation.json (scenario, controller, motors, inverter), to the bit")
    p.add_argument("--out", default="out/simulate", help="output folder [out/simulate]")
    _add_force(p)
    p.add_argument("--t-end", type=float, help="duration, s [scenario's]")
    p.add_argument("--i-trip", type=float, help="current trip limit, A [200]")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG figure")
    _add_plant_options(p)
    _add_controller_options(p, open_loop=True)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="run several controllers on one scenario, overlay "
                       "them and tabulate figures of merit")
    p.add_argument("--scenario", default="tracking", help=experiment.scenario_help())
    p.add_argument("--controllers", default="pi-1,pi-2,mpc-1",
                   help="comma list [pi-1,pi-2,mpc-1]")
    p.add_argument("--out", default="out/compare", help="output folder [out/compare]")
    _add_force(p)
    p.add_argument("--t-end", type=float, help="duration, s [scenario's]")
    _add_plant_options(p)
    _add_controller_options(p)
    p.add_argument("--i-trip", type=float, help="current trip limit, A [200]")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("tune", help="IMC design of the PI loops (Table II)")
    p.add_argument("--motor", metavar="FILE", help="motor parameters (TOML) [paper Table I]")
    pi = PISettings()
    p.add_argument("--w-ci", type=float, default=pi.w_ci,
                   help=f"current bandwidth, rad/s [{pi.w_ci:g}]")
    p.add_argument("--w-cw", type=float, default=pi.w_cw,
                   help=f"speed bandwidth, rad/s [{pi.w_cw:g}]")
    p.add_argument("--w-z-factor", type=float, action="append",
                   help="speed zero as a multiple of B_m/J; repeatable ["
                   + ", ".join(f"{v:g} ({k.upper()})" for k, v in PI_PRESETS.items()) + "]")
    p.add_argument("--f-sw", type=float, default=1000.0, help="control rate, Hz [1000]")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=cmd_tune)

    for kind, help_, default_ctrl in (
            ("stiffness", "dynamic stiffness sweep: sinusoidal load torque (Figs. 6-8)",
             "pi-1,pi-2,mpc-1"),
            ("bode", "closed-loop speed Bode sweep: sinusoidal speed reference (Figs. 9-12)",
             "pi-1,pi-2,mpc-1,mpc-2")):
        p = sub.add_parser(kind, help=help_)
        _add_sweep_options(p, kind, default_ctrl)
        _add_plant_options(p)
        _add_controller_options(p)
        p.set_defaults(func=cmd_sweep, kind=kind)

    from pmsmlab.cli import robustness

    robustness.add_parser(sub)

    p = sub.add_parser("scenarios", help="list the scenarios shipped with pmsmlab")
    p.set_defaults(func=experiment.cmd_scenarios)

    p = sub.add_parser("reproduce", help="every experiment of the paper, its figures, the "
                       "claims table and DIR/report.html")
    p.add_argument("--out", default="out", help="output folder [out]")
    _add_force(p)
    p.add_argument("--quick", action="store_true",
                   help="8 frequencies per sweep, short windows: a smoke test in seconds")
    p.add_argument("--single-file", action="store_true",
                   help="embed the figures in DIR/report.html (data: URIs): one file to mail")
    _add_executor_options(p, quiet_help="no progress bar or stage lines")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("study", help="studies beyond the paper (switching-frequency)")
    studies = p.add_subparsers(dest="study", required=True, parser_class=_Parser)
    _add_switching_parser(studies)
    return parser


def _add_switching_parser(studies) -> None:
    from pmsmlab.analysis.switching import StudySettings

    d = StudySettings()
    p = studies.add_parser("switching-frequency", help="each controller against the "
                           "switching frequency (= control rate): bandwidth, stiffness, "
                           "ripple, loss proxy, computation budget")
    fsw = ",".join(f"{f:g}" for f in d.f_sw)
    p.add_argument("--fsw", default=fsw, help=f"comma list of switching frequencies, Hz [{fsw}]")
    p.add_argument("--controllers", default=",".join(d.controllers),
                   help=f"comma list of pi-1, pi-2, mpc-1, mpc-2 [{','.join(d.controllers)}]")
    p.add_argument("--tunings", default=",".join(d.tunings),
                   help="held (the paper's gains) and/or redesigned (scaled with the rate) "
                   "[held,redesigned]")
    p.add_argument("--t-end", type=float, default=d.t_end,
                   help=f"length of the switched run at 10 rad/s, 20 N m, s [{d.t_end:g}]")
    p.add_argument("--v-dc", type=float, help="DC-link voltage, V [540]")
    p.add_argument("--motor", metavar="FILE", help="motor parameters (TOML) [paper Table I]")
    p.add_argument("--out", default="out/switching", help="output folder [out/switching]")
    _add_force(p)
    p.add_argument("--report", action="store_true", help="also write DIR/report.html and .md")
    p.add_argument("--dask", metavar="ADDR", help="run the points on a Dask cluster: "
                   "tcp://host:8786, or 'local' for a local cluster")
    p.add_argument("--workers", type=int, help="run the points in this many worker "
                   "processes [none: in this process, which is faster for the default study "
                   "and keeps the step timings off a shared core]")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_study_switching, command="study switching-frequency")


def _add_sweep_options(p: argparse.ArgumentParser, kind: str, default_ctrl: str) -> None:
    from pmsmlab.analysis.sweep import DEFAULTS

    d = DEFAULTS[kind]
    unit = "N m" if kind == "stiffness" else "rad/s"
    p.add_argument("--controllers", default=default_ctrl, help=f"comma list [{default_ctrl}]")
    p.add_argument("--scenario", help="operating point as a scenario (name or FILE.toml): "
                   "run from rest, its final reference and load held [--speed, --load]")
    p.add_argument("--out", default=f"out/{kind}-sweep",
                   help=f"output folder [out/{kind}-sweep]")
    _add_force(p)
    p.add_argument("--fmin", type=float, default=2.0, help="lowest frequency, Hz [2]")
    p.add_argument("--fmax", type=float, help="highest frequency, Hz [200]")
    p.add_argument("--points", type=int, default=30, help="log-spaced frequencies [30]")
    p.add_argument("--amplitude", type=float, help=f"sine amplitude, {unit} [{d['amplitude']:g}]")
    p.add_argument("--speed", type=float, help=f"operating speed, rad/s [{d['w_m']:g}]")
    p.add_argument("--load", type=float, help=f"constant load torque, N m [{d['T_L']:g}]")
    p.add_argument("--window-periods", type=int, default=4,
                   help="whole periods in the estimation window (at least 0.1 s) [4]")
    p.add_argument("--settle-max", type=float, default=5.0,
                   help="longest settling stretch per frequency, s [5]")
    p.add_argument("--save-traces", metavar="F", help="comma list of frequencies (Hz) whose "
                   "time traces are written to OUT/traces (e.g. 10,15)")
    _add_executor_options(p, quiet_help="no progress bar")


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="replace the results of another run "
                   "in --out (its files are removed first; the point cache is kept)")


def _add_executor_options(p: argparse.ArgumentParser, quiet_help: str) -> None:
    """Where sweep points run, and the point cache."""
    _add_python_loop(p)
    p.add_argument("--dask", metavar="ADDR", help="run sweep points on a Dask cluster: "
                   "tcp://host:8786, or 'local' for a local cluster")
    p.add_argument("--dask-timeout", type=float, metavar="S", help="bound on connecting to "
                   "the Dask scheduler and its handshake, s [15]")
    p.add_argument("--workers", type=int, help="worker processes [all cores]")
    p.add_argument("--serial", action="store_true", help="run points in this process")
    p.add_argument("--no-cache", action="store_true", help="do not read or write OUT/.cache")
    p.add_argument("--quiet", action="store_true", help=quiet_help)


def _float_list(text: str | None, field: str) -> tuple[float, ...]:
    if not text:
        return ()
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise PmsmlabError(f"{field}: expected comma-separated numbers, got {text!r}") from None


def _add_controller_options(p: argparse.ArgumentParser, open_loop: bool = False) -> None:
    from pmsmlab.cli.controller_options import add_arguments

    add_arguments(p, open_loop=open_loop)


def controller_options(args: argparse.Namespace) -> dict:
    """The controller settings given on the command line or in --controller-file (None =
    default); the flags are generated from :mod:`pmsmlab.control.settings`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    from pmsmlab.cli.controller_options import options_from_args

    return options_from_args(args)


def plant_from_args(args: argparse.Namespace):
    """Motor, inverter and simulation parameters from the common options.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    import dataclasses

    from pmsmlab.params import InverterParams, MotorParams, SimulationParams, load_toml

    motor = load_toml(args.motor, MotorParams, "motor") if args.motor else MotorParams()
    inverter = (load_toml(args.inverter, InverterParams, "inverter") if args.inverter
                else InverterParams())
    changes: dict = {}
    if args.v_dc is not None:
        changes["V_dc"] = args.v_dc
    for name in ("delay", "dead_time", "V_0", "r_on"):
        if getattr(args, name, None) is not None:
            changes[name] = getattr(args, name)
    if changes:
        inverter = dataclasses.replace(inverter, **changes)
    sim_changes = {"modulation": args.modulation}
    if getattr(args, "i_trip", None) is not None:
        sim_changes["i_trip"] = args.i_trip
    return motor, inverter, SimulationParams(**sim_changes)


def flag(option: str) -> str:
    """The command-line flag of an API option name (``w_ci`` -> ``--w-ci``).

    Parameters
    ----------
    option : str
        The option's name in :func:`pmsmlab.control.registry.make_controller`.
    """
    from pmsmlab.cli import controller_options as co

    return co.flag(option)


def run_settings(args: argparse.Namespace) -> dict:
    """The options that decide what a command writes (recorded in the folder's manifest).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    return {k: v for k, v in sorted(vars(args).items()) if k not in _NOT_SETTINGS}


@contextlib.contextmanager
def _claimed(args: argparse.Namespace, subdirs: Sequence[str] = ()) -> Iterator:
    from pmsmlab.outdir import claim

    with claim(args.out, args.command, run_settings(args), force=args.force,
               subdirs=subdirs) as od:
        yield od


def _check_controller_options(names: Sequence[str], options: dict) -> None:
    from pmsmlab.control.registry import check_options

    check_options(names, options, label=flag)


def _note(line: str) -> None:
    print(f"pmsmlab: {line}", file=sys.stderr)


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


def cmd_simulate(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab simulate`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.api import run_simulation

    if args.from_result:
        defaults = build_parser().parse_args(["simulate"])
        run = experiment.replay_arguments(args, defaults)
    else:
        motor, inverter, sim = plant_from_args(args)
        options = controller_options(args)
        _check_controller_options([args.controller], options)
        if options["replay"] is not None:
            for opt in ("v_d", "v_q"):
                if options[opt] is not None:
                    raise ParameterError(flag(opt), "has no effect with --replay (the file "
                                         "gives v_d and v_q); give one or the other")
        run = {"scenario": experiment.scenario(args), "controller": args.controller,
               "motor": motor, "plant_motor": experiment.plant_motor(args),
               "inverter": inverter, "sim": sim, "mechanics": mechanics_from_args(args),
               "sensors": sensors_from_args(args), **options}
    with _claimed(args) as od:
        try:
            paths = run_simulation(out_dir=args.out, plot=not args.no_plot, report=_note,
                                   **run)
        except SimulationDiverged as exc:
            od.status = "diverged"
            print(f"pmsmlab: {exc} (results up to then written to {args.out})",
                  file=sys.stderr)
            return EXIT_DIVERGED
        except RunInterrupted as exc:
            od.status = "interrupted"
            print(f"pmsmlab: {exc} (the run up to then is written to {args.out})",
                  file=sys.stderr)
            return EXIT_INTERRUPTED
    for path in paths:
        print(path)
    return EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab compare`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.control.registry import parse_names
    from pmsmlab.report.compare import compare

    motor, inverter, sim = plant_from_args(args)
    names = parse_names(args.controllers)
    options = controller_options(args)
    _check_controller_options(names, options)
    scenario = experiment.scenario(args)
    plant_motor = experiment.plant_motor(args)
    mechanics = mechanics_from_args(args)
    sensors = sensors_from_args(args)
    _warn_unstable(names, options, motor, inverter, scenario, plant_motor)
    with _claimed(args) as od:
        res = compare(names, scenario, args.out, motor=motor, inverter=inverter, sim=sim,
                      plant_motor=plant_motor, mechanics=mechanics, sensors=sensors,
                      **options)
        if not res.ok:
            od.status = "diverged"
    print(res.table())
    print(res.limits_table())
    print(f"written to {args.out}")
    from pmsmlab.api import report_limiters

    for r in res.results.values():
        name = r.settings["controller"]["name"]
        if r.status == "ok":
            report_limiters(name, r.flags, _note)
        else:
            print(f"pmsmlab: {name}: {r.status}", file=sys.stderr)
    return EXIT_OK if res.ok else EXIT_DIVERGED


def _warn_unstable(names, options, motor, inverter, scenario, plant_motor=None) -> None:
    from pmsmlab.api import warn_if_unstable
    from pmsmlab.control.registry import make_controller, options_for

    for name in names:
        ctrl = make_controller(name, motor, inverter, **options_for(name, options))
        warn_if_unstable(ctrl, plant_motor or motor, inverter, scenario)


def _sweep_frequencies(args: argparse.Namespace) -> tuple[float, ...]:
    from pmsmlab.analysis.sweep import log_frequencies

    fmax = 200.0 if args.fmax is None else args.fmax
    if args.points == 1 and args.fmax is not None and args.fmax != args.fmin:
        warnings.warn(f"--fmax {args.fmax:g} is not used with --points 1 (the one point is at "
                      f"--fmin {args.fmin:g} Hz)", PmsmlabWarning, stacklevel=1)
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
    from pathlib import Path

    from pmsmlab.analysis.sweep import SweepSettings, run_sweep
    from pmsmlab.control.registry import parse_names
    from pmsmlab.engine.scenario_file import sweep_operating_point
    from pmsmlab.report.sweeps import rows, write_sweep

    motor, inverter, _ = plant_from_args(args)
    controllers = parse_names(args.controllers, closed_loop_only=True)
    options = controller_options(args)
    _check_controller_options(controllers, options)
    settings = SweepSettings(
        kind=args.kind, frequencies=_sweep_frequencies(args),
        amplitude=args.amplitude, w_m=args.speed, T_L=args.load, modulation=args.modulation,
        window_periods=args.window_periods, settle_max=args.settle_max)
    traces = tuple(positive("--save-traces", f)
                   for f in _float_list(args.save_traces, "--save-traces"))
    executor = _executor(args)
    plant_motor = experiment.plant_motor(args)
    scenario = experiment.sweep_scenario(args)
    if scenario is not None:  # refuse a scenario without an end point before the folder
        sweep_operating_point(scenario)
    mechanics, sensors = mechanics_from_args(args), sensors_from_args(args)
    out = Path(args.out)
    with _claimed(args) as od:
        result = run_sweep(settings, controllers, motor, inverter, options,
                           executor=executor, workers=args.workers,
                           cache_dir=None if args.no_cache else out / ".cache",
                           progress=not args.quiet, trace_frequencies=traces,
                           plant_motor=plant_motor, scenario=scenario,
                           mechanics=mechanics, sensors=sensors)
        write_sweep(result, out)
        failed = result.meta["failed_points"]
        if failed:
            od.status = "points failed"
    table = rows(result)
    n_run, cached = len(result.points), result.meta["cached_points"]
    extra = f", {n_run - len(table)} for traces" if n_run > len(table) else ""
    print(f"{args.kind}: {len(table)} points -> {out / (args.kind + '.csv')} ({n_run} run"
          f"{extra}: {n_run - cached - failed} computed, {cached} from cache, {failed} "
          "failed)")
    for p in result.points:
        if p.error:
            print(f"pmsmlab: failed: {p.controller} {p.frequency_hz:.3g} Hz: {p.error}",
                  file=sys.stderr)
    for r in table:
        if r["flag"] and not r["flag"].startswith("failed"):
            print(f"  flagged: {r['controller']} {r['frequency_hz']:.3g} Hz: {r['flag']}")
    if result.meta.get("prediction_leaves_out"):
        noted = sum(1 for r in table if r.get("quality"))
        print(f"  the prediction leaves out {', '.join(result.meta['prediction_leaves_out'])}"
              f"; {noted} point(s) dominated by it (column quality)")
    if failed:
        print(f"pmsmlab: {failed} of {n_run} points failed; rerun the same command to compute "
              f"them (the {n_run - failed} finished are cached)" if not args.no_cache else
              f"pmsmlab: {failed} of {n_run} points failed", file=sys.stderr)
    return EXIT_DIVERGED if failed else EXIT_OK


def _executor(args: argparse.Namespace) -> str:
    return "serial" if args.serial else (args.dask or "process")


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
    from pmsmlab.analysis.executor import check_dask_scheduler
    from pmsmlab.report.reproduce import reproduce

    executor = _executor(args)
    if executor not in ("serial", "process", "local"):
        check_dask_scheduler(executor)  # before any operating point is computed
    command = ["pmsmlab", "reproduce", "--out", str(args.out)]
    command += [f"--{k.replace('_', '-')}" for k in ("quick", "serial", "no_cache", "quiet",
                                                     "single_file") if getattr(args, k)]
    command += [f"--{k}={getattr(args, k)}" for k in ("dask", "workers")
                if getattr(args, k) is not None]
    with _claimed(args, subdirs=("tracking", "stiffness", "bode", "evidence")) as od:
        result = reproduce(args.out, quick=args.quick, executor=executor,
                           workers=args.workers, cache=not args.no_cache,
                           progress=not args.quiet, command=command,
                           single_file=args.single_file)
        if result.failed_points:
            od.status = "points failed"
    print(f"report: {result.report_html}")
    print(result.table())
    if result.failed_points:
        print(f"pmsmlab: {result.failed_points} sweep points failed (see the report)",
              file=sys.stderr)
    return EXIT_DIVERGED if result.failed_points else EXIT_OK


def _csv_list(text: str) -> tuple[str, ...]:
    return tuple(t.strip().lower() for t in text.split(",") if t.strip())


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
    from pmsmlab.analysis.switching import StudySettings, run_study
    from pmsmlab.params import MotorParams, load_toml
    from pmsmlab.report.switching import write_study

    f_sw = _float_list(args.fsw, "--fsw")
    motor = load_toml(args.motor, MotorParams, "motor") if args.motor else MotorParams()
    V_dc = 540.0 if args.v_dc is None else positive("--v-dc", args.v_dc)
    if args.workers is not None and args.workers < 1:
        raise ParameterError("--workers", f"must be >= 1, got {args.workers}")
    settings = StudySettings(f_sw=f_sw, controllers=_csv_list(args.controllers),
                             tunings=_csv_list(args.tunings), t_end=positive("--t-end",
                                                                             args.t_end))
    executor = args.dask or ("process" if args.workers else "serial")
    if executor not in ("serial", "process", "local"):
        from pmsmlab.analysis.executor import check_dask_scheduler

        check_dask_scheduler(executor)
    command = "pmsmlab " + " ".join(sys.argv[1:]) if sys.argv[1:] else "pmsmlab study"
    with _claimed(args):
        result = run_study(settings, motor, V_dc, executor=executor, workers=args.workers,
                           progress=not args.quiet)
        paths = write_study(result, args.out, report=args.report, command=command)
    for r in result.rows:
        if r["status"] != "ok":
            print(f"  {r['controller']} {r['tuning']} {r['f_sw_hz']:g} Hz: {r['status']}")
    print(f"switching-frequency: {len(result.rows)} points -> {paths[0]}")
    if args.report:
        print(f"report: {paths[-2]}")
    return EXIT_OK


def cmd_tune(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab tune`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    import json

    from pmsmlab.control.pi_design import design_imc
    from pmsmlab.params import MotorParams, load_toml

    motor = load_toml(args.motor, MotorParams, "motor") if args.motor else MotorParams()
    positive("--f-sw", args.f_sw)
    from pmsmlab.control.settings import PI_PRESETS

    factors = args.w_z_factor or list(PI_PRESETS.values())
    labels = ["PI-1", "PI-2"] if not args.w_z_factor else [f"PI(w_z={f:g}B/J)" for f in factors]
    designs = [design_imc(motor, w_ci=args.w_ci, w_cw=args.w_cw, w_z_factor=f,
                          T_s=1.0 / args.f_sw) for f in factors]
    rows = [{"loop": f"{lab}_speed", "w_z_rad_s": d.w_z, "K_p": d.speed.K_p, "K_i": d.speed.K_i,
             "w_c_rad_s": d.w_cw} for lab, d in zip(labels, designs, strict=True)]
    d0 = designs[0]
    axes = ([("PI_current", d0.current)] if d0.current_q is None
            else [("PI_current_d", d0.current), ("PI_current_q", d0.current_q)])
    for loop, cur in axes:
        rows.append({"loop": loop, "w_z_rad_s": cur.w_z, "K_p": cur.K_p, "K_i": cur.K_i,
                     "w_c_rad_s": d0.w_ci})
    if args.json:
        print(json.dumps({r["loop"]: {k: v for k, v in r.items() if k != "loop"} for r in rows},
                         indent=2))
        return 0
    print(f"{'loop':<22}{'w_z (rad/s)':>13}{'K_p':>11}{'K_i':>11}{'w_c (rad/s)':>13}")
    for r in rows:
        print(f"{r['loop']:<22}{r['w_z_rad_s']:13.5g}{r['K_p']:11.4g}{r['K_i']:11.5g}"
              f"{r['w_c_rad_s']:13.4g}")
    print("K_p in A/(rad/s) (speed) or V/A (current); K_i in the same per second.")
    return 0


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
    from pmsmlab.analysis.executor import dask_timeout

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
        resumable = args.command in ("stiffness", "bode", "reproduce", "robustness") and \
            not getattr(args, "no_cache", True)
        print("pmsmlab: interrupted" + (" (finished sweep points are cached; rerun the same "
                                        "command to resume)" if resumable else ""),
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        print(f"pmsmlab: error: cannot write or read {_one_line(exc)}", file=sys.stderr)
        return EXIT_USER
    except MemoryError as exc:
        print(f"pmsmlab: error: out of memory ({_one_line(exc)}); shorten the run",
              file=sys.stderr)
        return EXIT_USER
    except Exception as exc:  # a bug: one line, the traceback on request
        if os.environ.get("PMSMLAB_DEBUG"):
            raise
        from pmsmlab.analysis.executor import format_error

        print(f"pmsmlab: internal error: {format_error(exc)} (a bug; PMSMLAB_DEBUG=1 shows "
              "the traceback)", file=sys.stderr)
        return EXIT_BUG


if __name__ == "__main__":
    sys.exit(main())
