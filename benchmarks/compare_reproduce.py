"""Compare two ``pmsmlab reproduce`` output folders: CSV files byte for byte, JSON files
value by value (the run's clock, versions and timestamps excepted), and report every
difference.

Run: ``.venv/bin/python benchmarks/compare_reproduce.py BASELINE NEW [--rel 1e-9]``

Exit status 0 if every CSV file is byte-identical and every JSON value is equal, or (with
``--rel``) equal within that relative tolerance, which is then named for each value; 1
otherwise. The report and the figures (``report.*``, ``*.png``, ``*.svg``) are not compared.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

#: run.json keys that hold the clock, the machine or the software version, not results.
VOLATILE = {
    "started",
    "finished",
    "git",
    "wall_s",
    "stages_s",
    "versions",
    "command",
    "cache_dir",
    "cpu_count",
    "figures_skipped_unchanged",
    "cached_points",
    "pmsmlab_version",
}


#: Parameter fields added after the baseline, with the value every run of the paper has
#: (it reads none of them): a key only in the new output with this value is reported, not
#: counted as failing.
ADDED_FIELDS = {
    "I_max": 20.0,  # the motor's current limit: the paper's runs' 20 A i_q* limit
    "T_rated": None,  # the motor's optional ratings
    "w_rated": None,
    "k_u": 0.95,  # the inverter's voltage utilization (the paper clips each axis instead)
    "fw": "off",  # the controllers' field weakening: none in the paper's settings
    "w_fw": 125.0,  # its bandwidth (read only with a law)
    "w_z_ratio": None,  # the PI's speed zero by the paper's rule, not a ratio
    "voltage_limit": "per axis",  # the PI's ±200 V clip of each axis
}

#: Differences made on purpose, with the reason (not counted as failing).
ALLOWED = {
    "claims.json.criteria._NAN": "a private NaN constant of the old claims module leaked into "
    "the criteria; it is no criterion",
}


def _walk(a: Any, b: Any, where: str, rel: float, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if f"{where}.{k}" in ALLOWED:
                out.append(f"{where}.{k}: allowed difference ({ALLOWED[f'{where}.{k}']})")
            elif k not in a and k in ADDED_FIELDS and b[k] == ADDED_FIELDS[k]:
                out.append(f"{where}.{k}: added field at {b[k]!r} (not in the baseline)")
            elif k not in a or k not in b:
                out.append(f"{where}.{k}: only in {'new' if k in b else 'baseline'}")
            else:
                _walk(a[k], b[k], f"{where}.{k}", rel, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: {len(a)} vs {len(b)} items")
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            _walk(x, y, f"{where}[{i}]", rel, out)
    elif isinstance(a, float) and isinstance(b, float) and a != b:
        d = abs(a - b) / max(abs(a), abs(b), 1e-300)
        tag = "within tolerance" if d <= rel else "DIFFERS"
        out.append(f"{where}: {a!r} vs {b!r} (relative {d:.1e}, {tag})")
    elif a != b and not (
        isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    ):
        out.append(f"{where}: {a!r} vs {b!r} DIFFERS")


def compare(base: Path, new: Path, rel: float) -> tuple[int, list[str]]:
    """Compare the folders; return the number of failing differences and the report lines.

    Parameters
    ----------
    base, new : Path
        The two output folders.
    rel : float
        Relative tolerance accepted for JSON floats.

    Returns
    -------
    (int, list of str)
    """
    lines, failing = [], 0
    files = sorted(
        {
            p.relative_to(base)
            for p in base.rglob("*")
            if p.suffix in (".csv", ".json") and ".cache" not in p.parts
        }
    )
    new_files = {
        p.relative_to(new)
        for p in new.rglob("*")
        if p.suffix in (".csv", ".json") and ".cache" not in p.parts
    }
    for extra in sorted(new_files - set(files)):
        lines.append(f"{extra}: only in new")
        failing += 1
    same = 0
    for f in files:
        if f not in new_files:
            lines.append(f"{f}: missing in new")
            failing += 1
            continue
        a, b = (base / f).read_bytes(), (new / f).read_bytes()
        if a == b:
            same += 1
            continue
        if f.suffix == ".csv":
            lines.append(f"{f}: CSV differs")
            failing += 1
            continue
        ja, jb = json.loads(a), json.loads(b)
        if f.name in ("run.json", ".pmsmlab-run.json"):
            for k in VOLATILE:
                ja.pop(k, None)
                jb.pop(k, None)
        for j in (ja, jb):  # how many points came from the cache: a property of the run
            if isinstance(j, dict):
                j.pop("cached_points", None)
        diffs: list[str] = []
        _walk(ja, jb, str(f), rel, diffs)
        failing += sum(1 for d in diffs if "DIFFERS" in d or "only in" in d)
        lines += diffs or [f"{f}: equal values (bytes differ only in volatile keys)"]
    lines.insert(0, f"{same} of {len(files)} CSV/JSON files byte-identical")
    return failing, lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument(
        "--rel", type=float, default=0.0, help="relative tolerance for JSON floats [0: exact]"
    )
    args = ap.parse_args()
    failing, lines = compare(args.baseline, args.new, args.rel)
    print("\n".join(lines))
    print(f"{failing} difference(s) beyond the tolerance")
    sys.exit(1 if failing else 0)


if __name__ == "__main__":
    main()
