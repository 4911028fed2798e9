"""The ``pmsmlab export`` command and the ``--pil`` option of the run commands.

``export`` writes a built-in controller as C99 (:mod:`pmsmlab.export.generate`) and, with
``--target cortex-m4f``, cross-compiles it and measures flash, RAM and the cycles of each
step over the inputs of a simulated tracking run (:mod:`pmsmlab.export.cost`). ``--pil``
on ``simulate``, ``compare``, ``stiffness`` and ``bode`` replaces each built-in controller by
its compiled export (:mod:`pmsmlab.export.pil`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from pmsmlab.errors import ParameterError


def add_pil_option(p: argparse.ArgumentParser) -> None:
    """Add ``--pil [double|single]`` to a run command.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    from pmsmlab.cli import options

    options.group(p, "controller").add_argument(
        "--pil",
        nargs="?",
        const="double",
        metavar="PRECISION",
        help="processor-in-the-loop: run each controller's exported C, compiled with the "
        "host's gcc, in place of the Python step (--pil alone: double; or single)",
    )


def pil_names(names: Sequence[str], args: argparse.Namespace) -> list[str]:
    """``names``, each replaced by its PIL reference when ``--pil`` was given.

    Parameters
    ----------
    names : sequence of str
        Controller names of the command.
    args : argparse.Namespace
        The parsed command line.
    """
    precision = getattr(args, "pil", None)
    if precision is None:
        return list(names)
    from pmsmlab.export.generate import check_precision
    from pmsmlab.export.pil import check_exportable, pil_reference

    check_precision(precision, "--pil")
    return [pil_reference(check_exportable(n, "--pil"), precision) for n in names]


def add_cost_options(p: argparse.ArgumentParser) -> None:
    """Add ``--cost TARGET`` (with ``--clock-mhz`` and ``--cycle-stride``) to ``compare``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    from pmsmlab.cli import options

    g = options.group(p, "cost", "what each controller's export costs on a microcontroller")
    g.add_argument(
        "--cost",
        choices=("cortex-m4f",),
        metavar="TARGET",
        help="also export each controller, cross-compile it for TARGET (cortex-m4f) and "
        "count its cycles per step over this comparison's scenario; the table gains "
        "cycles, flash and RAM (cost.csv); precision that of --pil, else single",
    )
    _clock_options(g)


def _clock_options(g: argparse._ArgumentGroup) -> None:
    g.add_argument(
        "--clock-mhz",
        type=float,
        default=168.0,
        metavar="MHZ",
        help="core clock of the target, MHz [168]",
    )
    g.add_argument(
        "--cycle-stride",
        type=int,
        default=10,
        metavar="N",
        help="count the cycles of every N-th step of the run (all steps run) [10]",
    )


def check_cost(names: Sequence[str], args: argparse.Namespace) -> tuple[str, float] | None:
    """``(precision, clock)`` of ``compare --cost``, or None without it; every refusal
    (a controller that cannot be exported, a clock <= 0, a stride < 1, no cross compiler
    or emulator) one line before anything runs.

    Parameters
    ----------
    names : sequence of str
        The controllers compared.
    args : argparse.Namespace
        The parsed command line.
    """
    if getattr(args, "cost", None) is None:
        return None
    from pmsmlab.export.cost import check_clock
    from pmsmlab.export.cross import toolchain
    from pmsmlab.export.emulator import emulator_modules
    from pmsmlab.export.pil import check_exportable

    for n in names:
        check_exportable(n, "--cost")
    clock = check_clock(args.clock_mhz, "--clock-mhz")
    if args.cycle_stride < 1:
        raise ParameterError("--cycle-stride", f"must be >= 1, got {args.cycle_stride}")
    toolchain("gcc")
    emulator_modules()
    return getattr(args, "pil", None) or "single", clock


def compare_costs(names: Sequence[str], args: argparse.Namespace, run: dict) -> str:
    """Measure the cost of each compared controller's export on ``args.cost``
    (:func:`check_cost` passed) over the comparison's scenario, write ``cost.csv`` and
    ``cost.json`` into ``args.out``; returns the table to print and the path.

    Parameters
    ----------
    names : sequence of str
        The controllers (registry names).
    args : argparse.Namespace
        The parsed command line.
    run : dict
        What the comparison ran with: ``motor``, ``inverter``, ``sim``, ``scenario``,
        ``plant_motor``, ``mechanics``, ``sensors`` and ``options`` (controller options),
        and its ``results`` in the order of ``names``: each controller's inputs are read
        from its run (:func:`pmsmlab.export.cost.run_inputs`), not simulated again, except
        after a run with an observer (whose estimates the result does not keep).
    """
    from pathlib import Path

    from pmsmlab.control.registry import make_controller, options_for
    from pmsmlab.export.cost import controller_cost, format_costs, write_cost

    checked = check_cost(names, args)
    assert checked is not None
    precision, clock = checked
    motor, inverter, mechanics = run["motor"], run["inverter"], run["mechanics"]
    design = motor if mechanics is None else mechanics.rigid_equivalent(motor)
    costs = []
    for n, result in zip(names, run["results"], strict=True):
        ctrl = make_controller(n, design, inverter, **options_for(n, run["options"]))
        costs.append(
            controller_cost(
                ctrl,
                inverter,
                precision,
                run["scenario"],
                clock,
                args.cycle_stride,
                result=None if result.estimated is not None else result,
                motor=run["plant_motor"] or motor,
                sim=run["sim"],
                mechanics=mechanics,
                sensors=run["sensors"],
            )
        )
    paths = write_cost(costs, Path(args.out))
    return f"{format_costs(costs)}\ncost per step: {paths[1]}"


def add_options(p: argparse.ArgumentParser) -> None:
    """The options of the ``export`` subcommand.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The ``export`` subcommand's parser.
    """
    from pmsmlab.cli import options

    options.add_controllers(p, None, several=False)
    p._option_string_actions["--controller"].required = True
    g = options.group(p, "export", "the C written and, with --target, its cost")
    g.add_argument(
        "--precision",
        default="double",
        metavar="single|double",
        help="floating-point type of the C [double]",
    )
    g.add_argument(
        "--target",
        choices=("cortex-m4f",),
        help="also cross-compile (arm-none-eabi-gcc -O2, hard float) and count the cycles "
        "of each step in an emulator over a simulated tracking run",
    )
    _clock_options(g)
    g.add_argument(
        "--t-end",
        type=float,
        metavar="SECONDS",
        help="duration of the recorded tracking run, s [3]",
    )
    options.add_plant(p)
    options.add_inverter(p)
    options.add_output(p, "export")
    p.set_defaults(func=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    """Run the ``pmsmlab export`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from pmsmlab.cli.common import EXIT_OK, claimed, controller_options, plant_from_args
    from pmsmlab.control.registry import make_controller
    from pmsmlab.engine.scenario import tracking
    from pmsmlab.export.cost import check_clock, measure_cost, record_inputs, write_cost
    from pmsmlab.export.cross import toolchain
    from pmsmlab.export.generate import check_precision, render, write_export
    from pmsmlab.export.pil import check_exportable

    name = check_exportable(args.controller, "--controller")
    precision = check_precision(args.precision, "--precision")
    clock = check_clock(args.clock_mhz, "--clock-mhz")
    if args.cycle_stride < 1:
        raise ParameterError("--cycle-stride", f"must be >= 1, got {args.cycle_stride}")
    if args.target:
        toolchain("gcc")  # refuse a missing cross compiler before anything is written
        from pmsmlab.export.emulator import emulator_modules

        emulator_modules()  # refuse a missing emulator before anything is written
    motor, inverter, sim = plant_from_args(args)
    options = controller_options(args, [name])
    ctrl = make_controller(name, motor, inverter, **options)
    export = render(ctrl, inverter, precision)
    out = Path(args.out)
    with claimed(args):
        paths = write_export(export, out, extra={"settings": ctrl.describe()})
        if args.target:
            scenario = tracking() if args.t_end is None else tracking(t_end=args.t_end)
            rows = record_inputs(ctrl, export, scenario, motor=motor, inverter=inverter, sim=sim)
            cost = measure_cost(
                export, rows, inverter.T_s, clock, args.cycle_stride, out / args.target
            )
            paths += write_cost(cost, out)
    for path in paths[-3:] if args.target else paths:
        print(path)
    print(f"{export.spec.name} ({precision}): {len(export.files)} C files and export.json in {out}")
    if args.target:
        print(
            f"{args.target} at {clock:g} MHz: {cost.cycles_median:.0f} cycles median, "
            f"{cost.cycles_worst} worst per step ({100 * cost.period_fraction_worst:.2f} % of "
            f"T_s), flash {cost.flash} B, RAM {cost.ram} B + stack {cost.stack} B"
        )
    return EXIT_OK
