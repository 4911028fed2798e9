"""How fast the command line answers: wall time of fresh ``pmsmlab`` processes.

Run: ``.venv/bin/python benchmarks/bench_cli.py [--repeats 5] [--stages]``

Each command runs ``--repeats`` times in a fresh process (``python -m pmsmlab.cli.main``,
what the ``pmsmlab`` script runs) with a warm numba cache (one untimed run first), in a
temporary folder; the median and the range are printed with the command. The targets
(docs/benchmarks.md): ``pmsmlab --help`` <= 0.25 s, ``pmsmlab tune`` <= 0.4 s, the
switched open-loop ``simulate`` with its PNG <= 1.0 s.

``--stages`` also times the stages of that ``simulate`` in one fresh process: interpreter,
numpy, numba, pmsmlab's imports, numba's first call (target initialization and loading the
cached kernel), the run, the files, matplotlib and the figure.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

COMMANDS = [
    ("--help", "<= 0.25"),
    ("simulate --help", ""),
    ("simulate --bogus", ""),
    ("tune", "<= 0.4"),
    ("simulate --scenario tracking --controller open-loop --modulation switched", "<= 1.0"),
    ("simulate --scenario tracking --controller open-loop --modulation switched --no-plot", ""),
    ("simulate --controller pi-1 --no-plot", ""),
]

STAGES = r"""
import time, sys
t = [("start", time.perf_counter())]
def mark(name): t.append((name, time.perf_counter()))
import numpy; mark("numpy")
import numba; mark("numba import")
from pmsmlab.api import run_simulation; mark("pmsmlab imports (api, registry)")
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.engine.simulate import simulate
from pmsmlab.engine.scenario import tracking
from pmsmlab.params import SimulationParams

sc, sim = tracking(), SimulationParams(modulation="switched")
simulate(OpenLoop(), tracking(t_end=0.002), sim=sim, progress=False)
mark("numba's first call (target init, cached kernel)")
r = simulate(OpenLoop(), sc, sim=sim, progress=False); mark("the run (3000 periods)")
r.write("bench-stages"); mark("CSV and JSON files")
import matplotlib.figure, matplotlib.backends.backend_agg; mark("matplotlib import")
from pmsmlab.report.figures import plot_tracking
plot_tracking([r], "bench-stages/simulation", events=sc.events); mark("the figure (PNG)")
for (a, ta), (b, tb) in zip(t, t[1:]):
    print(f"  {b:<50} {tb - ta:6.3f} s")
print(f"  {'total after the interpreter':<50} {t[-1][1] - t[0][1]:6.3f} s")
"""


def _run(argv: list[str], cwd: str) -> float:
    env = dict(os.environ, PYTHONPATH=str(SRC))
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--stages", action="store_true")
    args = ap.parse_args()
    py = [sys.executable, "-m", "pmsmlab.cli.main"]
    with tempfile.TemporaryDirectory() as tmp:
        bare = [_run([sys.executable, "-c", "pass"], tmp) for _ in range(args.repeats)]
        print(f"python -c pass: median {statistics.median(bare):.3f} s")
        for i, (cmd, target) in enumerate(COMMANDS):
            argv = py + cmd.split()
            if cmd.startswith("simulate") and "--help" not in cmd and "--bogus" not in cmd:
                argv += ["--out", f"o{i}", "--force"]
                _run(argv, tmp)  # warm the numba cache and the folder
            times = [_run(argv, tmp) for _ in range(args.repeats)]
            med = statistics.median(times)
            aim = f"  (target {target} s)" if target else ""
            print(
                f"pmsmlab {cmd}: median {med:.3f} s, {min(times):.3f}-{max(times):.3f} "
                f"of {args.repeats}{aim}"
            )
        if args.stages:
            print("stages of the switched open-loop simulate with its PNG, one fresh process:")
            env = dict(os.environ, PYTHONPATH=str(SRC))
            subprocess.run([sys.executable, "-c", STAGES], cwd=tmp, env=env, check=True)


if __name__ == "__main__":
    main()
