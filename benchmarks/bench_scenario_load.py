"""Cost of a scenario load with ramps or a table (the interpreted kernel).

Run: ``.venv/bin/python benchmarks/bench_scenario_load.py [--repeats 5]``

PI-1, 3 s, switched SVM, on the tracking scenario with its load written (a) as steps (the
compiled kernel) and (b) as the same steps plus a zero ramp (a load callable: the
interpreted kernel). Median of ``--repeats`` runs after one warm-up run.
"""

from __future__ import annotations

import argparse
import statistics
import time

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario_file import parse
from pmsmlab.engine.simulate import simulate


def scenario(ramp: bool):
    load = {"steps": [[1.0, 20.0], [2.0, 30.0]]}
    if ramp:
        load["ramps"] = [[0.5, 0.6, 0.0, 0.0]]
    return parse(
        {
            "scenario": {"name": "bench", "t_end": 3.0},
            "speed_ref": {"steps": [[0.0, 10.0]]},
            "load": load,
        }
    )


def median_time(ramp: bool, repeats: int) -> float:
    sc = scenario(ramp)
    simulate(make_controller("pi-1"), sc)
    times = []
    for _ in range(repeats):
        ctrl = make_controller("pi-1")
        t0 = time.perf_counter()
        simulate(ctrl, sc)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    compiled = median_time(False, args.repeats)
    interpreted = median_time(True, args.repeats)
    print(f"steps only (compiled kernel):      {compiled * 1e3:8.1f} ms per 3 s run")
    print(
        f"steps + ramp (interpreted kernel): {interpreted * 1e3:8.1f} ms per 3 s run "
        f"({interpreted / compiled:.0f}x)"
    )


if __name__ == "__main__":
    main()
