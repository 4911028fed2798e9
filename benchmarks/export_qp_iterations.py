"""DAQP's worst-case iteration count in the exported constrained MPC (docs/results.md).

Run: ``.venv/bin/python benchmarks/export_qp_iterations.py [--controller mpc-1c]
[--precisions single,double] [--draws 200] [--seed 1]``

The export of ``--controller`` (built on the nominal motor) runs in the loop through the
host build (processor-in-the-loop, the same C and the same DAQP sources as on the target):
first on the ``large-step`` scenario with the nominal plant, then on the 3 s tracking
scenario with each plant of a robustness run (draw 0 nominal, then ``--draws`` plants of
the seeded Latin hypercube of :func:`pmsmlab.analysis.robustness_draws.draw_factors` over
its default ranges: R 0.7-1.3, L 0.8-1.2, k_e 0.9-1.1, J 0.5-3). Prints, per precision and
run, the QP's iterations per step (median, worst, the draw of the worst, and the worst
after the first step, which starts cold with no active set) and the steps whose solve
returned no optimum.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

from pmsmlab.analysis.robustness_draws import DrawSettings, draw_factors, perturbed_motor
from pmsmlab.api import InverterParams, MotorParams, simulate
from pmsmlab.engine.scenario import large_step, tracking
from pmsmlab.export.pil import pil_controller


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="mpc-1c")
    ap.add_argument("--precisions", default="single,double")
    ap.add_argument("--draws", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    nominal = MotorParams()
    inverter = InverterParams(delay=args.controller.endswith("d"))
    factors = draw_factors(DrawSettings(draws=args.draws, seed=args.seed))
    print(
        f"command: benchmarks/export_qp_iterations.py --controller {args.controller} "
        f"--precisions {args.precisions} --draws {args.draws} --seed {args.seed}"
    )
    print(
        "| precision | run | steps | iterations median | iterations worst | worst at | "
        "worst after step 0 | failed |"
    )
    print("|---|---|---:|---:|---:|---|---:|---:|")
    for precision in args.precisions.split(","):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pil = pil_controller(args.controller, nominal, inverter, precision)
        t0 = time.perf_counter()
        r = simulate(pil, large_step(), motor=nominal, inverter=inverter)
        it = pil.qp_iterations
        print(
            f"| {precision} | large-step, nominal plant ({r.status}) | {len(it)} | "
            f"{statistics.median(it):.0f} | {max(it)} | step {it.index(max(it))} | "
            f"{max(it[1:])} | {pil.stats['not_converged']} |",
            flush=True,
        )
        every: list[int] = []
        worst, worst_at, warm, failed, diverged = -1, "", 0, 0, 0
        for i, f in enumerate(factors):
            plant = perturbed_motor(nominal, f)
            r = simulate(pil, tracking(), motor=plant, inverter=inverter)
            diverged += r.status != "ok"
            it = pil.qp_iterations
            every += it
            warm = max(warm, max(it[1:]))
            failed += pil.stats["not_converged"]
            if max(it) > worst:
                fs = ", ".join(f"{k} {v:.3f}" for k, v in f.items())
                worst, worst_at = max(it), f"draw {i} ({fs}), step {it.index(max(it))}"
        print(
            f"| {precision} | tracking on {len(factors)} plants ({diverged} not ok) | "
            f"{len(every)} | {statistics.median(every):.0f} | {worst} | {worst_at} | "
            f"{warm} | {failed} |",
            flush=True,
        )
        print(f"  ({precision}: {time.perf_counter() - t0:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
