"""The command line's experiment options: scenario references, the plant motor, a run
repeated from its result, and the ``scenarios`` listing.

Controller references (``my_ctrl.py:make``) need nothing here: every place that takes a
controller name resolves them (:mod:`pmsmlab.control.user_controller`).
"""

from __future__ import annotations

import argparse

from pmsmlab.errors import PmsmlabError

#: ``simulate`` options that --from-result takes from the file instead.
#: (The controller flags' destinations come from the settings dataclasses.)
RUN_OPTIONS = (
    "scenario",
    "controller",
    "t_end",
    "dyno_speed",
    "i_trip",
    "integrator",
    "motor",
    "plant_motor",
    "inverter",
    "modulation",
    "v_dc",
    "k_u",
    "delay",
    "controller_file",
    "observer",
)


def run_options() -> tuple[str, ...]:
    """:data:`RUN_OPTIONS` and every controller flag's destination (``w_ci``, ``gam_v``)."""
    from pmsmlab.cli.controller_options import option_specs

    return RUN_OPTIONS + tuple(s.dest for s in option_specs(open_loop=True))


def plant_motor(args: argparse.Namespace):
    """The plant's :class:`~pmsmlab.params.MotorParams` from ``--plant-motor``, or None.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options.
    """
    from pmsmlab.cli.motors import motor_from_args

    path = getattr(args, "plant_motor", None)
    return motor_from_args(path) if path else None


def scenario(args: argparse.Namespace):
    """The scenario ``--scenario`` names (``--t-end`` applied).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options.
    """
    from pmsmlab.engine.scenario_refs import resolve_scenario

    return resolve_scenario(args.scenario, getattr(args, "t_end", None))


def sweep_scenario(args: argparse.Namespace):
    """The sweep's operating point as a scenario, or None (``--speed``/``--load`` then).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options.
    """
    if args.scenario is None:
        return None
    if args.speed is not None or args.load is not None:
        raise PmsmlabError(
            "scenario: give either --scenario or --speed/--load (the "
            "scenario sets the operating point)"
        )
    return scenario(args)


def replay_arguments(args: argparse.Namespace, defaults: argparse.Namespace) -> dict:
    """The run recorded in ``--from-result``, refusing options that would change it.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``simulate`` options.
    defaults : argparse.Namespace
        ``simulate``'s options when none is given.
    """
    from pmsmlab.runs import replay_arguments as read

    given = [n for n in run_options() if getattr(args, n, None) != getattr(defaults, n, None)]
    if given:
        raise PmsmlabError(
            f"from-result: the run is taken from the file; "
            f"--{given[0].replace('_', '-')} cannot be given with it"
        )
    return read(args.from_result)


def cmd_scenarios(args: argparse.Namespace) -> int:
    """Print the shipped scenarios: name, duration, file.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (none used).
    """
    from pmsmlab.engine.scenario_file import load_scenario_file
    from pmsmlab.engine.scenario_refs import builtin_scenarios

    for name, path in builtin_scenarios().items():
        sc = load_scenario_file(path)
        events = (
            f"load events at {', '.join(f'{t:g}' for t in sc.events)} s"
            if sc.events
            else "no load events"
        )
        print(f"{name:<12} t_end {sc.t_end:g} s, {events}   {path}")
    return 0
