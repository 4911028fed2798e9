"""``pmsmlab robustness``: controllers designed from the nominal motor, run on drawn plants
(:mod:`pmsmlab.analysis.robustness`). Every option is checked before any work starts."""

from __future__ import annotations

import argparse
import warnings

from pmsmlab.cli import options
from pmsmlab.errors import ParameterError, PmsmlabError, PmsmlabWarning

#: Field names of the analysis layer -> the command line's flags.
FLAGS = {
    "draws": "--draws",
    "seed": "--seed",
    "delay": "--delay",
    "check-draws": "--check-draws",
    "R": "--R",
    "L": "--L",
    "k_e": "--k-e",
    "J": "--J",
}
RANGE_FLAGS = {"R": "R", "L": "L", "k_e": "k_e", "J": "J"}


def add_options(p: argparse.ArgumentParser) -> None:
    """The options of the ``robustness`` subcommand.

    Parameters
    ----------
    p : argparse.ArgumentParser
        Its parser.
    """
    options.add_controllers(p, "pi-1,pi-2,mpc-1", several=True)
    g = options.group(p, "draws", "the drawn plants, relative to the design motor")
    g.add_argument("--draws", type=int, default=1000, help="drawn plants [1000]")
    g.add_argument("--seed", type=int, default=1, help="seed of the Latin hypercube [1]")
    for name, dest, default in (
        ("R", "R", "0.7:1.3"),
        ("L", "L", "0.8:1.2"),
        ("k-e", "k_e", "0.9:1.1"),
        ("J", "J", "0.5:3"),
    ):
        g.add_argument(
            f"--{name}",
            dest=f"range_{dest}",
            default=default,
            metavar="LO:HI",
            help=f"range of {dest} relative to the design motor [{default}]",
        )
    g.add_argument(
        "--delay",
        default="0,1",
        metavar="LIST",
        help="computation delays, periods, each run with every draw [0,1]",
    )
    g.add_argument(
        "--grid",
        action="store_true",
        help="the largest full grid with at most --draws points instead of the Latin hypercube",
    )
    g = options.group(p, "sweep", "the linear curves and the check sweeps by simulation")
    g.add_argument(
        "--check-draws",
        type=int,
        default=20,
        metavar="N",
        help="drawn plants also swept by simulation (stiffness) [20]",
    )
    g.add_argument(
        "--check-points",
        type=int,
        default=6,
        metavar="N",
        help="frequencies of those sweeps, 2-200 Hz [6]",
    )
    g.add_argument("--fmin", type=float, default=2.0, metavar="HZ", help="lowest frequency [2]")
    g.add_argument(
        "--fmax", type=float, default=200.0, metavar="HZ", help="highest frequency [200]"
    )
    g.add_argument(
        "--points", type=int, default=30, help="log-spaced frequencies of the linear curves [30]"
    )
    options.add_plant_motor_only(p)
    options.add_inverter(p, delay=False)
    options.add_integrator(options.group(p, "experiment", "what is run"), default="exact")
    options.add_execution(p)
    options.add_output(p, "robustness")
    options.group(p, "output").add_argument(
        "--report", action="store_true", help="also write DIR/report.html and .md"
    )
    p.set_defaults(func=cmd_robustness)


def _range(text: str, name: str) -> tuple[float, float]:
    flag = FLAGS[name]
    parts = text.split(":")
    try:
        lo, hi = (float(parts[0]), float(parts[-1])) if len(parts) in (1, 2) else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or hi is None:
        raise ParameterError(flag, f"expected LO:HI (e.g. 0.7:1.3), got {text!r}")
    return lo, hi


def _delays(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ParameterError(
            "--delay", f"expected comma-separated whole numbers of periods (0,1), got {text!r}"
        ) from None


def settings_from_args(args: argparse.Namespace):
    """The study's settings from the command line, every option checked.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    (RobustnessSettings, MotorParams, InverterParams, dict)
        Settings, design motor, inverter, controller options.
    """
    from pmsmlab.analysis.robustness import RobustnessSettings
    from pmsmlab.analysis.robustness_draws import DrawSettings
    from pmsmlab.analysis.sweep import check_linear
    from pmsmlab.analysis.sweep_settings import SweepSettings, log_frequencies
    from pmsmlab.cli import common
    from pmsmlab.control.registry import make_controller, options_for, parse_names

    try:
        ranges = {name: _range(getattr(args, f"range_{name}"), name) for name in RANGE_FLAGS}
        draws = DrawSettings(
            draws=args.draws,
            seed=args.seed,
            ranges=ranges,
            delays=_delays(args.delay),
            grid=args.grid,
        )
        if args.check_draws is not None and args.check_draws < 0:
            raise ParameterError("check-draws", f"must be >= 0, got {args.check_draws}")
    except ParameterError as exc:
        raise ParameterError(FLAGS.get(exc.field, exc.field), exc.reason) from None
    plain = argparse.Namespace(**vars(args))
    plain.delay = False  # plant_from_args reads --delay as a flag; the draws add the delays
    motor, inverter, _ = common.plant_from_args(plain)
    controllers = parse_names(args.controllers, closed_loop_only=True)
    ctrl_options = common.controller_options(args, controllers)
    with warnings.catch_warnings():  # mpc-1d runs with and without a delay: no warning
        warnings.simplefilter("ignore", PmsmlabWarning)
        for name in controllers:
            check_linear(make_controller(name, motor, inverter, **options_for(name, ctrl_options)))
    freqs = tuple(log_frequencies(args.fmin, args.fmax, args.points))
    checks = tuple(log_frequencies(2.0, 200.0, args.check_points))
    for fr in (freqs, checks):
        SweepSettings(kind="stiffness", frequencies=fr).check_nyquist(inverter.T_s)
    settings = RobustnessSettings(
        controllers=tuple(controllers),
        draws=draws,
        frequencies=freqs,
        check_draws=args.check_draws,
        check_frequencies=checks,
        modulation=args.modulation,
        integrator=args.integrator,
    )
    return settings, motor, inverter, ctrl_options


def command_line(args: argparse.Namespace) -> str:
    """The command that repeats the study (its settings, not how it was executed).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    from pmsmlab.cli import common

    return common.command_line(
        "robustness",
        [
            ("--controllers", args.controllers),
            ("--draws", args.draws),
            ("--seed", args.seed),
            ("--R", args.range_R),
            ("--L", args.range_L),
            ("--k-e", args.range_k_e),
            ("--J", args.range_J),
            ("--delay", args.delay),
            ("--check-draws", args.check_draws),
            ("--grid", args.grid),
        ],
        args.out,
    )


def cmd_robustness(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab robustness`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.analysis.robustness import robustness_budget, run_robustness
    from pmsmlab.cli import common
    from pmsmlab.report.robustness import robustness_report, terminal_summary

    settings, motor, inverter, ctrl_options = settings_from_args(args)
    executor = common.executor_of(args)
    robustness_budget(settings, executor, args.workers).check()  # before any file or worker
    common.check_executor(executor)
    return common.study_command(
        args,
        lambda: run_robustness(
            settings, motor, inverter, ctrl_options, **common.point_run_options(args, executor)
        ),
        lambda result: robustness_report(result, command_line(args)),
        terminal_summary,
        lambda f: f"draw {f['draw']}: {f['error']}",
    )


__all__ = ["PmsmlabError", "add_options", "cmd_robustness", "settings_from_args"]
