"""``pmsmlab envelope``: the physical torque-speed envelope of a motor on its inverter, the
torque each controller delivers on a dynamometer, and the controllers' dynamics across the
plane (:mod:`pmsmlab.analysis.envelope_study`). Every option is checked before any work
starts."""

from __future__ import annotations

import argparse

from pmsmlab.cli import options


def add_options(p: argparse.ArgumentParser) -> None:
    """The options of the ``envelope`` subcommand.

    Parameters
    ----------
    p : argparse.ArgumentParser
        Its parser.
    """
    from pmsmlab.analysis.envelope_study import CONTROLLERS, PER_UNIT, EnvelopeSettings

    d = EnvelopeSettings()
    options.add_controllers(p, ",".join(CONTROLLERS), several=True)
    g = options.group(p, "experiment", "the speeds and the runs")
    g.add_argument(
        "--speeds",
        metavar="LIST",
        help="shaft speeds of the envelope and the dynamometer, rad/s, comma list "
        "[12 from 0 to 0.95 of the maximum speed, or to 3 base speeds with an MTPV region]",
    )
    pu = ",".join(f"{v:g}" for v in PER_UNIT)
    g.add_argument(
        "--per-unit",
        default=pu,
        metavar="LIST",
        help="speeds of the dynamics table, per unit of the base speed (the corner speed, or "
        f"U_max/k_e when the voltage limit binds at standstill) [{pu}]",
    )
    g.add_argument(
        "--t-end",
        type=float,
        default=d.t_end,
        metavar="SECONDS",
        help=f"length of every dynamometer and steady run, s [{d.t_end:g}]",
    )
    g.add_argument(
        "--check-points",
        type=int,
        default=d.check_points,
        metavar="N",
        help=f"dynamics points checked by simulated sweeps [{d.check_points}]",
    )
    g.add_argument(
        "--seed", type=int, default=d.seed, help=f"seed of the checked points [{d.seed}]"
    )
    options.add_integrator(g, default=d.integrator)
    options.add_plant_motor_only(p)
    options.add_inverter(p, delay=False)
    options.add_execution(p)
    options.add_output(p, "envelope")
    options.group(p, "output").add_argument(
        "--report", action="store_true", help="also write DIR/report.html and .md"
    )
    p.set_defaults(func=cmd_envelope)


def settings_from_args(args: argparse.Namespace):
    """The study's settings from the command line, every option checked.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    (EnvelopeSettings, Motor, InverterParams, dict)
        Settings, motor, inverter, per controller its options.
    """
    from pmsmlab.analysis.envelope_study import EnvelopeSettings, study_points
    from pmsmlab.cli import common
    from pmsmlab.control.registry import options_for, parse_names

    motor, inverter, _ = common.plant_from_args(args)
    controllers = parse_names(args.controllers, closed_loop_only=True)
    ctrl_options = common.controller_options(args, controllers)
    speeds = None
    if args.speeds is not None:
        speeds = common.float_list(args.speeds, "--speeds")
    settings = EnvelopeSettings(
        controllers=tuple(controllers),
        speeds=speeds,
        per_unit=common.float_list(args.per_unit, "--per-unit"),
        t_end=args.t_end,
        check_points=args.check_points,
        seed=args.seed,
        modulation=args.modulation,
        integrator=args.integrator,
    )
    study_points(settings, motor, inverter)  # the speeds against the envelope
    per_name = {n: options_for(n, ctrl_options) for n in controllers}
    return settings, motor, inverter, per_name


def command_line(args: argparse.Namespace) -> str:
    """The command that repeats the study (its settings, not how it was executed).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    from pmsmlab.cli import common
    from pmsmlab.params.simulation import default_integrator

    return common.command_line(
        "envelope",
        [
            ("--motor", args.motor),
            ("--inverter", args.inverter),
            ("--v-dc", args.v_dc),
            ("--k-u", args.k_u),
            ("--controllers", args.controllers),
            ("--speeds", args.speeds),
            ("--per-unit", args.per_unit),
            ("--t-end", args.t_end),
            ("--check-points", args.check_points),
            ("--seed", args.seed),
            ("--modulation", None if args.modulation == "switched" else args.modulation),
            ("--integrator", None if args.integrator == default_integrator() else args.integrator),
        ],
        args.out,
    )


def cmd_envelope(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab envelope`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.analysis.envelope_study import envelope_budget, run_envelope, study_points
    from pmsmlab.cli import common
    from pmsmlab.report.envelope import envelope_report, terminal_summary

    settings, motor, inverter, ctrl_options = settings_from_args(args)
    executor = common.executor_of(args)
    n_speeds = len(study_points(settings, motor, inverter)[0].speed_rad_s)
    envelope_budget(settings, inverter, n_speeds, executor, args.workers).check()
    common.check_executor(executor)
    return common.study_command(
        args,
        lambda: run_envelope(
            settings, motor, inverter, ctrl_options, **common.point_run_options(args, executor)
        ),
        lambda result: envelope_report(result, command_line(args)),
        terminal_summary,
    )
