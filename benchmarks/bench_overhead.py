"""The work ``simulate()`` does outside the compiled loop, per run.

Run: ``.venv/bin/python benchmarks/bench_overhead.py [--controller mpc-1] [--repeats 41]
[--integrator exact] [--fresh] [--profile]``

On the 3 s tracking run, switched (the benchmark run of ``bench_engine.py``), each
``simulate()`` call is timed by the process's CPU time, and so are the calls into the
compiled loop inside it (the engine's chunk runner, wrapped): their difference is the
work outside the loop (argument checks, the plant record, the arrays, the result and its
settings), per run. ``make_controller`` is outside the timer, as in ``bench_engine.py``.
Medians of ``--repeats`` runs after two warm-up runs. The scenario and the simulation
settings are built once and passed to every run, as ``bench_engine.py`` does; ``--fresh``
builds a new (equal) scenario for every run instead, as ``bench_period.py`` does.
``--profile`` prints a cProfile of 50 runs instead (sorted by internal time).

The loop line includes what the compiled loop costs on the run's fresh arrays (first
touch of the phase-current and sample logs); ``bench_period.py``'s "engine loop" runs on
arrays already touched.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import time

from pmsmlab.control.registry import make_controller
from pmsmlab.engine import simulate as engine_simulate
from pmsmlab.engine.scenario import tracking
from pmsmlab.params import SimulationParams


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="mpc-1")
    ap.add_argument("--repeats", type=int, default=41)
    ap.add_argument("--integrator", default="exact", choices=("rk4", "exact"))
    ap.add_argument("--modulation", default="switched", choices=("switched", "average"))
    ap.add_argument("--fresh", action="store_true", help="a new scenario object per run")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    sim = SimulationParams(modulation=args.modulation, integrator=args.integrator)
    sc = tracking()
    inside: list[float] = []
    original = engine_simulate.chunk_runner

    def timed_runner(*a, **kw):
        run = original(*a, **kw)

        def timed(k_from: int, k_to: int) -> tuple[int, int]:
            t0 = time.process_time()
            try:
                return run(k_from, k_to)
            finally:
                inside.append(time.process_time() - t0)

        return timed

    if args.profile:
        engine_simulate.simulate(make_controller(args.controller), sc, sim=sim, progress=False)
        controllers = [make_controller(args.controller) for _ in range(50)]
        prof = cProfile.Profile()
        prof.enable()
        for c in controllers:
            engine_simulate.simulate(c, sc, sim=sim, progress=False)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)
        return
    engine_simulate.chunk_runner = timed_runner
    total, loop = [], []
    try:
        for r in range(args.repeats + 2):
            c = make_controller(args.controller)
            scenario = tracking() if args.fresh else sc
            inside.clear()
            t0 = time.process_time()
            engine_simulate.simulate(c, scenario, sim=sim, progress=False)
            dt = time.process_time() - t0
            if r >= 2:
                total.append(dt)
                loop.append(sum(inside))
    finally:
        engine_simulate.chunk_runner = original
    if not any(loop):
        raise SystemExit(f"{args.controller} did not run the compiled loop")
    outside = [a - b for a, b in zip(total, loop, strict=True)]
    print(
        f"{args.controller}, {args.modulation}, {args.integrator}, 3 s tracking"
        f"{' (a new scenario object per run)' if args.fresh else ''}, CPU, median of {args.repeats}"
    )
    print(f"  simulate(), all of it            {statistics.median(total) * 1e3:8.3f} ms")
    print(f"  inside the compiled loop calls   {statistics.median(loop) * 1e3:8.3f} ms")
    print(
        f"  outside the loop, per run        {statistics.median(outside) * 1e3:8.3f} ms"
        f"  (min {min(outside) * 1e3:.3f})"
    )


if __name__ == "__main__":
    main()
