"""``pmsmlab observers``: the observer protocol (:mod:`pmsmlab.analysis.observer_protocol`)
on one motor, each observer with each controller. Every option is checked before any work
starts."""

from __future__ import annotations

import argparse

from pmsmlab.cli import options


def add_options(p: argparse.ArgumentParser) -> None:
    """The options of the ``observers`` subcommand.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    from pmsmlab.analysis.observer_protocol import ProtocolSettings

    d = ProtocolSettings()
    options.add_plant_motor_only(p)
    g = options.group(p, "observer", "the observers scored, and the controllers they feed")
    g.add_argument(
        "--observers",
        default=",".join(d.observers),
        metavar="LIST",
        help=f"comma list of {', '.join(options.OBSERVERS)} [{','.join(d.observers)}]",
    )
    g.add_argument(
        "--controllers",
        default=",".join(d.controllers),
        metavar="LIST",
        help=f"comma list of controllers [{','.join(d.controllers)}]",
    )
    g = options.group(p, "experiment")
    g.add_argument(
        "--speeds",
        default=",".join(f"{s:g}" for s in d.speeds),
        metavar="LIST",
        help=f"speed references, p.u. of the rated speed [{','.join(f'{s:g}' for s in d.speeds)}]",
    )
    g.add_argument(
        "--modulation",
        choices=("switched", "average"),
        default=d.modulation,
        help=f"inverter model of every run [{d.modulation}]",
    )
    options.add_inverter(p, delay=False, modulation=False)
    options.add_execution(p)
    options.add_output(p, "observers")
    options.group(p, "output").add_argument(
        "--report", action="store_true", help="also write DIR/report.html and .md"
    )
    p.set_defaults(func=cmd_observers)


def command_line(args: argparse.Namespace) -> str:
    """The command that regenerates this run (the options that change the numbers).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    from pmsmlab.cli import common

    return common.command_line(
        "observers",
        [
            ("--motor", args.motor or None),
            ("--observers", args.observers),
            ("--controllers", args.controllers),
            ("--speeds", args.speeds),
            ("--modulation", args.modulation),
            ("--v-dc", args.v_dc),
        ],
        args.out,
    )


def cmd_observers(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab observers`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.analysis.observer_protocol import ProtocolSettings, protocol_budget, run_protocol
    from pmsmlab.cli import common
    from pmsmlab.cli.motors import motor_from_args
    from pmsmlab.control.registry import make_controller, parse_names
    from pmsmlab.params import InverterParams
    from pmsmlab.report.observers import observers_report, terminal_summary

    motor = motor_from_args(args.motor)
    inverter = InverterParams() if args.v_dc is None else InverterParams(V_dc=args.v_dc)
    controllers = tuple(parse_names(args.controllers))
    for name in controllers:
        ctrl = make_controller(name, motor, inverter)  # refuses an unknown name
        if ctrl.name == "open-loop":
            from pmsmlab.errors import ParameterError

            raise ParameterError(
                "--controllers", "open-loop reads no feedback: an observer has nothing to feed"
            )
    settings = ProtocolSettings(
        observers=tuple(common.csv_list(args.observers)),
        controllers=controllers,
        speeds=common.float_list(args.speeds, "--speeds"),
        modulation=args.modulation,
    )
    executor = common.executor_of(args)
    protocol_budget(settings, executor, args.workers).check()
    common.check_executor(executor)
    return common.study_command(
        args,
        lambda: run_protocol(settings, motor, inverter, **common.point_run_options(args, executor)),
        lambda result: observers_report(result, command_line(args)),
        terminal_summary,
        lambda f: f"{f['observer']} with {f['controller']}: {f['error']}",
    )
