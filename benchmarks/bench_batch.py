"""Throughput of the batch API over the worker count.

Run: ``.venv/bin/python benchmarks/bench_batch.py [--jobs 16] [--repeats 3]``

``simulate_many`` on ``--jobs`` copies of the 3 s tracking run with MPC-1 (switched,
compiled loop), with 1 worker (in process) and with 2 worker processes; prints the median
wall time and the simulated seconds per wall second of each. The pool's start-up (the
forkserver, about half a second the first time) is inside the first timing, so the median
of ``--repeats`` is shown.
"""

from __future__ import annotations

import argparse
import statistics
import time

from pmsmlab.analysis.batch import Job, simulate_many
from pmsmlab.engine.scenario import tracking


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    sc = tracking()
    jobs = [Job("mpc-1", sc) for _ in range(args.jobs)]
    simulate_many(jobs[:1], workers=1)  # warm the numba cache
    for workers in (1, 2):
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            simulate_many(jobs, workers=workers)
            times.append(time.perf_counter() - t0)
        wall = statistics.median(times)
        print(
            f"workers={workers}: {wall:.2f} s wall for {args.jobs} x {sc.t_end:g} s, "
            f"{args.jobs * sc.t_end / wall:.0f} simulated s per wall s"
        )


if __name__ == "__main__":
    main()
