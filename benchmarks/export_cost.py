"""The Cortex-M4F cost table of docs/results.md: flash, RAM, cycles per step.

Run: ``.venv/bin/python benchmarks/export_cost.py [--clock-mhz 168] [--stride 10]
[--scenario tracking|large-step|fw-ramp] [--controllers pi-1,...] [--precisions single,double]
[--motor NAME]``

With ``--motor`` (a shipped motor) the controllers take that motor's defaults (on any motor
but the paper's the drive defaults: round voltage limit, voltage-feedback field weakening,
the exact prediction); ``--scenario fw-ramp`` ramps the speed to 2 p.u. over 1 s under 7 N m
(the field weakening active, as in tests/export/test_export_fw.py), 2 s.

For each controller and precision: the export cross-compiled (arm-none-eabi-gcc -O2,
hard float), the inputs of the 3 s tracking run (or the large-step run) recorded from the
Python controller, replayed in order through the compiled step in the emulator; the cycles
of every ``--stride``-th step counted (the cycle model of :mod:`pmsmlab.export.cycles`).
Prints a Markdown table; each row is also what ``pmsmlab export --controller NAME
--precision P --target cortex-m4f --cycle-stride N`` writes to ``cost.csv``.
"""

from __future__ import annotations

import argparse
import time
import warnings

from pmsmlab.api import InverterParams, make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference, large_step, tracking
from pmsmlab.export.cost import measure_cost, record_inputs
from pmsmlab.export.generate import render
from pmsmlab.params import SalientMotorParams
from pmsmlab.params.library import load_motor
from pmsmlab.plant.load import LoadTorque

DEFAULT = "pi-1,pi-2,mpc-1,mpc-2,mpc-1d,mpc-1c"


def fw_ramp(motor, inverter) -> Scenario:
    """The speed reference ramped to 2 p.u. over 1 s (one step per period) under 7 N m."""
    n = int(round(1.0 / inverter.T_s))
    w = 2.0 * motor.w_rated
    steps = tuple((k * inverter.T_s, w * k / n) for k in range(1, n + 1))
    return Scenario(
        name="fw-ramp",
        t_end=2.0,
        speed_ref=SpeedReference(steps=steps),
        load=LoadTorque.step_profile([(0.0, 7.0)]),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default=DEFAULT)
    ap.add_argument("--precisions", default="single,double")
    ap.add_argument("--clock-mhz", type=float, default=168.0)
    ap.add_argument("--stride", type=int, default=10)
    ap.add_argument("--scenario", choices=("tracking", "large-step", "fw-ramp"), default="tracking")
    ap.add_argument("--motor", default=None, help="a shipped motor: its default settings")
    args = ap.parse_args()
    print(
        "| controller | precision | cycles median | cycles worst | period % (worst) | "
        "flash B | RAM B | stack B | QP iterations (max) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in args.controllers.split(","):
        for precision in args.precisions.split(","):
            inverter = InverterParams(delay=name.endswith("d"))
            if args.motor:  # the motor's defaults
                motor = load_motor(args.motor)
                opts = {}
            else:  # PI-2 with MTPA: on a salient motor (L_q > L_d), the paper's settings
                motor = SalientMotorParams(L_d=0.03, L_q=0.05) if name == "pi-2" else None
                paper = {"v_max": 200.0, "i_q_max": 20.0, "fw": "off", "feedforward": False}
                opts = paper if motor else {}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ctrl = make_controller(name, motor, inverter, **opts)
            export = render(ctrl, inverter, precision)
            if args.scenario == "fw-ramp":
                scenario = fw_ramp(motor, inverter)
            else:
                scenario = tracking() if args.scenario == "tracking" else large_step()
            t0 = time.perf_counter()
            rows = record_inputs(ctrl, export, scenario, motor=motor, inverter=inverter)
            c = measure_cost(export, rows, inverter.T_s, args.clock_mhz, args.stride)
            note = f"{name}{' (salient motor)' if motor and not args.motor else ''}"
            print(
                f"| {note} | {precision} | {c.cycles_median:.0f} | {c.cycles_worst} | "
                f"{100 * c.period_fraction_worst:.2f} | {c.flash} | {c.ram} | {c.stack} | "
                f"{c.max_qp_iterations if name.endswith('c') else '-'} |",
                flush=True,
            )
            if c.heap_calls:
                print(f"  {name}: {c.heap_calls} heap calls!")
            _ = time.perf_counter() - t0


if __name__ == "__main__":
    main()
