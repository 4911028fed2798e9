"""The option groups the ``pmsmlab`` subcommands share: plant, inverter, sensors, controller,
experiment, sweep, execution and output.

Each ``add_*`` function adds one titled group to a subcommand's parser. Defaults shown in
``[brackets]`` come from the dataclass that owns them (the settings classes of
:mod:`pmsmlab.control.settings`, the sweep and study settings); nothing here imports a
simulation module, so ``--help`` and argument errors answer at once.
"""

from __future__ import annotations

import argparse

#: The controller ``simulate`` runs when ``--controller`` is not given (a closed loop).
DEFAULT_CONTROLLER = "pi-1"

#: The home of user runs: every command but ``reproduce`` writes ``runs/<command>`` by default
#: (``reproduce`` writes the reproduction folder ``out``).
RUNS = "runs"


def default_out(command: str) -> str:
    """The default ``--out`` of ``command``: ``runs/<command>``.

    Parameters
    ----------
    command : str
        The subcommand's name (``simulate``, ``stiffness``, ``switching``...).
    """
    return f"{RUNS}/{command}"


def group(p: argparse.ArgumentParser, title: str, description: str | None = None):
    """The option group ``title`` of ``p``, created on first use (several helpers add to it).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    title : str
        The group's title in ``--help``.
    description : str, optional
        One line under the title.
    """
    for g in p._action_groups:
        if g.title == title:
            return g
    return p.add_argument_group(title, description)


#: Help text of every ``--motor`` option.
MOTOR_HELP = (
    "motor: a shipped NAME (pmsmlab motors) or a TOML file, [motor] table: L, L_m (surface) "
    "or L_d, L_q (interior), R, J, B_m, P, k_e, T_L_nom, I_max [paper Table I]"
)


def add_plant(p: argparse.ArgumentParser, motor_help: str | None = None) -> None:
    """``--motor``, ``--plant-motor``, ``--mechanics``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    motor_help : str, optional
        Another help text for ``--motor``.
    """
    g = group(p, "plant", "the motor and the shaft (defaults: the paper's Table I, rigid)")
    g.add_argument("--motor", metavar="NAME|FILE", help=motor_help or MOTOR_HELP)
    g.add_argument(
        "--plant-motor",
        metavar="NAME|FILE",
        help="motor of the simulated plant (a shipped NAME or a TOML file); the controllers "
        "are designed from --motor [the same as --motor]",
    )
    g.add_argument(
        "--mechanics",
        metavar="FILE",
        help="two-mass shaft, TOML [mechanics] table: J_L, B_L, K_sh, D_sh (the motor "
        "file's J, B_m are the motor side) [rigid]",
    )


def add_plant_motor_only(p: argparse.ArgumentParser) -> None:
    """``--motor`` alone (the design motor of ``tune`` and the studies).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    g = group(p, "plant", "the motor (default: the paper's Table I)")
    g.add_argument("--motor", metavar="NAME|FILE", help=MOTOR_HELP)


def add_inverter(p: argparse.ArgumentParser, delay: bool = True, modulation: bool = True) -> None:
    """The inverter file, its model, the DC link, and (``delay``) the delay, dead time and
    device drops.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    delay : bool
        Add ``--delay``, ``--dead-time``, ``--v-drop``, ``--r-on``.
    modulation : bool
        Add ``--inverter FILE`` and ``--modulation`` (the switching study has only
        ``--v-dc``).
    """
    g = group(p, "inverter", "two-level inverter with SVM (defaults: 540 V, 1 kHz, ideal)")
    if modulation:
        g.add_argument(
            "--inverter", metavar="FILE", help="inverter parameters, TOML [inverter] table"
        )
        g.add_argument(
            "--modulation",
            choices=("switched", "average"),
            default="switched",
            help="switched (the real switching instants) or average (the period's mean "
            "voltage) [switched]",
        )
    g.add_argument("--v-dc", type=float, metavar="VOLTS", help="DC-link voltage, V [540]")
    if modulation:
        g.add_argument(
            "--k-u",
            type=float,
            dest="k_u",
            metavar="K",
            help="voltage utilization: the controllers' limit |v| <= K V_dc/sqrt3, in "
            "(0, 2/sqrt3] (the paper's motor keeps its ±200 V per axis) [0.95]",
        )
    if not delay:
        return
    g.add_argument(
        "--delay",
        nargs="?",
        const=1,
        type=float,
        metavar="N",
        help="computation delay, whole periods (--delay alone: 1) [0]",
    )
    g.add_argument(
        "--dead-time", type=float, metavar="SECONDS", help="inverter dead time, s (< T_s/4) [0]"
    )
    g.add_argument(
        "--v-drop",
        type=float,
        dest="V_0",
        metavar="VOLTS",
        help="threshold drop of each conducting device, V [0]",
    )
    g.add_argument(
        "--r-on",
        type=float,
        metavar="OHMS",
        help="on-state resistance of each conducting device, Ω [0]",
    )


def add_sensors(p: argparse.ArgumentParser) -> None:
    """The sensor file and the sensor options (which override the file's values).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    g = group(p, "sensors", "what the controller measures (defaults: ideal)")
    g.add_argument("--sensors", metavar="FILE", help="sensor parameters, TOML [sensors] table")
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


#: The ``--observer`` kinds (an ``[observer]`` file gives ``encoder`` too, and settings).
OBSERVERS = ("ortega", "reduced-order", "injection")


def add_observer(p: argparse.ArgumentParser) -> None:
    """``--observer NAME|FILE``: an observer between the sensors and the controller.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    """
    g = group(p, "observer", "sensorless: what the controller sees of the angle and speed")
    g.add_argument(
        "--observer",
        metavar="NAME|FILE",
        help=f"{'|'.join(OBSERVERS)}, or a TOML file's [observer] table (kind and the "
        "observer's settings): the controller sees the estimated angle and speed [none: "
        "the sensors']",
    )


def add_controllers(
    p: argparse.ArgumentParser,
    default: str | None,
    several: bool,
    open_loop: bool = False,
    shown: str | None = None,
) -> None:
    """``--controller`` (one) or ``--controllers`` (a comma list), ``--controller-file`` and
    the flags generated from the settings dataclasses.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    default : str or None
        The default controller(s).
    several : bool
        ``--controllers LIST`` instead of ``--controller NAME``.
    open_loop : bool
        Offer the open-loop source and its options (``simulate``).
    shown : str, optional
        The default as ``--help`` shows it (``simulate``: None stands for pi-1).
    """
    from pmsmlab.cli.controller_options import add_arguments
    from pmsmlab.control.settings import BUILTIN_SETTINGS

    names = [n for n in BUILTIN_SETTINGS if open_loop or n != "open-loop"]
    g = group(
        p,
        "controller",
        "the built-in controllers, or your own: FILE.py:FACTORY or package.module:FACTORY "
        "(docs/extending.md); the settings below default to the paper's",
    )
    if several:
        g.add_argument(
            "--controllers",
            default=default,
            metavar="LIST",
            help=f"comma list of {', '.join(names)}, or references [{default}]",
        )
    else:
        g.add_argument(
            "--controller",
            default=default,
            metavar="NAME",
            help=f"{' | '.join(names)} | FILE.py:FACTORY | package.module:FACTORY "
            f"[{shown or default}]",
        )
    add_arguments(g, open_loop=open_loop)


def add_experiment(
    p: argparse.ArgumentParser,
    scenario: bool = True,
    trip: bool = True,
    integrator: str | None = None,
) -> None:
    """``--scenario``, ``--t-end``, ``--i-trip`` and ``--integrator``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    scenario : bool
        Add ``--scenario`` and ``--t-end``.
    trip : bool
        Add ``--i-trip``.
    integrator : str, optional
        The default of ``--integrator`` (None: the simulation settings' default).
    """
    g = group(p, "experiment")
    if scenario:
        g.add_argument(
            "--scenario",
            default="tracking",
            metavar="NAME|FILE",
            help="a shipped scenario (pmsmlab scenarios lists them) or your FILE.toml [tracking]",
        )
        g.add_argument("--t-end", type=float, metavar="SECONDS", help="duration, s [scenario's]")
    if trip:
        g.add_argument(
            "--i-trip", type=float, metavar="AMPS", help="current trip limit |i_dq|, A [200]"
        )
    add_integrator(g, integrator)


def add_integrator(g, default: str | None = None) -> None:
    """``--integrator``; ``default`` None: the settings' default (exact or the environment).

    Parameters
    ----------
    g : argparse group or parser
        Where to add it.
    default : str, optional
        The command's default.
    """
    g.add_argument(
        "--integrator",
        choices=("rk4", "exact"),
        default=default,
        help="interval integrator of the plant: exact (closed-form currents, Gauss collocation "
        "of the shaft, the dynamometer's speed exact; every plant) or rk4 (sub-steps of h_max) "
        f"[{default or 'exact, or $PMSMLAB_INTEGRATOR'}]",
    )


def add_sweep(p: argparse.ArgumentParser, kind: str) -> None:
    """The frequencies, the excitation and the operating point of a ``stiffness`` or
    ``bode`` sweep.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    kind : str
        ``"stiffness"`` or ``"bode"``.
    """
    from pmsmlab.analysis.sweep_settings import DEFAULTS

    d = DEFAULTS[kind]
    unit = "N m" if kind == "stiffness" else "rad/s"
    what = "load torque" if kind == "stiffness" else "speed reference"
    g = group(p, "sweep", f"the sinusoidal {what} and where it is applied")
    g.add_argument(
        "--scenario",
        metavar="NAME|FILE",
        help="operating point as a scenario (name or FILE.toml): run from rest, its final "
        "reference and load held [--speed, --load]",
    )
    g.add_argument("--fmin", type=float, default=2.0, metavar="HZ", help="lowest frequency [2]")
    g.add_argument("--fmax", type=float, metavar="HZ", help="highest frequency [200]")
    g.add_argument("--points", type=int, default=30, help="log-spaced frequencies [30]")
    g.add_argument("--amplitude", type=float, help=f"sine amplitude, {unit} [{d['amplitude']:g}]")
    g.add_argument(
        "--speed", type=float, metavar="RAD_S", help=f"operating speed, rad/s [{d['w_m']:g}]"
    )
    g.add_argument(
        "--load", type=float, metavar="NM", help=f"constant load torque, N m [{d['T_L']:g}]"
    )
    g.add_argument(
        "--window-periods",
        type=int,
        default=4,
        metavar="N",
        help="whole periods in the estimation window (at least 0.1 s) [4]",
    )
    g.add_argument(
        "--settle-max",
        type=float,
        default=5.0,
        metavar="SECONDS",
        help="longest settling stretch per frequency, s [5]",
    )
    g.add_argument(
        "--save-traces",
        metavar="F",
        help="comma list of frequencies (Hz) whose time traces are written to DIR/traces "
        "(e.g. 10,15)",
    )


def add_execution(
    p: argparse.ArgumentParser,
    points: bool = True,
    quiet_help: str = "no progress bar",
    workers_help: str = "worker processes [all cores]",
    serial: bool = True,
    cache: bool = True,
) -> None:
    """Where the work runs: ``--python-loop`` and (``points``) the point executors, the point
    cache and ``--quiet``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    points : bool
        Add the executor options (``--workers``, ``--dask``...).
    quiet_help : str
        Help of ``--quiet``.
    workers_help : str
        Help of ``--workers``.
    serial : bool
        Add ``--serial``.
    cache : bool
        Add ``--no-cache`` (the point cache in ``DIR/.cache``).
    """
    g = group(p, "execution", "how the work runs (the numbers do not depend on it)")
    g.add_argument(
        "--python-loop",
        action="store_true",
        help="run the control loop in Python even for a controller with a compiled loop "
        "(same numbers; for checking) [compiled where possible]",
    )
    if not points:
        return
    g.add_argument("--workers", type=int, metavar="N", help=workers_help)
    if serial:
        g.add_argument("--serial", action="store_true", help="run the points in this process")
    g.add_argument(
        "--dask",
        metavar="ADDR",
        help="run the points on a Dask cluster: tcp://host:8786, or 'local' for a local cluster",
    )
    g.add_argument(
        "--dask-timeout",
        type=float,
        metavar="SECONDS",
        help="bound on connecting to the Dask scheduler and its handshake, s [15]",
    )
    if cache:
        g.add_argument("--no-cache", action="store_true", help="do not read or write DIR/.cache")
    g.add_argument("--quiet", action="store_true", help=quiet_help)


def add_output(p: argparse.ArgumentParser, command: str, default: str | None = None) -> None:
    """``--out`` (default ``runs/<command>``) and ``--force``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    command : str
        The name of the default folder under ``runs/``.
    default : str, optional
        Another default folder (``reproduce``: ``out``).
    """
    out = default or default_out(command)
    g = group(p, "output")
    g.add_argument(
        "--out",
        default=out,
        metavar="DIR",
        help=f"output folder [{out}]"
        + (
            "" if default else "; a folder inside the reproduction (out/) is refused unless --force"
        ),
    )
    g.add_argument(
        "--force",
        action="store_true",
        help="replace the results of another run in --out (its files are removed first; "
        "the point cache is kept)",
    )
