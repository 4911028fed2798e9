"""How fast the command line answers: wall time of fresh ``pmsmlab`` processes.

Run: ``.venv/bin/python benchmarks/bench_cli.py [--repeats 5] [--stages] [--src A --src B]``

Each command runs ``--repeats`` times in a fresh process (``python -m pmsmlab.cli.main``,
what the ``pmsmlab`` script runs) with a warm numba cache (one untimed run first), in a
temporary folder; printed with the command: the median and range of the wall time, the
median CPU time (the child's user + system time, its figure process's included: other jobs
on the machine move the wall time more than the CPU time) and the load average. The
children run without ``PYTHONDONTWRITEBYTECODE`` (an installed ``pmsmlab`` has its
bytecode; with that variable set, each run compiles pmsmlab's ~110 modules again, ~0.4 s).
``--src A --src B`` compares two trees (e.g. ``git archive`` copies): each command's runs
alternate between them, and a line is printed per tree.
The targets (docs/benchmarks.md): ``pmsmlab --help`` <= 0.25 s, ``pmsmlab tune`` <= 0.4 s,
the switched open-loop ``simulate`` with its PNG <= 1.0 s.

``--stages`` also times the stages of that ``simulate`` one after the other in one fresh
process (wall and CPU time of each): numpy, numba, pmsmlab's imports, numba's first call
(target initialization, which imports scipy.linalg, and loading the cached kernel), the
run, the files, matplotlib and the figure. The command itself draws the figure in a child
process forked at its start (:mod:`pmsmlab.report.figure_process`): with a second core
free, matplotlib's import and the files overlap the other stages, and the command's wall
time is about the stages up to the run, the drawing, and the interpreter's exit after numba
(about 0.2 s, not in the stages).
"""

from __future__ import annotations

import argparse
import os
import resource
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
t = [("start", time.perf_counter(), time.process_time())]
def mark(name): t.append((name, time.perf_counter(), time.process_time()))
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
for (a, ta, ca), (b, tb, cb) in zip(t, t[1:]):
    print(f"  {b:<50} {tb - ta:6.3f} s wall {cb - ca:6.3f} s CPU")
wall, cpu = t[-1][1] - t[0][1], t[-1][2] - t[0][2]
print(f"  {'total after the interpreter':<50} {wall:6.3f} s wall {cpu:6.3f} s CPU")
"""


def _env(src: Path = SRC) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(src))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _run(argv: list[str], cwd: str, src: Path = SRC) -> tuple[float, float]:
    """Wall and CPU time (s) of the command in a child process, pmsmlab from ``src``."""
    env = _env(src)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _load() -> str:
    return ", ".join(f"{x:.1f}" for x in os.getloadavg())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--stages", action="store_true")
    ap.add_argument(
        "--src",
        action="append",
        type=Path,
        help="a tree's src folder (default this one's); given twice, the trees' runs alternate",
    )
    args = ap.parse_args()
    trees = args.src or [SRC]
    py = [sys.executable, "-m", "pmsmlab.cli.main"]
    with tempfile.TemporaryDirectory() as tmp:
        print(f"load average {_load()}")
        bare = [_run([sys.executable, "-c", "pass"], tmp)[0] for _ in range(args.repeats)]
        print(f"python -c pass: median {statistics.median(bare):.3f} s")
        for i, (cmd, target) in enumerate(COMMANDS):
            argv = py + cmd.split()
            if cmd.startswith("simulate") and "--help" not in cmd and "--bogus" not in cmd:
                argv += ["--out", f"o{i}", "--force"]
                for src in trees:
                    _run(argv, tmp, src)  # warm the numba cache and the folder
            runs: dict[Path, list[tuple[float, float]]] = {src: [] for src in trees}
            for _ in range(args.repeats):
                for src in trees:
                    runs[src].append(_run(argv, tmp, src))
            aim = f"  (target {target} s)" if target else ""
            for src, done in runs.items():
                times = [w for w, _ in done]
                cpu = statistics.median(c for _, c in done)
                tree = f" [{src}]" if len(trees) > 1 else ""
                print(
                    f"pmsmlab {cmd}: median {statistics.median(times):.3f} s, "
                    f"{min(times):.3f}-{max(times):.3f} of {args.repeats}, CPU {cpu:.3f} s"
                    f"{aim}{tree}"
                )
        if args.stages:
            print("stages of the switched open-loop simulate with its PNG, one fresh process:")
            for src in trees:
                if len(trees) > 1:
                    print(f" [{src}]")
                subprocess.run([sys.executable, "-c", STAGES], cwd=tmp, env=_env(src), check=True)
        print(f"load average {_load()}")


if __name__ == "__main__":
    main()
