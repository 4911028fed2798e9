"""The first ten minutes, timed: a fresh clone's ``make run`` and a first ``simulate``.

Run: ``.venv/bin/python benchmarks/bench_cold_start.py [--simulate] [--make-run]
[--repeats N] [--functions]``

``--simulate`` (the default): ``pmsmlab simulate --controller pi-1 --no-plot`` with an empty
numba cache (``NUMBA_CACHE_DIR`` a new folder), then the same command again (warm), then
``--controller mpc-1`` (what a second controller adds), each in a fresh process; prints the
wall and CPU times (the child's user + system time: other jobs on the machine move the wall
time, not the CPU time), whether the "compiling the simulator" line appeared, and the load
average. ``--repeats N`` runs the whole sequence N times, each from a new empty cache, and
prints the medians. ``--functions`` also prints, for the first run, the compile time of each
numba dispatcher (wall, exclusive of the functions it compiled in turn; numba's
``numba:compile`` events).

``--make-run``: clone this repository into a temporary folder (the committed tree: a fresh
clone has an empty numba cache, its ``__pycache__`` folders do not exist) and time
``make run`` there, the install included (``python3 -m venv``, ``pip install -e .[dev]``,
which uses pip's own cache when it has one), then ``pmsmlab reproduce`` alone again (warm).
Needs network access or pip's cache for the install; takes minutes.

The README's "first run" times and :data:`pmsmlab.compiling.ESTIMATE_S` come from here.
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

ROOT = Path(__file__).resolve().parents[1]

STEPS = (
    ("first (empty numba cache)", ["--controller", "pi-1"]),
    ("warm", ["--controller", "pi-1"]),
    ("then mpc-1 (compiles its step and loop)", ["--controller", "mpc-1"]),
    ("mpc-1 warm", ["--controller", "mpc-1"]),
)

#: Run by ``--functions`` in the child: the command under numba's compile events, then each
#: dispatcher's compile time exclusive of its callees', largest first.
PROFILE = r"""
import sys, time, collections
from numba.core import event
stack, excl, count = [], collections.Counter(), collections.Counter()
class Times(event.Listener):
    def on_start(self, ev):
        stack.append([time.perf_counter(), 0.0])
    def on_end(self, ev):
        t0, inner = stack.pop()
        d = time.perf_counter() - t0
        f = ev.data["dispatcher"].py_func
        name = f"{f.__module__.rsplit('.', 1)[-1]}.{f.__name__}"
        excl[name] += d - inner
        count[name] += 1
        if stack:
            stack[-1][1] += d
event.register("numba:compile", Times())
from pmsmlab.cli.main import main
main(sys.argv[1:])
print(f"compiled {sum(count.values())} functions, {sum(excl.values()):.1f} s", file=sys.stderr)
for name, s in excl.most_common(25):
    print(f"  {s:6.2f} s  x{count[name]}  {name}", file=sys.stderr)
"""


def _timed(argv: list[str], cwd: str | Path, env: dict) -> tuple[float, float, str, int]:
    """Wall and CPU time (s) of the command in a child process, its stderr, exit code."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, p.stderr, p.returncode


def _load() -> str:
    return ", ".join(f"{x:.1f}" for x in os.getloadavg())


def simulate_cold(repeats: int, functions: bool) -> None:
    """First, warm and second-controller ``simulate`` with an empty numba cache."""
    times: dict[str, list[tuple[float, float]]] = {label: [] for label, _ in STEPS}
    for i in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), NUMBA_CACHE_DIR=f"{tmp}/numba")
            for label, extra in STEPS:
                args = ["simulate", *extra, "--no-plot", "--out", f"{tmp}/o", "--force"]
                profile = functions and i == 0 and label.startswith("first")
                head = ["-c", PROFILE] if profile else ["-m", "pmsmlab.cli.main"]
                wall, cpu, err, code = _timed([sys.executable, *head, *args], tmp, env)
                times[label].append((wall, cpu))
                said = "compiling the simulator" in err
                print(
                    f"pmsmlab {' '.join(args[:-3])}: {label}: {wall:.1f} s wall, {cpu:.1f} s "
                    f"CPU (exit {code}, compile line {'shown' if said else 'not shown'}, "
                    f"load average {_load()})"
                )
                if profile:
                    print(err[err.index("compiled ") :] if "compiled " in err else err[-3000:])
    if repeats > 1:
        for label, runs in times.items():
            wall = statistics.median(w for w, _ in runs)
            cpu = statistics.median(c for _, c in runs)
            print(f"median of {repeats}, {label}: {wall:.1f} s wall, {cpu:.1f} s CPU")


def make_run_fresh_clone() -> None:
    """``make run`` in a fresh clone, install included, then ``reproduce`` warm."""
    with tempfile.TemporaryDirectory() as tmp:
        clone = Path(tmp) / "pmsmlab"
        subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
        print(f"cd {clone} && make run")
        s, cpu, err, code = _timed(["make", "run"], clone, env)
        print(
            f"make run in a fresh clone (install included): {s:.0f} s wall, {cpu:.0f} s CPU "
            f"(exit {code}, load average {_load()})"
        )
        if code:
            print(err[-2000:])
            return
        argv = [".venv/bin/pmsmlab", "reproduce", "--out", "out2"]
        s, cpu, _, code = _timed(argv, clone, env)
        print(
            f"pmsmlab reproduce again (warm numba cache): {s:.0f} s wall, {cpu:.0f} s CPU "
            f"(exit {code}, load average {_load()})"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--simulate", action="store_true", help="the first simulate (default)")
    ap.add_argument("--make-run", action="store_true", help="make run in a fresh clone")
    ap.add_argument("--repeats", type=int, default=1, help="cold sequences (medians)")
    ap.add_argument("--functions", action="store_true", help="compile time per function")
    args = ap.parse_args()
    if args.simulate or not args.make_run:
        simulate_cold(args.repeats, args.functions)
    if args.make_run:
        make_run_fresh_clone()


if __name__ == "__main__":
    main()
