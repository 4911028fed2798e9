"""Engine throughput and start-up time.

Run: ``.venv/bin/python benchmarks/bench_engine.py [--repeats 5]``

1. Simulated seconds per wall second on 3 s of the tracking scenario, switched and average
   modulation, with every registered controller in the loop (median of ``--repeats`` runs,
   after one warm-up run that also fills the numba cache).
2. Wall time of a fresh ``pmsmlab simulate`` process on the same scenario (writing CSV,
   JSON and PNG), median of ``--repeats``, with a warm numba cache.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import SimulationParams

#: The paper's controllers (mpc-1d/2d are meant for --delay).
CONTROLLERS = ("open-loop", "pi-1", "pi-2", "mpc-1", "mpc-2")


def throughput(controller: str, modulation: str, repeats: int) -> float:
    sc = tracking()
    sim = SimulationParams(modulation=modulation)
    simulate(make_controller(controller), sc, sim=sim)  # warm-up / compile
    times = []
    for _ in range(repeats):
        ctrl = make_controller(controller)
        t0 = time.perf_counter()
        simulate(ctrl, sc, sim=sim)
        times.append(time.perf_counter() - t0)
    return sc.t_end / statistics.median(times)


def startup(controller: str, repeats: int) -> float:
    exe = Path(sys.executable).with_name("pmsmlab")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pmsmlab.cli.main"]
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats + 1):
            t0 = time.perf_counter()
            subprocess.run(cmd + ["simulate", "--scenario", "tracking", "--controller",
                                  controller, "--out", tmp], check=True,
                           stdout=subprocess.DEVNULL)
            if i:  # the first run may fill caches
                times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"engine throughput, 3 s tracking scenario, median of {args.repeats} runs")
    print(f"{'controller':<12} {'switched':>14} {'average':>14}   (simulated s / wall s)")
    for name in CONTROLLERS:
        sw = throughput(name, "switched", args.repeats)
        av = throughput(name, "average", args.repeats)
        print(f"{name:<12} {sw:14.1f} {av:14.1f}")
    print(f"\nfresh `pmsmlab simulate` process (3 s tracking, switched, CSV+JSON+PNG), "
          f"median of {args.repeats}")
    for name in CONTROLLERS:
        print(f"{name:<12} {startup(name, args.repeats):8.2f} s wall")


if __name__ == "__main__":
    main()
