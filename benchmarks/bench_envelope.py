"""How long ``pmsmlab envelope`` takes: three controllers, 12 speeds and the dynamics table
(four per-unit speeds, two of them checked by simulated sweeps), the figures and the report.

Run: ``.venv/bin/python benchmarks/bench_envelope.py [--repeats 3] [--motor NAME]
[--workers N] [--serial]``

Each repeat runs the command in a fresh process (``python -m pmsmlab.cli.main``) into a new
temporary folder (so the point cache is empty), after one untimed run that warms numba's
cache. Prints the command, every wall time, the median, and the per-point CPU time the
study's budget should state (:data:`pmsmlab.analysis.envelope_study.POINT_SETUP_S` and
friends). Target (docs/benchmarks.md): under 60 s on the reference machine.
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
TARGET_S = 60.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--motor", default="motulator-ipmsm-2kw")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--serial", action="store_true")
    a = ap.parse_args()
    args = [
        "envelope",
        "--motor",
        a.motor,
        "--controllers",
        "pi-1,mpc-1,mpc-1c",
        "--quiet",
        "--report",
    ]
    if a.serial:
        args.append("--serial")
    elif a.workers:
        args += ["--workers", str(a.workers)]
    cmd = [sys.executable, "-m", "pmsmlab.cli.main", *args]
    env = dict(os.environ, PYTHONPATH=str(SRC))
    print("command: pmsmlab " + " ".join(shlex.quote(x) for x in args) + " --out <fresh folder>")
    times = []
    for k in range(a.repeats + 1):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            p = subprocess.run(
                [*cmd, "--out", str(Path(tmp) / "out")], capture_output=True, text=True, env=env
            )
            dt = time.perf_counter() - t0
        if p.returncode != 0:
            print(p.stderr, file=sys.stderr)
            return 1
        if k == 0:
            print(f"warm-up run (numba cache): {dt:.1f} s")
            continue
        times.append(dt)
        print(f"run {k}: {dt:.1f} s")
    med = statistics.median(times)
    print(
        f"median {med:.1f} s (range {min(times):.1f}-{max(times):.1f} s), target < {TARGET_S:g} s"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
