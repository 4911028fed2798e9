"""Wall time of the switching-frequency study.

Run: ``.venv/bin/python benchmarks/bench_switching.py [--repeats 3] [--no-bench-check]``

The whole ``pmsmlab study switching-frequency`` at its defaults (six rates, 500 Hz to
16 kHz, PI-1, PI-2 and MPC-1, held and re-designed: 36 points), as a fresh process writing
its CSV, JSON and figures, median of ``--repeats`` runs after one warm-up run that fills
the numba cache; once in-process (the default) and once with ``--workers 2``;
``--no-bench-check`` leaves out the simulated sweep at the bench amplitude. Then, in this
process, where the serial study's time goes: the linearization, the steady switched runs,
the ripple replay, the step-time replay and the bench check of each point.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def command_wall(extra: list[str], repeats: int) -> float:
    times = []
    with tempfile.TemporaryDirectory() as d:
        for i in range(repeats + 1):
            out = Path(d) / f"run{i}"
            t0 = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "pmsmlab.cli.main",
                    "study",
                    "switching-frequency",
                    "--out",
                    str(out),
                    "--quiet",
                    *extra,
                ],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            if i:  # the first run is the warm-up
                times.append(time.perf_counter() - t0)
    return statistics.median(times)


def breakdown(bench: bool) -> dict[str, float]:
    """Seconds spent per stage of :func:`study_point`, summed over the default study run in
    this process (``simulate``: the steady switched runs; ``current_ripple``: their replay;
    ``step_times``: the step-time replay; ``_linear_figures``: linearization, bandwidth
    root and stiffness)."""
    import pmsmlab.engine.simulate as engine
    from pmsmlab.analysis import switching as sw

    spent: dict[str, float] = {}
    targets = [
        (sw, "_linear_figures"),
        (sw, "bench_check"),
        (sw, "step_times"),
        (sw, "current_ripple"),
        (engine, "simulate"),
    ]
    originals = [(mod, name, getattr(mod, name)) for mod, name in targets]
    for mod, name, fn in originals:

        def timed(*a, _fn=fn, _name=name, **k):
            t0 = time.perf_counter()
            try:
                return _fn(*a, **k)
            finally:
                spent[_name] = spent.get(_name, 0.0) + time.perf_counter() - t0

        setattr(mod, name, timed)
    try:
        t0 = time.perf_counter()
        sw.run_study(sw.StudySettings(bench_check=bench), executor="serial", progress=False)
        spent["total"] = time.perf_counter() - t0
    finally:
        for mod, name, fn in originals:
            setattr(mod, name, fn)
    return spent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-bench-check", action="store_true")
    args = ap.parse_args()
    extra = ["--no-bench-check"] if args.no_bench_check else []
    print(f"study, in-process (default): {command_wall(extra, args.repeats):.1f} s wall (median)")
    print(
        f"study, --workers 2:          {command_wall([*extra, '--workers', '2'], args.repeats):.1f}"
        " s wall (median)"
    )
    for k, v in breakdown(not args.no_bench_check).items():
        print(f"  {k:<16} {v:6.2f} s")


if __name__ == "__main__":
    main()
