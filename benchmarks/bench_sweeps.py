"""Wall time of the paper's full pair of frequency sweeps, including start-up.

Run: ``.venv/bin/python benchmarks/bench_sweeps.py [--repeats 3]``

Stiffness for PI-1, PI-2, MPC-1 and Bode for PI-1, PI-2, MPC-1, MPC-2, 30 log-spaced
frequencies from 2 to 200 Hz each, switched modulation, all cores, no cache: two fresh
``pmsmlab`` processes back to back, as a user would run them. Median of ``--repeats``
(after one warm-up that fills the numba cache).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_pair(out: Path) -> float:
    exe = Path(sys.executable).with_name("pmsmlab")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pmsmlab.cli.main"]
    t0 = time.perf_counter()
    for kind, ctrl in (("stiffness", "pi-1,pi-2,mpc-1"), ("bode", "pi-1,pi-2,mpc-1,mpc-2")):
        subprocess.run(
            cmd + [kind, "--controllers", ctrl, "--out", str(out / kind), "--no-cache", "--quiet"],
            check=True,
            stdout=subprocess.DEVNULL,
        )
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run_pair(Path(tmp))  # warm-up
        times = [run_pair(Path(tmp)) for _ in range(args.repeats)]
    print(
        "paper's pair of sweeps (stiffness x3 + Bode x4 controllers, 30 frequencies, "
        "switched, no cache)"
    )
    print(
        f"wall time incl. start-up: median {statistics.median(times):.1f} s "
        f"(runs: {', '.join(f'{t:.1f}' for t in times)}); target < 30 s"
    )


if __name__ == "__main__":
    main()
