"""The commands that run single simulations or designs: ``simulate``, ``compare``, ``tune``."""

from __future__ import annotations

import argparse
import json
import sys

from pmsmlab.cli import experiment
from pmsmlab.cli.common import (
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    claimed,
    controller_options,
    mechanics_from_args,
    note,
    observer_from_args,
    plant_from_args,
    sensors_from_args,
)
from pmsmlab.cli.controller_options import flag
from pmsmlab.cli.export import check_cost, compare_costs, pil_names
from pmsmlab.cli.options import DEFAULT_CONTROLLER
from pmsmlab.errors import ParameterError, RunInterrupted, SimulationDiverged
from pmsmlab.params.validation import positive


def cmd_simulate(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab simulate`` command; its figure is drawn by a child process started
    here, before numba is imported (:mod:`pmsmlab.report.figure_process`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.report.figure_process import FigureProcess

    figure = None if args.no_plot else FigureProcess.start()
    try:
        return _simulate(args, figure)
    finally:
        if figure is not None:
            figure.close()


def _simulate(args: argparse.Namespace, figure) -> int:
    from pmsmlab.api import run_simulation
    from pmsmlab.control.registry import parse_names

    defaulted = False
    if args.from_result:
        run = experiment.replay_arguments(args, args.command_parser.parse_args([]))
    else:
        if args.controller is None:  # said once the run is done (an error stays one line)
            args.controller = DEFAULT_CONTROLLER
            defaulted = True
        motor, inverter, sim = plant_from_args(args)
        names = parse_names(args.controller)
        if len(names) != 1:
            raise ParameterError(
                "--controller", f"one controller, got {len(names)} (compare runs several)"
            )
        options = controller_options(args, names)
        if options["replay"] is not None:
            for opt in ("v_d", "v_q"):
                if options[opt] is not None:
                    raise ParameterError(
                        flag(opt),
                        "has no effect with --replay (the file "
                        "gives v_d and v_q); give one or the other",
                    )
        scenario = experiment.scenario(args)
        if args.dyno_speed is not None:
            from pmsmlab.engine.scenario_refs import with_dynamometer

            scenario = with_dynamometer(scenario, args.dyno_speed)
        run = {
            "scenario": scenario,
            "controller": pil_names([args.controller], args)[0],
            "motor": motor,
            "plant_motor": experiment.plant_motor(args),
            "inverter": inverter,
            "sim": sim,
            "mechanics": mechanics_from_args(args),
            "sensors": sensors_from_args(args),
            "observer": observer_from_args(args),
            **options,
        }
    with claimed(args) as od:
        try:
            paths = run_simulation(
                out_dir=args.out, plot=not args.no_plot, report=note, figure=figure, **run
            )
        except SimulationDiverged as exc:
            od.status = "diverged"
            print(f"pmsmlab: {exc} (results up to then written to {args.out})", file=sys.stderr)
            return EXIT_DIVERGED
        except RunInterrupted as exc:
            od.status = "interrupted"
            print(f"pmsmlab: {exc} (the run up to then is written to {args.out})", file=sys.stderr)
            return EXIT_INTERRUPTED
    if defaulted:
        note(f"ran {DEFAULT_CONTROLLER}, the default controller (--controller names another)")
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
    options = controller_options(args, names)
    scenario = experiment.scenario(args)
    plant_motor = experiment.plant_motor(args)
    mechanics = mechanics_from_args(args)
    sensors = sensors_from_args(args)
    observer = observer_from_args(args)
    _warn_unstable(names, options, motor, inverter, scenario, plant_motor)
    check_cost(names, args)  # refuse before anything runs
    with claimed(args) as od:
        res = compare(
            pil_names(names, args),
            scenario,
            args.out,
            motor=motor,
            inverter=inverter,
            sim=sim,
            plant_motor=plant_motor,
            mechanics=mechanics,
            sensors=sensors,
            observer=observer,
            **options,
        )
        if not res.ok:
            od.status = "diverged"
        if args.cost is not None:
            run = dict(motor=motor, inverter=inverter, sim=sim, scenario=res.scenario)
            run |= dict(plant_motor=plant_motor, mechanics=mechanics, sensors=sensors)
            run["results"] = [res.results[n] for n in res.names]
            cost_table = compare_costs(names, args, run | {"options": options})
    print(res.table())
    print(res.limits_table())
    if args.cost is not None:
        print(cost_table)
    print(f"written to {args.out}")
    from pmsmlab.api import report_limiters

    for r in res.results.values():
        name = r.settings["controller"]["name"]
        if r.status == "ok":
            report_limiters(name, r.flags, note)
        else:
            print(f"pmsmlab: {name}: {r.status}", file=sys.stderr)
    return EXIT_OK if res.ok else EXIT_DIVERGED


def _warn_unstable(names, options, motor, inverter, scenario, plant_motor=None) -> None:
    from pmsmlab.api import warn_if_unstable
    from pmsmlab.control.registry import make_controller, options_for

    for name in names:
        ctrl = make_controller(name, motor, inverter, **options_for(name, options))
        warn_if_unstable(ctrl, plant_motor or motor, inverter, scenario)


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
    from pmsmlab.cli.motors import motor_from_args
    from pmsmlab.control.pi_design import design_imc

    motor = motor_from_args(args.motor)
    positive("--f-sw", args.f_sw)
    import warnings

    from pmsmlab.control.defaults import is_paper_motor, zero_ratio
    from pmsmlab.control.pi_design import design_table, design_warnings
    from pmsmlab.control.settings import PI_PRESETS
    from pmsmlab.errors import PmsmlabWarning

    factors = args.w_z_factor or list(PI_PRESETS.values())
    labels = ["PI-1", "PI-2"] if not args.w_z_factor else [f"PI(w_z={f:g}B/J)" for f in factors]
    # the presets off the paper's motor keep the ratio w_z/w_cw of the paper's rule on its motor
    by_ratio = not args.w_z_factor and not is_paper_motor(motor)
    T_s = 1.0 / args.f_sw
    designs = [
        design_imc(
            motor,
            w_ci=args.w_ci,
            w_cw=args.w_cw,
            w_z_factor=f,
            T_s=T_s,
            w_z=zero_ratio(f) * args.w_cw if by_ratio else None,
        )
        for f in factors
    ]
    for lab, d in zip(labels, designs, strict=True):
        for line in design_warnings(motor, d, T_s):
            warnings.warn(f"{lab}: {line}", PmsmlabWarning, stacklevel=2)
    tables = [design_table(d) for d in designs]  # each: speed row, then current rows
    rows = [{**t[0], "loop": f"{lab}_speed"} for lab, t in zip(labels, tables, strict=True)]
    rows += [{**r, "loop": f"PI_{r['loop']}"} for r in tables[0][1:]]
    if args.json:
        print(
            json.dumps(
                {r["loop"]: {k: v for k, v in r.items() if k != "loop"} for r in rows}, indent=2
            )
        )
        return 0
    print(f"{'loop':<22}{'w_z (rad/s)':>13}{'K_p':>11}{'K_i':>11}{'w_c (rad/s)':>13}")
    for r in rows:
        print(
            f"{r['loop']:<22}{r['w_z_rad_s']:13.5g}{r['K_p']:11.4g}{r['K_i']:11.5g}"
            f"{r['w_c_rad_s']:13.4g}"
        )
    print("K_p in A/(rad/s) (speed) or V/A (current); K_i in the same per second.")
    return 0
