"""The first ten minutes, timed: a fresh clone's ``make run`` and a first ``simulate``.

Run: ``.venv/bin/python benchmarks/bench_cold_start.py [--simulate] [--make-run]``

``--simulate`` (the default): ``pmsmlab simulate --controller pi-1`` with an empty numba
cache (``NUMBA_CACHE_DIR`` a new folder), then the same command again (warm), then
``--controller mpc-1`` (what a second controller adds), each in a fresh process; prints the
wall times and whether the "compiling the simulator" line appeared.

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
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _timed(argv: list[str], cwd: str | Path, env: dict) -> tuple[float, str, int]:
    t0 = time.perf_counter()
    p = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
    return time.perf_counter() - t0, p.stderr, p.returncode


def simulate_cold() -> None:
    """First, warm and second-controller ``simulate`` with an empty numba cache."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), NUMBA_CACHE_DIR=f"{tmp}/numba")
        py = [sys.executable, "-m", "pmsmlab.cli.main", "simulate"]
        for label, extra in (
            ("first (empty numba cache)", ["--controller", "pi-1"]),
            ("warm", ["--controller", "pi-1"]),
            ("then mpc-1 (compiles its loop)", ["--controller", "mpc-1"]),
            ("mpc-1 warm", ["--controller", "mpc-1"]),
        ):
            cmd = py + extra + ["--out", f"{tmp}/o", "--force"]
            s, err, code = _timed(cmd, tmp, env)
            said = "compiling the simulator" in err
            print(
                f"pmsmlab simulate {' '.join(extra)}: {label}: {s:.1f} s (exit {code}, "
                f"compile line {'shown' if said else 'not shown'})"
            )


def make_run_fresh_clone() -> None:
    """``make run`` in a fresh clone, install included, then ``reproduce`` warm."""
    with tempfile.TemporaryDirectory() as tmp:
        clone = Path(tmp) / "pmsmlab"
        subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
        s, err, code = _timed(["make", "run"], clone, env)
        print(f"make run in a fresh clone (install included): {s:.0f} s (exit {code})")
        if code:
            print(err[-2000:])
            return
        s, _, code = _timed([".venv/bin/pmsmlab", "reproduce", "--out", "out2"], clone, env)
        print(f"pmsmlab reproduce again (warm numba cache): {s:.0f} s (exit {code})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--simulate", action="store_true", help="the first simulate (default)")
    ap.add_argument("--make-run", action="store_true", help="make run in a fresh clone")
    args = ap.parse_args()
    if args.simulate or not args.make_run:
        simulate_cold()
    if args.make_run:
        make_run_fresh_clone()


if __name__ == "__main__":
    main()
