"""Where an exported controller's cycles go on the Cortex-M4F: cycles per step by function.

Run: ``.venv/bin/python benchmarks/export_profile.py [--controller mpc-1c]
[--precision single] [--steps 100] [--last 5]``

The export is cross-compiled as for the cost table (:mod:`pmsmlab.export.cost`), the inputs
of the first ``--steps`` samples of the tracking run are replayed through it in the
emulator, and the cycles of the last ``--last`` steps (the cycle model of
:mod:`pmsmlab.export.cycles`) are charged to the function each executed block lies in (the
nearest symbol below its address). Prints the total per step and the 15 dearest functions.
"""

from __future__ import annotations

import argparse
import bisect
import collections
import struct
import tempfile
import warnings
from pathlib import Path

from pmsmlab.api import InverterParams, make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.export.cost import record_inputs
from pmsmlab.export.cross import build_target
from pmsmlab.export.emulator import M4Emulator
from pmsmlab.export.generate import render


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="mpc-1c")
    ap.add_argument("--precision", default="single")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--last", type=int, default=5)
    args = ap.parse_args()
    inverter = InverterParams(delay=args.controller.endswith("d"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = make_controller(args.controller, None, inverter)
    export = render(ctrl, inverter, args.precision)
    rows = record_inputs(ctrl, export, tracking(t_end=args.steps * inverter.T_s), inverter=inverter)
    with tempfile.TemporaryDirectory(prefix="pmsm-prof-") as tmp:
        image = build_target(export, Path(tmp))
        emu = M4Emulator(image.elf, image.symbols)
    symbols = sorted((a & ~1, s) for s, a in image.symbols.items() if not s.startswith("$"))
    starts = [a for a, _ in symbols]
    per: collections.Counter[str] = collections.Counter()
    charge = emu.counter.hook

    def hook(uc, address, size, user_data):
        before = emu.counter.cycles
        charge(uc, address, size, user_data)
        per[symbols[bisect.bisect_right(starts, address) - 1][1]] += emu.counter.cycles - before

    emu.counter.hook = hook  # type: ignore[method-assign]
    real = "d" if args.precision == "double" else "f"
    emu.call("pmsm_bench_reset")
    total = 0
    for k, (i_d, i_q, w_m, theta, refs, _, _) in enumerate(rows):
        data = struct.pack(f"<{4 + export.spec.n_ref}{real}", i_d, i_q, w_m, theta, *refs)
        emu.write("pmsm_bench_in", data)
        total += emu.call("pmsm_bench_step", count=k >= args.steps - args.last)
    print(
        f"command: benchmarks/export_profile.py --controller {args.controller} --precision "
        f"{args.precision} --steps {args.steps} --last {args.last}"
    )
    print(f"cycles per step (mean of the last {args.last}): {total / args.last:.0f}")
    for name, cycles in per.most_common(15):
        print(f"  {name:36s} {cycles / args.last:9.0f}")


if __name__ == "__main__":
    main()
