"""Wall time of the whole reproduction, including start-up.

Run: ``.venv/bin/python benchmarks/bench_reproduce.py [--repeats 3] [--quick]``

A fresh ``pmsmlab reproduce --no-cache`` process (Table II, the tracking runs, both sweeps
with traces, the evidence sweeps, claims, report), median of ``--repeats`` after one warm-up
run that fills the numba cache; and one rerun with the cache (points and figures).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(out: Path, *extra: str) -> float:
    exe = Path(sys.executable).with_name("pmsmlab")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pmsmlab.cli.main"]
    t0 = time.perf_counter()
    subprocess.run(cmd + ["reproduce", "--out", str(out), "--quiet", *extra], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="time --quick instead")
    args = ap.parse_args()
    q = ("--quick",) if args.quick else ()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "repro"
        run(out, "--no-cache", *q)  # warm-up
        times = [run(out, "--no-cache", *q) for _ in range(args.repeats)]
        run(out, *q)  # fills DIR/.cache (the --no-cache runs neither read nor write it)
        cached = run(out, *q)
    label = "reproduce --quick" if args.quick else "reproduce (full)"
    print(f"{label}, no cache: median {statistics.median(times):.1f} s wall "
          f"(runs: {', '.join(f'{t:.1f}' for t in times)}); target < 60 s")
    print(f"{label}, rerun from the cache: {cached:.1f} s wall")


if __name__ == "__main__":
    main()
