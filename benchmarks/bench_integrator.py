"""Cost of the plant's interval integration per switched period, by integrator.

Run: ``.venv/bin/python benchmarks/bench_integrator.py [--repeats 7] [--periods 20000]
[--effects]``

A compiled loop over ``--periods`` periods of the paper's plant under an open-loop dq
command ``(0, 100) V`` turned into αβ at the period's modulator angle (as the engine does),
its seven SVM intervals each integrated by :func:`pmsmlab.plant.kernel.integrate_interval`
(``switched``; ``average``: one interval of ``T_s``). ``exact/per``: the period through
:func:`pmsmlab.plant.exact_period.exact_period`, the engine's switched path with the exact
integrator, which also writes the seven phase-current rows (the other rows leave them
out). The same loop without the integration (SVM only) is timed too and subtracted, so
"integration" is what the integrator costs per period. Process CPU time (the machine is
shared), median of ``--repeats``, after a warm-up that compiles.

``--effects``: the whole plant period (:func:`pmsmlab.plant.kernel.period_step`, switched,
the same open-loop command) on the paper's plant and with each effect the exact
integrator now covers switched on alone (a salient motor, a two-mass shaft, dead time
with device drops, the dynamometer on a 20 rad/s² ramp with a 1 rad/s, 5 Hz sine), by
each integrator: CPU µs per period and simulated s per CPU s of
the plant alone.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numba as nb
import numpy as np

from pmsmlab.engine.scenario import tracking
from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.plant import records
from pmsmlab.plant.dynamometer import Dynamometer
from pmsmlab.plant.exact_period import exact_period
from pmsmlab.plant.kernel import ROWS_NONIDEAL, integrate_interval, period_step
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state
from pmsmlab.plant.svm import svm_period, switching_intervals
from pmsmlab.plant.transforms import inverse_park


@nb.njit  # not cached: a cached caller keeps the kernel code it was compiled with
def _loop(x, p, steps, n, switched, integrate):
    p = p[0]
    T_s, V_dc = p.inverter.T_s, p.inverter.V_dc
    dt = np.empty(7)
    v_ab = np.empty((7, 2))
    acc = 0.0
    for k in range(n):
        s = x[0]
        theta = s["theta_e"] + 0.5 * p.motor.n_p * s["w_m"] * T_s
        v_al, v_be = inverse_park(0.0, 100.0, theta)
        t = k * T_s
        if switched:
            switching_intervals(v_al, v_be, V_dc, T_s, dt, v_ab)
            for i in range(7):
                if integrate and dt[i] > 0.0:
                    integrate_interval(x, t, dt[i], v_ab[i, 0], v_ab[i, 1], p, steps)
                acc += v_ab[i, 0] * dt[i]
                t += dt[i]
        elif integrate:
            integrate_interval(x, t, T_s, v_al, v_be, p, steps)
        if not integrate:  # advance the angle so the SVM sees the same sectors
            s["theta_e"] += 0.02
    return acc


@nb.njit  # not cached (see _loop)
def _loop_period(x, p, steps, n, fine):
    """The switched loop through :func:`exact_period` (what ``period_step`` calls with
    ``integrator = "exact"``): the seven intervals and their phase-current rows."""
    p = p[0]
    T_s, V_dc = p.inverter.T_s, p.inverter.V_dc
    acc = 0.0
    for k in range(n):
        s = x[0]
        theta = s["theta_e"] + 0.5 * p.motor.n_p * s["w_m"] * T_s
        v_al, v_be = inverse_park(0.0, 100.0, theta)
        limited, edges, v_a, v_b = svm_period(v_al, v_be, V_dc, T_s)
        exact_period(x, k * T_s, edges, v_a, v_b, p, steps, fine, 0)
        acc += v_a[0]
    return acc


@nb.njit  # not cached (see _loop)
def _loop_step(x, p, steps, n, fine, log):
    """``n`` plant periods through :func:`period_step` under the command (0, 100) V."""
    acc = 0.0
    for k in range(n):
        i_d, i_q, w_m, status = period_step(k, 0.0, 100.0, x, p, steps, fine, log, 0)
        acc += i_q
    return acc


def _effect_plants() -> dict:
    """Plant name -> keyword arguments of :func:`pmsmlab.plant.records.plant_record`."""
    from pmsmlab.params import MechanicsParams, SalientMotorParams

    return {
        "paper": {},
        "salient": {"motor": SalientMotorParams(L_d=30e-3, L_q=50e-3)},
        "two-mass": {
            "motor": MotorParams(J=0.1066),
            "mechanics": MechanicsParams(J_L=0.05, K_sh=500.0, D_sh=0.5),
        },
        "dead time": {"inverter": InverterParams(dead_time=5e-6, V_0=1.0, r_on=0.1)},
        "dyno": {
            "dyno": Dynamometer.from_parts(ramps=[(0.0, 1.0, 0.0, 20.0)], sine=(1.0, 5.0, 0.0))
        },
    }


def plant_period(plant: str, integrator: str, n: int, repeats: int) -> float:
    """CPU µs per switched plant period of ``plant`` (:func:`_effect_plants`)."""
    kw = _effect_plants()[plant]
    sim = SimulationParams(modulation="switched", integrator=integrator)
    load, steps = tracking().load.packed()
    dyno = kw.get("dyno")
    if dyno is not None:  # the speed imposed: no load, the profile's segments in the table
        load, steps = LoadTorque().packed()
        steps = dyno.table(steps)
    rec = pack(
        records.plant_record(
            kw.get("motor", MotorParams()),
            kw.get("inverter", InverterParams()),
            sim,
            load,
            kw.get("mechanics"),
            dyno=None if dyno is None else dyno.record(),
        )
    )
    fine = np.empty((ROWS_NONIDEAL, 4))
    log = np.zeros(1, dtype=initial_state().dtype)
    _loop_step(initial_state(), rec, steps, 10, fine, log)
    times = []
    for _ in range(repeats):
        x = initial_state()
        t0 = time.process_time()
        _loop_step(x, rec, steps, n, fine, log)
        times.append(time.process_time() - t0)
    return 1e6 * statistics.median(times) / n


def per_period(
    integrator: str, modulation: str, n: int, repeats: int, integrate: bool, period: bool = False
) -> float:
    """CPU µs per period (median of ``repeats``); ``period``: through :func:`exact_period`."""
    sim = SimulationParams(modulation=modulation, integrator=integrator)
    load, steps = tracking().load.packed()
    rec = pack(records.plant_record(MotorParams(), InverterParams(), sim, load))
    fine = np.empty((7, 4))
    if period:
        _loop_period(initial_state(), rec, steps, 10, fine)
    else:
        _loop(initial_state(), rec, steps, 10, modulation == "switched", integrate)
    times = []
    for _ in range(repeats):
        x = initial_state()
        t0 = time.process_time()
        if period:
            _loop_period(x, rec, steps, n, fine)
        else:
            _loop(x, rec, steps, n, modulation == "switched", integrate)
        times.append(time.process_time() - t0)
    return 1e6 * statistics.median(times) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--periods", type=int, default=20000)
    ap.add_argument("--effects", action="store_true", help="only the plant period per effect")
    args = ap.parse_args()
    if args.effects:
        T_s = InverterParams().T_s
        print(
            f"plant period (period_step, switched, open-loop (0, 100) V from rest, tracking "
            f"load), {args.periods} periods, CPU, median of {args.repeats}"
        )
        print(f"{'plant':<10} {'integrator':<10} {'µs/period':>10} {'sim s/CPU s':>12}")
        for plant in _effect_plants():
            for integrator in ("rk4", "exact"):
                us = plant_period(plant, integrator, args.periods, args.repeats)
                print(f"{plant:<10} {integrator:<10} {us:10.3f} {1e6 * T_s / us:12.0f}")
        return
    print(
        f"interval integration per period, paper's plant, open-loop (0, 100) V, "
        f"{args.periods} periods, CPU µs, median of {args.repeats}"
    )
    print(f"{'modulation':<10} {'integrator':<10} {'loop':>8} {'SVM only':>9} {'integration':>12}")
    for modulation in ("switched", "average"):
        bare = per_period("rk4", modulation, args.periods, args.repeats, False)
        for integrator in ("rk4", "exact"):
            full = per_period(integrator, modulation, args.periods, args.repeats, True)
            print(
                f"{modulation:<10} {integrator:<10} {full:8.3f} {bare:9.3f} "
                f"{max(full - bare, 0.0):12.3f}"
            )
        if modulation == "switched":  # the engine's exact path: per period, rows logged
            full = per_period("exact", modulation, args.periods, args.repeats, True, True)
            print(
                f"{modulation:<10} {'exact/per':<10} {full:8.3f} {bare:9.3f} "
                f"{max(full - bare, 0.0):12.3f}"
            )
    assert math.isfinite(bare)


if __name__ == "__main__":
    main()
