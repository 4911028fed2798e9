"""The ``pmsmlab`` argument parser: every subcommand and its option groups.

Each subcommand's ``func`` is a ``cmd_*`` function of :mod:`pmsmlab.cli.commands_run` or
:mod:`pmsmlab.cli.commands_sweep`; :func:`pmsmlab.cli.main.main` parses and dispatches.
"""

from __future__ import annotations

import argparse

from pmsmlab import __version__
from pmsmlab.cli import experiment
from pmsmlab.cli.commands_run import cmd_compare, cmd_simulate, cmd_tune
from pmsmlab.cli.commands_sweep import cmd_reproduce, cmd_study_switching, cmd_sweep

#: The first line of the ``pmsmlab --help`` text.
DESCRIPTION = "The ``pmsmlab`` command: a thin layer over the Python API."


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_plant_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--motor",
        metavar="FILE",
        help="motor parameters (TOML; L, L_m or L_d, L_q) [paper Table I]",
    )
    experiment.add_plant_motor_option(p)
    _add_inverter_options(p)
    p.add_argument(
        "--mechanics",
        metavar="FILE",
        help="two-mass shaft (TOML, [mechanics] "
        "J_L, B_L, K_sh, D_sh; the motor file's J, B_m are the motor side) [rigid]",
    )
    p.add_argument(
        "--delay",
        nargs="?",
        const=1,
        type=float,
        metavar="N",
        help="computation delay, whole periods (--delay alone: 1) [0]",
    )
    p.add_argument(
        "--dead-time", type=float, metavar="SECONDS", help="inverter dead time, s (< T_s/4) [0]"
    )
    p.add_argument(
        "--v-drop",
        type=float,
        dest="V_0",
        metavar="VOLTS",
        help="threshold drop of each conducting device, V [0]",
    )
    p.add_argument(
        "--r-on",
        type=float,
        metavar="OHMS",
        help="on-state resistance of each conducting device, Ω [0]",
    )
    _add_sensor_options(p)
    _add_python_loop(p)


def _add_python_loop(p: argparse.ArgumentParser) -> None:
    if "--python-loop" in p._option_string_actions:  # sweeps get it twice (plant, executor)
        return
    p.add_argument(
        "--python-loop",
        action="store_true",
        help="run the control loop in Python even for a controller with a compiled loop "
        "(same numbers; for checking) [compiled where possible]",
    )


def _add_integrator_option(p: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--integrator``; ``default`` None: the settings' default (rk4 or the environment)."""
    p.add_argument(
        "--integrator",
        choices=("rk4", "exact"),
        default=default,
        help="interval integrator of the plant: rk4 (sub-steps of h_max) or exact (closed-form "
        "currents, Gauss collocation of the shaft; salient or two-mass plants stay on rk4) "
        f"[{default or 'rk4, or $PMSMLAB_INTEGRATOR'}]",
    )


def _add_inverter_options(p: argparse.ArgumentParser) -> None:
    """The inverter file, its model and the DC-link voltage (shared with ``robustness``)."""
    p.add_argument("--inverter", metavar="FILE", help="inverter parameters (TOML)")
    p.add_argument(
        "--modulation",
        choices=("switched", "average"),
        default="switched",
        help="inverter model [switched]",
    )
    p.add_argument("--v-dc", type=float, help="DC-link voltage, V [540]")


def _add_sensor_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("sensors (defaults: ideal)")
    g.add_argument("--sensors", metavar="FILE", help="sensor parameters (TOML, [sensors])")
    g.add_argument(
        "--encoder-lines",
        type=int,
        dest="N_lines",
        metavar="N",
        help="encoder lines, quadrature-counted [ideal]",
    )
    g.add_argument(
        "--speed-filter",
        type=float,
        dest="tau_w",
        metavar="SECONDS",
        help="low-pass time constant on the measured speed, s [none]",
    )
    g.add_argument(
        "--adc-bits", type=int, metavar="BITS", help="current ADC resolution, bits [ideal]"
    )
    g.add_argument(
        "--adc-range",
        type=float,
        dest="I_range",
        metavar="AMPS",
        help="current ADC full scale ±AMPS [50]",
    )
    g.add_argument(
        "--current-noise",
        type=float,
        dest="sigma_i",
        metavar="AMPS",
        help="Gaussian noise on each current sensor, A rms [0]",
    )
    g.add_argument("--seed", type=int, metavar="N", help="seed of the sensor noise [0]")


def build_parser() -> argparse.ArgumentParser:
    from pmsmlab.cli import export as export_cli
    from pmsmlab.control import registry
    from pmsmlab.control.settings import PI_PRESETS, PISettings

    parser = _Parser(prog="pmsmlab", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"pmsmlab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("simulate", help="run a scenario with one controller")
    p.add_argument("--scenario", default="tracking", help=experiment.scenario_help())
    p.add_argument(
        "--controller",
        default="open-loop",
        help=f"{' | '.join(registry.names())} | FILE.py:FACTORY | "
        "package.module:FACTORY [open-loop]",
    )
    p.add_argument(
        "--from-result",
        metavar="JSON",
        help="repeat the run recorded in a "
        "simulation.json (scenario, controller, motors, inverter), to the bit",
    )
    p.add_argument("--out", default="out/simulate", help="output folder [out/simulate]")
    _add_force(p)
    p.add_argument("--t-end", type=float, help="duration, s [scenario's]")
    p.add_argument("--i-trip", type=float, help="current trip limit, A [200]")
    _add_integrator_option(p)
    p.add_argument("--no-plot", action="store_true", help="skip the PNG figure")
    _add_plant_options(p)
    _add_controller_options(p, open_loop=True)
    export_cli.add_pil_option(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "compare",
        help="run several controllers on one scenario, overlay them and tabulate figures of merit",
    )
    p.add_argument("--scenario", default="tracking", help=experiment.scenario_help())
    p.add_argument("--controllers", default="pi-1,pi-2,mpc-1", help="comma list [pi-1,pi-2,mpc-1]")
    p.add_argument("--out", default="out/compare", help="output folder [out/compare]")
    _add_force(p)
    p.add_argument("--t-end", type=float, help="duration, s [scenario's]")
    _add_plant_options(p)
    _add_controller_options(p)
    p.add_argument("--i-trip", type=float, help="current trip limit, A [200]")
    _add_integrator_option(p)
    export_cli.add_pil_option(p)
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("tune", help="IMC design of the PI loops (Table II)")
    p.add_argument("--motor", metavar="FILE", help="motor parameters (TOML) [paper Table I]")
    pi = PISettings()
    p.add_argument(
        "--w-ci", type=float, default=pi.w_ci, help=f"current bandwidth, rad/s [{pi.w_ci:g}]"
    )
    p.add_argument(
        "--w-cw", type=float, default=pi.w_cw, help=f"speed bandwidth, rad/s [{pi.w_cw:g}]"
    )
    p.add_argument(
        "--w-z-factor",
        type=float,
        action="append",
        help="speed zero as a multiple of B_m/J; repeatable ["
        + ", ".join(f"{v:g} ({k.upper()})" for k, v in PI_PRESETS.items())
        + "]",
    )
    p.add_argument("--f-sw", type=float, default=1000.0, help="control rate, Hz [1000]")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=cmd_tune)

    for kind, help_, default_ctrl in (
        (
            "stiffness",
            "dynamic stiffness sweep: sinusoidal load torque (Figs. 6-8)",
            "pi-1,pi-2,mpc-1",
        ),
        (
            "bode",
            "closed-loop speed Bode sweep: sinusoidal speed reference (Figs. 9-12)",
            "pi-1,pi-2,mpc-1,mpc-2",
        ),
    ):
        p = sub.add_parser(kind, help=help_)
        _add_sweep_options(p, kind, default_ctrl)
        _add_plant_options(p)
        _add_controller_options(p)
        export_cli.add_pil_option(p)
        p.set_defaults(func=cmd_sweep, kind=kind)

    from pmsmlab.cli import robustness

    robustness.add_parser(sub)
    export_cli.add_parser(sub)

    p = sub.add_parser("scenarios", help="list the scenarios shipped with pmsmlab")
    p.set_defaults(func=experiment.cmd_scenarios)

    p = sub.add_parser(
        "reproduce",
        help="every experiment of the paper, its figures, the claims table and DIR/report.html",
    )
    p.add_argument("--out", default="out", help="output folder [out]")
    _add_force(p)
    p.add_argument(
        "--quick",
        action="store_true",
        help="8 frequencies per sweep, short windows: a smoke test in seconds",
    )
    p.add_argument(
        "--single-file",
        action="store_true",
        help="embed the figures in DIR/report.html (data: URIs): one file to mail",
    )
    _add_executor_options(p, quiet_help="no progress bar or stage lines")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("study", help="studies beyond the paper (switching-frequency)")
    studies = p.add_subparsers(dest="study", required=True, parser_class=_Parser)
    _add_switching_parser(studies)
    return parser


def _add_switching_parser(studies) -> None:
    from pmsmlab.analysis.switching import StudySettings

    d = StudySettings()
    p = studies.add_parser(
        "switching-frequency",
        help="each controller against the "
        "switching frequency (= control rate): bandwidth, stiffness, "
        "ripple, loss proxy, computation budget",
    )
    fsw = ",".join(f"{f:g}" for f in d.f_sw)
    p.add_argument("--fsw", default=fsw, help=f"comma list of switching frequencies, Hz [{fsw}]")
    p.add_argument(
        "--controllers",
        default=",".join(d.controllers),
        help=f"comma list of pi-1, pi-2, mpc-1, mpc-2 [{','.join(d.controllers)}]",
    )
    p.add_argument(
        "--tunings",
        default=",".join(d.tunings),
        help="held (the paper's gains) and/or redesigned (scaled with the rate) [held,redesigned]",
    )
    p.add_argument(
        "--t-end",
        type=float,
        default=d.t_end,
        help=f"length of the switched run at 10 rad/s, 20 N m, s [{d.t_end:g}]",
    )
    p.add_argument("--v-dc", type=float, help="DC-link voltage, V [540]")
    p.add_argument("--motor", metavar="FILE", help="motor parameters (TOML) [paper Table I]")
    p.add_argument("--out", default="out/switching", help="output folder [out/switching]")
    _add_force(p)
    p.add_argument("--report", action="store_true", help="also write DIR/report.html and .md")
    p.add_argument(
        "--dask",
        metavar="ADDR",
        help="run the points on a Dask cluster: tcp://host:8786, or 'local' for a local cluster",
    )
    p.add_argument(
        "--workers",
        type=int,
        help="run the points in this many worker "
        "processes [none: in this process, which is faster for the default study "
        "and keeps the step timings off a shared core]",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_python_loop(p)
    _add_integrator_option(p, default="exact")
    p.set_defaults(func=cmd_study_switching, command="study switching-frequency")


def _add_sweep_options(p: argparse.ArgumentParser, kind: str, default_ctrl: str) -> None:
    from pmsmlab.analysis.sweep_settings import DEFAULTS

    d = DEFAULTS[kind]
    unit = "N m" if kind == "stiffness" else "rad/s"
    p.add_argument("--controllers", default=default_ctrl, help=f"comma list [{default_ctrl}]")
    _add_integrator_option(p)
    p.add_argument(
        "--scenario",
        help="operating point as a scenario (name or FILE.toml): "
        "run from rest, its final reference and load held [--speed, --load]",
    )
    p.add_argument("--out", default=f"out/{kind}-sweep", help=f"output folder [out/{kind}-sweep]")
    _add_force(p)
    p.add_argument("--fmin", type=float, default=2.0, help="lowest frequency, Hz [2]")
    p.add_argument("--fmax", type=float, help="highest frequency, Hz [200]")
    p.add_argument("--points", type=int, default=30, help="log-spaced frequencies [30]")
    p.add_argument("--amplitude", type=float, help=f"sine amplitude, {unit} [{d['amplitude']:g}]")
    p.add_argument("--speed", type=float, help=f"operating speed, rad/s [{d['w_m']:g}]")
    p.add_argument("--load", type=float, help=f"constant load torque, N m [{d['T_L']:g}]")
    p.add_argument(
        "--window-periods",
        type=int,
        default=4,
        help="whole periods in the estimation window (at least 0.1 s) [4]",
    )
    p.add_argument(
        "--settle-max",
        type=float,
        default=5.0,
        help="longest settling stretch per frequency, s [5]",
    )
    p.add_argument(
        "--save-traces",
        metavar="F",
        help="comma list of frequencies (Hz) whose "
        "time traces are written to OUT/traces (e.g. 10,15)",
    )
    _add_executor_options(p, quiet_help="no progress bar")


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--force",
        action="store_true",
        help="replace the results of another run "
        "in --out (its files are removed first; the point cache is kept)",
    )


def _add_executor_options(p: argparse.ArgumentParser, quiet_help: str) -> None:
    """Where sweep points run, and the point cache."""
    _add_python_loop(p)
    p.add_argument(
        "--dask",
        metavar="ADDR",
        help="run sweep points on a Dask cluster: tcp://host:8786, or 'local' for a local cluster",
    )
    p.add_argument(
        "--dask-timeout",
        type=float,
        metavar="S",
        help="bound on connecting to the Dask scheduler and its handshake, s [15]",
    )
    p.add_argument("--workers", type=int, help="worker processes [all cores]")
    p.add_argument("--serial", action="store_true", help="run points in this process")
    p.add_argument("--no-cache", action="store_true", help="do not read or write OUT/.cache")
    p.add_argument("--quiet", action="store_true", help=quiet_help)


def _add_controller_options(p: argparse.ArgumentParser, open_loop: bool = False) -> None:
    from pmsmlab.cli.controller_options import add_arguments

    add_arguments(p, open_loop=open_loop)
