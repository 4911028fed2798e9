"""The ``pmsmlab`` argument parser: every subcommand, its description, examples and option
groups (:mod:`pmsmlab.cli.options`).

:func:`build_parser` builds the options of only the command asked for (``only``), so that
``pmsmlab --help`` and a command's ``--help`` or argument errors import nothing a run would
(numba, matplotlib, scipy, the controllers).
"""

from __future__ import annotations

import argparse
import shutil
from argparse import SUPPRESS
from collections.abc import Callable, Sequence

from pmsmlab import __version__
from pmsmlab.cli import envelope, options, robustness, texts
from pmsmlab.cli.options import DEFAULT_CONTROLLER


def _command(module: str, name: str) -> Callable[[argparse.Namespace], int]:
    """The command function ``name`` of ``pmsmlab.cli.<module>``, imported when the command
    runs (building the parser imports no command module: ``--help`` and argument errors
    stay free of the parameter classes, the controllers and numba)."""

    def run(args: argparse.Namespace) -> int:
        """Run the command (its module imported now).

        Parameters
        ----------
        args : argparse.Namespace
            The parsed options.

        Returns
        -------
        int
            The exit status.
        """
        import importlib

        return getattr(importlib.import_module(f"pmsmlab.cli.{module}"), name)(args)

    run.__name__ = run.__qualname__ = name
    run.__doc__ = f"""Run :func:`pmsmlab.cli.{module}.{name}`, imported on this call.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    return run


cmd_simulate = _command("commands_run", "cmd_simulate")
cmd_compare = _command("commands_run", "cmd_compare")
cmd_tune = _command("commands_run", "cmd_tune")
cmd_reproduce = _command("commands_sweep", "cmd_reproduce")
cmd_study_switching = _command("commands_sweep", "cmd_study_switching")
cmd_sweep = _command("commands_sweep", "cmd_sweep")
cmd_scenarios = _command("experiment", "cmd_scenarios")


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions and examples as written (they hold line breaks); one-line group
    descriptions and option help wrapped to the terminal."""

    def __init__(self, prog: str) -> None:
        width = min(shutil.get_terminal_size((100, 24)).columns, 100) - 2
        super().__init__(prog, max_help_position=30, width=width)

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return super()._fill_text(text, width, indent)
        return argparse.HelpFormatter._fill_text(self, text, width, indent)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors, exit status 2, and the formatter above."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _simulate(p: argparse.ArgumentParser) -> None:
    options.add_controllers(p, None, several=False, open_loop=True, shown=DEFAULT_CONTROLLER)
    options.add_experiment(p)
    g = options.group(p, "experiment")
    g.add_argument(
        "--from-result",
        metavar="JSON",
        help="repeat the run recorded in a simulation.json (scenario, controller, motors, "
        "inverter), to the bit",
    )
    g.add_argument(
        "--dyno-speed",
        type=float,
        metavar="W",
        help="hold the shaft at W rad/s with a dynamometer, whatever the drive's torque "
        "(it replaces the scenario's load; the CSV gains shaft_torque_Nm)",
    )
    _plant(p)
    options.add_observer(p)
    options.add_execution(p, points=False)
    options.add_output(p, "simulate")
    options.group(p, "output").add_argument(
        "--no-plot", action="store_true", help="skip the PNG figure"
    )
    _pil(p)
    p.set_defaults(func=cmd_simulate, command_parser=p)


def _export(p: argparse.ArgumentParser) -> None:
    from pmsmlab.cli import export

    export.add_options(p)


def _pil(p: argparse.ArgumentParser) -> None:
    from pmsmlab.cli.export import add_pil_option

    add_pil_option(p)


def _plant(p: argparse.ArgumentParser) -> None:
    options.add_plant(p)
    options.add_inverter(p)
    options.add_sensors(p)


def _compare(p: argparse.ArgumentParser) -> None:
    options.add_controllers(p, "pi-1,pi-2,mpc-1", several=True)
    options.add_experiment(p)
    _plant(p)
    options.add_observer(p)
    options.add_execution(p, points=False)
    options.add_output(p, "compare")
    _pil(p)
    from pmsmlab.cli.export import add_cost_options

    add_cost_options(p)
    p.set_defaults(func=cmd_compare)


def _tune(p: argparse.ArgumentParser) -> None:
    from pmsmlab.control.settings import PI_PRESETS, PISettings

    options.add_plant_motor_only(p)
    pi = PISettings()
    g = options.group(p, "design", "the IMC design (defaults: the paper's)")
    g.add_argument(
        "--w-ci", type=float, default=pi.w_ci, help=f"current bandwidth, rad/s [{pi.w_ci:g}]"
    )
    g.add_argument(
        "--w-cw", type=float, default=pi.w_cw, help=f"speed bandwidth, rad/s [{pi.w_cw:g}]"
    )
    g.add_argument(
        "--w-z-factor",
        type=float,
        action="append",
        help="speed zero as a multiple of B_m/J; repeatable ["
        + ", ".join(f"{v:g} ({k.upper()})" for k, v in PI_PRESETS.items())
        + "]",
    )
    g.add_argument(
        "--f-sw", type=float, default=1000.0, metavar="HZ", help="control rate, Hz [1000]"
    )
    options.group(p, "output").add_argument(
        "--json", action="store_true", help="print JSON instead of a table"
    )
    p.set_defaults(func=cmd_tune)


def _sweep(kind: str, default_ctrl: str) -> Callable[[argparse.ArgumentParser], None]:
    def build(p: argparse.ArgumentParser) -> None:
        options.add_controllers(p, default_ctrl, several=True)
        options.add_sweep(p, kind)
        options.add_experiment(p, scenario=False, trip=False)
        _plant(p)
        options.add_observer(p)
        options.add_execution(p)
        options.add_output(p, kind)
        _pil(p)
        p.set_defaults(func=cmd_sweep, kind=kind)

    return build


def _observers(p: argparse.ArgumentParser) -> None:
    from pmsmlab.cli.observers import add_options

    add_options(p)


def _scenarios(p: argparse.ArgumentParser) -> None:
    p.set_defaults(func=cmd_scenarios)


def _motors(p: argparse.ArgumentParser) -> None:
    from pmsmlab.cli.motors import cmd_motors

    p.set_defaults(func=cmd_motors)


def _reproduce(p: argparse.ArgumentParser) -> None:
    g = options.group(p, "experiment")
    g.add_argument(
        "--quick",
        action="store_true",
        help="8 frequencies per sweep, short windows: the whole pipeline, coarse",
    )
    options.add_execution(p, quiet_help="no progress bar or stage lines")
    options.add_output(p, "reproduce", default="out")
    options.group(p, "output").add_argument(
        "--single-file",
        action="store_true",
        help="embed the figures in DIR/report.html (data: URIs): one file to mail",
    )
    p.set_defaults(func=cmd_reproduce)


def _study(p: argparse.ArgumentParser) -> None:
    studies = p.add_subparsers(
        dest="study", required=True, parser_class=_Parser, metavar="STUDY", title="studies"
    )
    help_, description, _ = texts.COMMANDS["switching-frequency"]
    q = studies.add_parser(
        "switching-frequency",
        prog="pmsmlab study switching-frequency",
        help=help_,
        usage="pmsmlab study switching-frequency [options]",
        description=description,
        epilog=texts.epilog("switching-frequency"),
    )
    _switching(q)


def _switching(p: argparse.ArgumentParser) -> None:
    from pmsmlab.analysis.switching_design import StudySettings

    d = StudySettings()
    fsw = ",".join(f"{f:g}" for f in d.f_sw)
    g = options.group(p, "controller")
    g.add_argument(
        "--controllers",
        default=",".join(d.controllers),
        metavar="LIST",
        help=f"comma list of pi-1, pi-2, mpc-1, mpc-2 [{','.join(d.controllers)}]",
    )
    g.add_argument(
        "--tunings",
        default=",".join(d.tunings),
        help="held (the paper's gains) and/or redesigned (scaled with the rate) "
        f"[{','.join(d.tunings)}]",
    )
    g = options.group(p, "experiment")
    g.add_argument("--fsw", default=fsw, metavar="LIST", help=f"switching frequencies, Hz [{fsw}]")
    g.add_argument(
        "--t-end",
        type=float,
        default=d.t_end,
        metavar="SECONDS",
        help=f"length of the switched run at 10 rad/s, 20 N m, s [{d.t_end:g}]",
    )
    g.add_argument(
        "--no-bench-check",
        action="store_true",
        help="skip the simulated sweep at ±1 rad/s that checks each small-signal bandwidth",
    )
    options.add_integrator(g, default="exact")
    options.add_plant_motor_only(p)
    options.add_inverter(p, delay=False, modulation=False)
    options.add_execution(
        p,
        workers_help="run the points in this many worker processes [none: in this process, "
        "which is faster for the default study and keeps the step timings off a shared core]",
        serial=False,
        cache=False,
    )
    options.add_output(p, "switching")
    options.group(p, "output").add_argument(
        "--report", action="store_true", help="also write DIR/report.html and .md"
    )
    p.set_defaults(func=cmd_study_switching, command="study switching-frequency")


#: Every command: how its options are built.
BUILDERS: dict[str, Callable[[argparse.ArgumentParser], None]] = {
    "simulate": _simulate,
    "compare": _compare,
    "tune": _tune,
    "stiffness": _sweep("stiffness", "pi-1,pi-2,mpc-1"),
    "bode": _sweep("bode", "pi-1,pi-2,mpc-1,mpc-2"),
    "robustness": robustness.add_options,
    "observers": _observers,
    "scenarios": _scenarios,
    "motors": _motors,
    "envelope": envelope.add_options,
    "export": _export,
    "reproduce": _reproduce,
    "study": _study,
}


def command_of(argv: Sequence[str]) -> str:
    """The command ``argv`` names (its first word that is one), or ``""``.

    Parameters
    ----------
    argv : sequence of str
        The arguments after ``pmsmlab``.
    """
    for word in argv:
        if word in BUILDERS:
            return word
        if not word.startswith("-"):
            return ""
    return ""


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The ``pmsmlab`` parser.

    Parameters
    ----------
    only : str, optional
        Build the options of this command only (``""``: of none, for ``pmsmlab --help``);
        None builds every command's.
    """
    parser = _Parser(
        prog="pmsmlab",
        usage="pmsmlab COMMAND [options]   (pmsmlab COMMAND --help: its options)",
        description=texts.DESCRIPTION + "\n\n" + texts.command_list(BUILDERS),
        epilog=texts.EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"pmsmlab {__version__}")
    sub = parser.add_subparsers(  # listed in the description, one line each
        dest="command", required=True, parser_class=_Parser, metavar="COMMAND", help=SUPPRESS
    )
    for name, build in BUILDERS.items():
        _, description, _ = texts.COMMANDS[name]
        p = sub.add_parser(
            name,
            prog=f"pmsmlab {name}",
            usage=f"pmsmlab {name} {'STUDY ' if name == 'study' else ''}[options]",
            description=description,
            epilog=texts.epilog(name),
        )
        if only is None or only == name:
            build(p)
    return parser
