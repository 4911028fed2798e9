"""The observer in the engine's loop: the compiled loop's throughput with and without each
observer, and the wall time of the observer protocol.

Run (from the repository root)::

    PYTHONPATH=src python benchmarks/bench_observer_loop.py [--repeats 5] [--periods 20000]
        [--controllers pi-1,mpc-1c] [--skip-protocol]

Throughput: ``simulate`` of ``--controllers``' first controller (compiled) on the 2.2 kW
IPMSM at 0.5 p.u. under 7 N m for ``--periods`` periods, the average and the switched
inverter, without an observer, with the ``encoder`` pass-through and with each observer;
median of ``--repeats`` warm runs (the first run, which loads or compiles the loop, is not
counted), in periods per second, and the observer's cost as the loss of throughput against
the run without one (target: under 30 %).

Protocol: :func:`pmsmlab.analysis.observer_protocol.run_protocol` with its defaults (3
observers x the controllers, 50 runs each), no point cache, on the default executor
(worker processes) and serially, after one warm-up run of each; wall time (target: under
120 s).
"""

from __future__ import annotations

import argparse
import statistics
import time

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.observers.config import ObserverConfig
from pmsmlab.params import InverterParams, SimulationParams
from pmsmlab.params.library import load_motor
from pmsmlab.plant.load import LoadTorque

MOTOR = load_motor("motulator-ipmsm-2kw")


def throughput(ctrl: str, modulation: str, kind: str | None, periods: int, repeats: int) -> float:
    """Median periods per second of warm runs."""
    inv = InverterParams()
    t_end = periods * inv.T_s
    sc = Scenario("b", t_end, SpeedReference(w_0=0.5 * MOTOR.w_rated), LoadTorque.constant(7.0))
    sim = SimulationParams(modulation=modulation)
    obs = None if kind is None else ObserverConfig(kind)
    times = []
    for i in range(repeats + 1):
        c = make_controller(ctrl, MOTOR, inv)
        t0 = time.perf_counter()
        simulate(c, sc, MOTOR, inv, sim, observer=obs, progress=False, engine="compiled")
        if i:
            times.append(time.perf_counter() - t0)
    return periods / statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--periods", type=int, default=20000)
    ap.add_argument("--controllers", default="pi-1,mpc-1c")
    ap.add_argument("--skip-protocol", action="store_true")
    a = ap.parse_args()
    ctrls = tuple(a.controllers.split(","))
    print(
        f"command: PYTHONPATH=src python benchmarks/bench_observer_loop.py --repeats "
        f"{a.repeats} --periods {a.periods} --controllers {a.controllers}"
    )
    print(f"\n{ctrls[0]} compiled loop, {a.periods} periods, median of {a.repeats}:")
    print(f"{'modulation':<10} {'observer':<14} {'periods/s':>12} {'cost':>8}")
    for mod in ("average", "switched"):
        base = throughput(ctrls[0], mod, None, a.periods, a.repeats)
        print(f"{mod:<10} {'none':<14} {base:12.4g} {'':>8}")
        for kind in ("encoder", "ortega", "reduced-order", "injection"):
            r = throughput(ctrls[0], mod, kind, a.periods, a.repeats)
            print(f"{mod:<10} {kind:<14} {r:12.4g} {100 * (1 - r / base):7.1f}%")
    if a.skip_protocol:
        return
    from pmsmlab.analysis.observer_protocol import ProtocolSettings, run_protocol

    s = ProtocolSettings(controllers=ctrls)
    for executor in ("process", "serial"):
        run_protocol(s, MOTOR, executor=executor, progress=False)  # warm
        t0 = time.perf_counter()
        r = run_protocol(s, MOTOR, executor=executor, progress=False)
        dt = time.perf_counter() - t0
        print(
            f"\nprotocol, {len(s.observers)} observers x {len(ctrls)} controllers, "
            f"{len(r.rows)} runs, executor {executor}: {dt:.1f} s"
        )


if __name__ == "__main__":
    main()
