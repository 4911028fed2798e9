"""Wall time of ``pmsmlab robustness``: 1000 draws of three controllers (target: < 60 s).

Run: ``.venv/bin/python benchmarks/bench_robustness.py [--repeats 3] [--draws 1000]
[--delay 0,1] [--check-draws 20] [--modulation switched]``

A fresh ``pmsmlab robustness --no-cache --quiet`` process (pi-1, pi-2, mpc-1; default
ranges), median of ``--repeats`` after one short warm-up run that fills the numba cache.
``--serial`` runs every point in the one process, so that its CPU time (user + system,
printed then) counts all the work: steadier than the wall time on a shared machine (the
workers of a process pool are not children this script can account). ``--profile`` instead times the
pieces of one draw in this process (operating points and linearization, closed loops and
curves, tracking simulations), which says what dominates.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(out: Path, args: argparse.Namespace, draws: int) -> tuple[float, float]:
    exe = Path(sys.executable).with_name("pmsmlab")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pmsmlab.cli.main"]
    cmd += [
        "robustness",
        "--controllers",
        "pi-1,pi-2,mpc-1",
        "--draws",
        str(draws),
        "--delay",
        args.delay,
        "--check-draws",
        str(args.check_draws),
        "--modulation",
        args.modulation,
        "--out",
        str(out),
        "--no-cache",
        "--quiet",
        "--force",
    ]
    if args.serial:
        cmd.append("--serial")
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime


def profile(n: int, modulation: str) -> None:
    import warnings

    from pmsmlab.analysis.robustness_draws import (
        DrawSettings,
        delayed_inverter,
        draw_factors,
        perturbed_motor,
    )
    from pmsmlab.analysis.robustness_points import (
        linear_figures,
        plant_models,
        tracking_figures,
    )
    from pmsmlab.analysis.sweep_settings import log_frequencies
    from pmsmlab.control.registry import make_controller
    from pmsmlab.engine.scenario_refs import resolve_scenario
    from pmsmlab.params import InverterParams, MotorParams, SimulationParams

    warnings.simplefilter("ignore")
    m, inv0 = MotorParams(), InverterParams()
    sc, sim = resolve_scenario("tracking"), SimulationParams(modulation=modulation)
    ops = {"stiffness": [10.0, 20.0], "bode": [5.0, 20.0]}
    freqs = log_frequencies()
    t = {"plant linearization": 0.0, "closed loops and curves": 0.0, "tracking runs": 0.0}
    for f in draw_factors(DrawSettings(draws=n))[1:]:
        plant = perturbed_motor(m, f)
        t0 = time.perf_counter()
        plants = plant_models(plant, inv0, ops)
        t1 = time.perf_counter()
        t["plant linearization"] += t1 - t0
        for d in (0, 1):
            inv = delayed_inverter(inv0, d)
            for name in ("pi-1", "pi-2", "mpc-1"):
                t1 = time.perf_counter()
                linear_figures(make_controller(name, m, inv), plants, d, freqs)
                t2 = time.perf_counter()
                tracking_figures(make_controller(name, m, inv), sc, plant, inv, sim)
                t3 = time.perf_counter()
                t["closed loops and curves"] += t2 - t1
                t["tracking runs"] += t3 - t2
    total = sum(t.values())
    for k, v in t.items():
        print(f"{k}: {1e3 * v / n:.1f} ms per draw ({100 * v / total:.0f} %)")
    print(f"total {1e3 * total / n:.1f} ms per draw (2 delays x 3 controllers), one core")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--draws", type=int, default=1000)
    ap.add_argument("--delay", default="0,1")
    ap.add_argument("--check-draws", type=int, default=20)
    ap.add_argument("--modulation", default="switched")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--serial", action="store_true", help="one process; prints CPU time")
    args = ap.parse_args()
    if args.profile:
        profile(50, args.modulation)
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "rob"
        run(out, args, 2)  # warm-up: the numba cache
        res = [run(out, args, args.draws) for _ in range(args.repeats)]
    walls = [w for w, _ in res]
    cpus = [c for _, c in res]
    cpu = f", median CPU {statistics.median(cpus):.1f} s" if args.serial else ""
    print(
        f"robustness {args.draws} draws x 3 controllers, delays {args.delay}, "
        f"check draws {args.check_draws}, {args.modulation}"
        f"{' --serial' if args.serial else ''}: median "
        f"{statistics.median(walls):.1f} s wall (runs: {', '.join(f'{w:.1f}' for w in walls)}"
        f"){cpu}; target < 60 s"
    )


if __name__ == "__main__":
    main()
