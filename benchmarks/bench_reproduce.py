"""Wall time of the whole reproduction, including start-up.

Run: ``.venv/bin/python benchmarks/bench_reproduce.py [--repeats 3] [--quick] [--serial]``

``--serial`` runs every sweep in the one process, so its CPU time (user + system, printed
too) counts all the work: steadier than the wall time on a shared machine.

A fresh ``pmsmlab reproduce --no-cache`` process (Table II, the tracking runs, both sweeps
with traces, the evidence sweeps, claims, report), median of ``--repeats`` after one warm-up
run that fills the numba cache; and one rerun with the cache (points and figures).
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

CPU: list[float] = []


def run(out: Path, *extra: str) -> float:
    exe = Path(sys.executable).with_name("pmsmlab")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pmsmlab.cli.main"]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        cmd + ["reproduce", "--out", str(out), "--quiet", *extra],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="time --quick instead")
    ap.add_argument("--serial", action="store_true", help="run the sweeps in one process")
    args = ap.parse_args()
    q = ("--quick",) if args.quick else ()
    q += ("--serial",) if args.serial else ()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "repro"
        run(out, "--no-cache", *q)  # warm-up
        CPU.clear()
        times = [run(out, "--no-cache", *q) for _ in range(args.repeats)]
        cpu = list(CPU)
        run(out, *q)  # fills DIR/.cache (the --no-cache runs neither read nor write it)
        cached = run(out, *q)
    label = ("reproduce --quick" if args.quick else "reproduce (full)") + (
        " --serial" if args.serial else ""
    )
    print(
        f"{label}, no cache: median {statistics.median(times):.1f} s wall "
        f"(runs: {', '.join(f'{t:.1f}' for t in times)}); target < 60 s"
    )
    if args.serial:
        print(
            f"{label}, no cache: median {statistics.median(cpu):.2f} s CPU "
            f"(runs: {', '.join(f'{c:.2f}' for c in cpu)})"
        )
    print(f"{label}, rerun from the cache: {cached:.1f} s wall")


if __name__ == "__main__":
    main()
