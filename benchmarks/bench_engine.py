"""Engine throughput and start-up time.

Run: ``.venv/bin/python benchmarks/bench_engine.py [--repeats 5] [--clock cpu]
[--integrator rk4|exact]``

``--clock cpu`` times the simulations by the process's CPU time instead of the wall clock:
on a shared, loaded machine the wall clock mostly measures the other jobs (the process's
own CPU time is what the code costs; the start-up part stays on the wall clock).

1. Simulated seconds per wall second on 3 s of the tracking scenario, switched and average
   modulation, with every registered controller in the loop (median of ``--repeats`` runs,
   after one warm-up run that also fills the numba cache); on the Python loop and on the
   compiled loop (``simulate(engine="auto")``: the controller and plant in one numba loop
   for PI-1/PI-2/MPC-1/MPC-2; open-loop has no compiled step and runs the Python loop).
2. Wall time of a fresh ``pmsmlab simulate`` process on the same scenario (writing CSV,
   JSON and PNG), median of ``--repeats``, with a warm numba cache.
3. With ``--effects``: the switched throughput of PI-1 and MPC-1 with each plant effect
   beyond the paper switched on alone (:func:`_effects`: IPMSM, two-mass, dead time,
   device drops, a two-period delay, real sensors), beside the paper's plant, with the
   ``--integrator`` given (default: the engine's).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import InverterParams, SimulationParams

#: The paper's controllers (mpc-1d/2d are meant for --delay); ``--controllers`` replaces
#: them (e.g. ``mpc-1c,mpc-2c``: the constrained MPC, its DAQP solve included).
CONTROLLERS: tuple[str, ...] = ("open-loop", "pi-1", "pi-2", "mpc-1", "mpc-2")


CLOCK = {"wall": time.perf_counter, "cpu": time.process_time}
#: RK4 sub-step bound of section 1 (``--h-max``; the default is the engine's).
H_MAX = SimulationParams().h_max
#: Interval integrator of section 1 (``--integrator``; None: the engine's default, and the
#: script still runs on code without the option).
INTEGRATOR: str | None = None
clock = time.perf_counter


def throughput(controller: str, modulation: str, repeats: int, engine: str | None = None) -> float:
    """Simulated s per second; ``engine`` is passed to simulate() when given (the code
    before the compiled loop has no such argument)."""
    sc = tracking()
    extra = {} if INTEGRATOR is None else {"integrator": INTEGRATOR}
    sim = SimulationParams(modulation=modulation, h_max=H_MAX, **extra)
    kw = {} if engine is None else {"engine": engine}
    simulate(make_controller(controller), sc, sim=sim, **kw)  # warm-up / compile
    times = []
    for _ in range(repeats):
        ctrl = make_controller(controller)
        t0 = clock()
        simulate(ctrl, sc, sim=sim, **kw)
        times.append(clock() - t0)
    return sc.t_end / statistics.median(times)


def _has_compiled_loop() -> bool:
    import inspect

    return "engine" in inspect.signature(simulate).parameters


def _effects() -> dict:
    """Plant effects to time, each alone: name -> (plant motor, design motor, simulate
    keyword arguments). Imported lazily so that the script also runs on older code."""
    from pmsmlab.params import MechanicsParams, MotorParams, SalientMotorParams

    ipm = SalientMotorParams(L_d=30e-3, L_q=50e-3)
    shaft = MechanicsParams(J_L=0.05, K_sh=500.0, D_sh=0.5)
    motor_side = MotorParams(J=0.1066)
    paper = MotorParams()
    effects = {
        "paper (none)": (paper, paper, {}),
        "IPMSM + MTPA": (ipm, ipm, {}),
        "two-mass": (motor_side, shaft.rigid_equivalent(motor_side), {"mechanics": shaft}),
    }
    try:  # the inverter and sensor effects (issue 8, items 4-5)
        from pmsmlab.params import SensorParams
    except ImportError:
        return effects
    sensors = SensorParams(N_lines=1024, adc_bits=12, sigma_i=0.01, seed=1)
    effects.update(
        {
            "dead time 5 us": (paper, paper, {"inverter": InverterParams(dead_time=5e-6)}),
            "drops 1V+0.1ohm": (paper, paper, {"inverter": InverterParams(V_0=1.0, r_on=0.1)}),
            "delay 2 periods": (paper, paper, {"inverter": InverterParams(delay=2)}),
            "sensors": (paper, paper, {"sensors": sensors}),
        }
    )
    return effects


def effect_throughput(controller: str, effect: str, repeats: int) -> float:
    motor, design, kwargs = _effects()[effect]
    sc = tracking()
    inv = kwargs.get("inverter", InverterParams())
    if INTEGRATOR is not None:  # else the engine's default (and code without the option)
        kwargs = {**kwargs, "sim": SimulationParams(integrator=INTEGRATOR)}
    simulate(make_controller(controller, design, inv), sc, motor=motor, **kwargs)
    times = []
    for _ in range(repeats):
        ctrl = make_controller(controller, design, inv)
        t0 = clock()
        simulate(ctrl, sc, motor=motor, **kwargs)
        times.append(clock() - t0)
    return sc.t_end / statistics.median(times)


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def startup(controller: str, repeats: int) -> tuple[float, float]:
    exe = Path(sys.executable).with_name("pmsmlab")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pmsmlab.cli.main"]
    times, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats + 1):
            t0, c0 = time.perf_counter(), _children_cpu()
            subprocess.run(
                cmd
                + ["simulate", "--scenario", "tracking", "--controller", controller, "--out", tmp],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            if i:  # the first run may fill caches
                times.append(time.perf_counter() - t0)
                cpus.append(_children_cpu() - c0)
    return statistics.median(times), statistics.median(cpus)


def main() -> None:
    global clock, H_MAX, INTEGRATOR, CONTROLLERS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument(
        "--effects", action="store_true", help="only the per-effect throughput table (section 3)"
    )
    ap.add_argument(
        "--clock",
        choices=tuple(CLOCK),
        default="wall",
        help="time the simulations by wall clock or process CPU time [wall]",
    )
    ap.add_argument("--no-startup", action="store_true", help="skip section 2")
    ap.add_argument(
        "--controllers",
        help="comma-separated controllers of section 1 [open-loop,pi-1,pi-2,mpc-1,mpc-2]",
    )
    ap.add_argument(
        "--h-max",
        type=float,
        default=H_MAX,
        help="RK4 sub-step bound of section 1, s (to see what the integrator costs) [the engine's]",
    )
    ap.add_argument(
        "--integrator",
        choices=("rk4", "exact"),
        help="interval integrator of section 1 (SimulationParams.integrator) [the engine's]",
    )
    args = ap.parse_args()
    if args.controllers:
        CONTROLLERS = tuple(args.controllers.split(","))
    clock = CLOCK[args.clock]
    H_MAX = args.h_max
    INTEGRATOR = args.integrator
    if args.effects:
        print(
            f"switched throughput with one plant effect on, 3 s tracking, median of "
            f"{args.repeats} (simulated s per {args.clock} s, integrator "
            f"{INTEGRATOR or 'default'})"
        )
        print(f"{'effect':<16} {'pi-1':>10} {'mpc-1':>10}")
        for effect in _effects():
            print(
                f"{effect:<16} {effect_throughput('pi-1', effect, args.repeats):10.1f} "
                f"{effect_throughput('mpc-1', effect, args.repeats):10.1f}"
            )
        return
    print(
        f"engine throughput, 3 s tracking scenario, median of {args.repeats} runs "
        f"({args.clock} clock, h_max {H_MAX:g} s, integrator {INTEGRATOR or 'default'})"
    )
    if _has_compiled_loop():  # Python loop and compiled loop (issue 11) side by side
        print(
            f"{'controller':<12} {'switched py':>12} {'switched c':>11} {'average py':>11} "
            f"{'average c':>10}   (simulated s / {args.clock} s; c = compiled loop where "
            f"the controller has one)"
        )
        for name in CONTROLLERS:
            row = [
                throughput(name, mod, args.repeats, eng)
                for mod in ("switched", "average")
                for eng in ("python", "auto")
            ]
            print(f"{name:<12} {row[0]:12.1f} {row[1]:11.1f} {row[2]:11.1f} {row[3]:10.1f}")
    else:
        print(
            f"{'controller':<12} {'switched':>14} {'average':>14}   (simulated s / {args.clock} s)"
        )
        for name in CONTROLLERS:
            sw = throughput(name, "switched", args.repeats)
            av = throughput(name, "average", args.repeats)
            print(f"{name:<12} {sw:14.1f} {av:14.1f}")
    if args.no_startup:
        return
    print(
        f"\nfresh `pmsmlab simulate` process (3 s tracking, switched, CSV+JSON+PNG), "
        f"median of {args.repeats}"
    )
    for name in CONTROLLERS:
        wall, cpu = startup(name, args.repeats)
        print(f"{name:<12} {wall:8.2f} s wall {cpu:8.2f} s CPU")


if __name__ == "__main__":
    main()
