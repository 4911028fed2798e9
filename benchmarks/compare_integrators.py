"""How far two ``pmsmlab reproduce`` folders differ in numbers: the claims and every CSV value.

Run: ``.venv/bin/python benchmarks/compare_integrators.py RK4_DIR EXACT_DIR [--top 10]``

Made to decide whether the exact integrator can become the default: run the reproduction
twice (``PMSMLAB_INTEGRATOR=rk4`` and ``=exact``), then this script prints

1. the claims whose verdict or measured text (the numbers at the digits the claims table
   shows) differ, and how many are unchanged;
2. for every CSV present in both folders, each numeric column's largest absolute change and
   that change over the column's range (max − min in the first folder), and the largest
   relative-to-range change over all columns, the phase-current logs included.

Exit status 0 if every claim (verdict and measured text) is unchanged, 1 otherwise.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path


def _claims(folder: Path) -> dict[str, tuple[str, str]]:
    with (folder / "claims.csv").open(newline="", encoding="utf-8") as fh:
        return {r["id"]: (r["verdict"], r["measured"]) for r in csv.DictReader(fh)}


def _columns(path: Path) -> dict[str, list[float]]:
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    head, body = rows[0], rows[1:]
    cols: dict[str, list[float]] = {}
    for j, name in enumerate(head):
        vals = []
        for r in body:
            try:
                vals.append(float(r[j]))
            except (ValueError, IndexError):
                break
        else:
            if vals:
                cols[name] = vals
    return cols


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="first reproduce folder (e.g. rk4)")
    ap.add_argument("b", type=Path, help="second reproduce folder (e.g. exact)")
    ap.add_argument("--top", type=int, default=10, help="columns listed [10]")
    args = ap.parse_args()
    ca, cb = _claims(args.a), _claims(args.b)
    changed = [k for k in ca if ca[k] != cb.get(k)]
    print(f"claims: {len(ca) - len(changed)} of {len(ca)} unchanged (verdict and measured text)")
    for k in changed:
        print(
            f"  {k}: {ca[k][0]} | {ca[k][1]}\n   -> {cb.get(k, ('missing', ''))[0]} | "
            f"{cb.get(k, ('', ''))[1]}"
        )
    out = []
    for pa in sorted(args.a.rglob("*.csv")):
        rel = pa.relative_to(args.a)
        pb = args.b / rel
        if rel.name == "claims.csv" or not pb.exists():
            continue
        a, b = _columns(pa), _columns(pb)
        for name, va in a.items():
            vb = b.get(name)
            if vb is None or len(vb) != len(va):
                out.append((math.inf, math.inf, f"{rel}:{name} (shape differs)"))
                continue
            span = max(va) - min(va)
            diff = max((abs(x - y) for x, y in zip(va, vb, strict=True)), default=0.0)
            out.append(
                (
                    diff / span if span > 0 else (0.0 if diff == 0 else math.inf),
                    diff,
                    f"{rel}:{name}",
                )
            )
    out.sort(reverse=True)
    print(f"CSV columns compared: {len(out)}; largest changes (over the column's range):")
    for r, d, name in out[: args.top]:
        print(f"  {r:10.3g} of range  ({d:.3g} absolute)  {name}")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
