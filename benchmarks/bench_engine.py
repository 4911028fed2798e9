"""Engine throughput and start-up time.

Run: ``.venv/bin/python benchmarks/bench_engine.py [--repeats 5]``

1. Simulated seconds per wall second on 3 s of the tracking scenario, switched and average
   modulation, with every registered controller in the loop (median of ``--repeats`` runs,
   after one warm-up run that also fills the numba cache).
2. Wall time of a fresh ``pmsmlab simulate`` process on the same scenario (writing CSV,
   JSON and PNG), median of ``--repeats``, with a warm numba cache.
3. The cost of each effect beyond the paper when on (``--effects``): PI-1, switched, the
   same scenario, with dead time, device drops, a two-period delay and real sensors, one
   at a time and all together.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import InverterParams, SensorParams, SimulationParams

#: The paper's controllers (mpc-1d/2d are meant for --delay).
CONTROLLERS = ("open-loop", "pi-1", "pi-2", "mpc-1", "mpc-2")


#: Effects beyond the paper, as (label, inverter, sensors, PI options) for part 3. With two
#: periods of delay the paper's PI-1 is unstable: its current loop is slowed to 250 rad/s.
SENSORS = SensorParams(N_lines=1024, adc_bits=12, sigma_i=0.01, seed=1)
EFFECTS = (
    ("none (the paper)", InverterParams(), None, {}),
    ("dead time 5 us", InverterParams(dead_time=5e-6), None, {}),
    ("device drops 1 V + 0.1 ohm", InverterParams(V_0=1.0, r_on=0.1), None, {}),
    ("none, w_ci 250 rad/s", InverterParams(), None, {"w_ci": 250.0}),
    ("delay 2 periods, w_ci 250 rad/s", InverterParams(delay=2), None, {"w_ci": 250.0}),
    ("sensors (1024 lines, 12 bit, noise)", InverterParams(), SENSORS, {}),
    ("all of them (delay 1)",
     InverterParams(dead_time=5e-6, V_0=1.0, r_on=0.1, delay=1), SENSORS, {}),
)


def throughput(controller: str, modulation: str, repeats: int,
               inverter: InverterParams | None = None,
               sensors: SensorParams | None = None, options: dict | None = None) -> float:
    sc = tracking()
    sim = SimulationParams(modulation=modulation)
    inverter = inverter or InverterParams()
    kw = {"inverter": inverter, "sim": sim, "sensors": sensors}
    options = options or {}
    simulate(make_controller(controller, inverter=inverter, **options), sc, **kw)  # warm-up
    times = []
    for _ in range(repeats):
        ctrl = make_controller(controller, inverter=inverter, **options)
        t0 = time.perf_counter()
        simulate(ctrl, sc, **kw)
        times.append(time.perf_counter() - t0)
    return sc.t_end / statistics.median(times)


def startup(controller: str, repeats: int) -> float:
    exe = Path(sys.executable).with_name("pmsmlab")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pmsmlab.cli.main"]
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats + 1):
            t0 = time.perf_counter()
            subprocess.run(cmd + ["simulate", "--scenario", "tracking", "--controller",
                                  controller, "--out", tmp], check=True,
                           stdout=subprocess.DEVNULL)
            if i:  # the first run may fill caches
                times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--effects", action="store_true",
                    help="only part 3: the cost of each effect beyond the paper")
    args = ap.parse_args()
    if args.effects:
        print(f"pi-1, switched, 3 s tracking scenario, median of {args.repeats} runs")
        print(f"{'effect':<40} {'sim s / wall s':>15}")
        for label, inv, sens, opts in EFFECTS:
            rate = throughput("pi-1", "switched", args.repeats, inv, sens, opts)
            print(f"{label:<40} {rate:15.1f}")
        return
    print(f"engine throughput, 3 s tracking scenario, median of {args.repeats} runs")
    print(f"{'controller':<12} {'switched':>14} {'average':>14}   (simulated s / wall s)")
    for name in CONTROLLERS:
        sw = throughput(name, "switched", args.repeats)
        av = throughput(name, "average", args.repeats)
        print(f"{name:<12} {sw:14.1f} {av:14.1f}")
    print(f"\nfresh `pmsmlab simulate` process (3 s tracking, switched, CSV+JSON+PNG), "
          f"median of {args.repeats}")
    for name in CONTROLLERS:
        print(f"{name:<12} {startup(name, args.repeats):8.2f} s wall")


if __name__ == "__main__":
    main()
