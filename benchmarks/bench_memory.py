"""Memory estimates against measurement: the constants behind the refusals of issue 12.

Run: ``.venv/bin/python benchmarks/bench_memory.py``

1. :func:`pmsmlab.engine.simulate.run_bytes` against the peak that ``tracemalloc`` traces
   while ``simulate`` runs (pi-1, tracking scenario, switched).
2. The parent's memory per sweep point (the point dicts built by ``run_sweep`` and their
   JSON copies that ``run_points`` sends), as the difference between sweeps of 1000 and
   5000 frequencies; :data:`pmsmlab.analysis.sweep_settings.POINT_BYTES` must be above it.
"""

from __future__ import annotations

import tracemalloc

import pmsmlab.analysis.sweep as sw
from pmsmlab.analysis.cache import to_jsonable
from pmsmlab.analysis.sweep_settings import POINT_BYTES
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.budget import run_bytes
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate


def simulate_peak(t_end: float) -> tuple[int, int]:
    simulate(make_controller("pi-1"), tracking(t_end=0.01))
    tracemalloc.start()
    res = simulate(make_controller("pi-1"), tracking(t_end=t_end))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak, run_bytes(res.t.size, 7, 0)


class _CapturedError(Exception):
    pass


def points_bytes(n: int) -> int:
    captured: dict = {}

    def capture(fn, points, **kwargs):
        captured["points"] = points
        raise _CapturedError

    real = sw.run_points
    sw.run_points = capture
    settings = sw.SweepSettings(kind="stiffness", frequencies=tuple(sw.log_frequencies(2, 200, n)))
    tracemalloc.start()
    try:
        sw.run_sweep(settings, ["pi-1"], executor="serial", progress=False)
    except _CapturedError:
        pass
    finally:
        sw.run_points = real
    sent = [to_jsonable(p) for p in captured["points"]]
    current, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del sent
    return current


def main() -> None:
    for t_end in (2.0, 10.0):
        peak, est = simulate_peak(t_end)
        print(
            f"simulate {t_end:g} s: traced peak {peak / 2**20:.2f} MiB, run_bytes "
            f"{est / 2**20:.2f} MiB (ratio {peak / est:.2f})"
        )
    a, b = points_bytes(1000), points_bytes(5000)
    per = (b - a) / 4000
    print(f"sweep: {per:.0f} bytes per point in the parent (POINT_BYTES = {POINT_BYTES})")


if __name__ == "__main__":
    main()
