"""The Cortex-M4F cost table of docs/results.md: flash, RAM, cycles per step.

Run: ``.venv/bin/python benchmarks/export_cost.py [--clock-mhz 168] [--stride 10]
[--scenario tracking|large-step] [--controllers pi-1,...] [--precisions single,double]``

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
from pmsmlab.engine.scenario import large_step, tracking
from pmsmlab.export.cost import measure_cost, record_inputs
from pmsmlab.export.generate import render
from pmsmlab.params import SalientMotorParams

DEFAULT = "pi-1,pi-2,mpc-1,mpc-2,mpc-1d,mpc-1c"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default=DEFAULT)
    ap.add_argument("--precisions", default="single,double")
    ap.add_argument("--clock-mhz", type=float, default=168.0)
    ap.add_argument("--stride", type=int, default=10)
    ap.add_argument("--scenario", choices=("tracking", "large-step"), default="tracking")
    args = ap.parse_args()
    print(
        "| controller | precision | cycles median | cycles worst | period % (worst) | "
        "flash B | RAM B | stack B | QP iterations (max) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in args.controllers.split(","):
        for precision in args.precisions.split(","):
            inverter = InverterParams(delay=name.endswith("d"))
            # PI-2 with MTPA: on a salient motor (L_q > L_d); the others on the paper's
            motor = SalientMotorParams(L_d=0.03, L_q=0.05) if name == "pi-2" else None
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                # off the paper's motor the defaults are the round limit and field
                # weakening, which have no C template yet: the paper's settings
                paper = {"v_max": 200.0, "i_q_max": 20.0, "fw": "off", "feedforward": False}
                ctrl = make_controller(name, motor, inverter, **(paper if motor else {}))
            export = render(ctrl, inverter, precision)
            scenario = tracking() if args.scenario == "tracking" else large_step()
            t0 = time.perf_counter()
            rows = record_inputs(ctrl, export, scenario, motor=motor, inverter=inverter)
            c = measure_cost(export, rows, inverter.T_s, args.clock_mhz, args.stride)
            note = f"{name}{' (salient motor)' if motor else ''}"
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
