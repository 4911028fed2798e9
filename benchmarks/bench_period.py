"""Where the compiled loop's period goes: the MPC-1 (or PI-1) loop on the 3 s tracking
run, switched, with pieces of the period switched off.

Run: ``.venv/bin/python benchmarks/bench_period.py [--controller mpc-1] [--repeats 15]
[--parts]``

``--parts`` instead times pieces alone: :func:`pmsmlab.plant.svm.svm_period`, the
interval-start phase-current rows with and without their trigonometry, the record copy,
and one RK4 sub-step through ``integrate_interval`` against a direct ``_rk4_rigid`` call
(the interval call's own cost).

The run's arrays are taken from one ``simulate()`` call; each variant is a copy of the
engine's compiled loop (:func:`pmsmlab.engine.loop.run_periods` with the controller's
step) around a copy of the switched path of
:func:`pmsmlab.plant.kernel.period_step` in which the named pieces are left out, timed
over the whole run by the process's CPU time (median of ``--repeats``, from the same
initial state each time). Without the integration the plant stands still; that changes
what the controller computes with, not how much. The figures split the cost, they are
not runs to look at. Before them: the engine's own loop over the same arrays, the
controller's step alone over the run's samples, and a whole ``simulate()``.

Pieces: ``fine`` (the interval-start rows of the phase-current log: without it the rows
``[t, i_d, i_q, θ_e]`` are still written, without the trigonometry; ``fine-dq`` leaves
the rows out too), ``record`` (the state record copied into the sample log),
``integrate`` (the plant's integration of the seven intervals, with
``integrate_interval``'s own per-call work), ``control`` (the controller's step; the
run's recorded commands are applied instead, so the plant follows the same trajectory).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numba as nb
import numpy as np

from pmsmlab.control.registry import make_controller
from pmsmlab.engine import simulate as engine_simulate
from pmsmlab.engine.scenario import tracking
from pmsmlab.plant import kernel
from pmsmlab.plant.svm import svm_period
from pmsmlab.plant.transforms import inverse_park

PIECES = ("fine", "record", "integrate", "control")


def capture(controller: str) -> dict:
    """The arrays of the compiled run of ``controller`` (3 s tracking, switched)."""
    got: dict = {}
    original = engine_simulate.chunk_runner

    def spy(loop, ctrl, compiled, args):
        k0, x, p, steps, fine, log, flags, w_ref, c, s = args[:10]
        got.update(
            loop=loop,
            step=ctrl.compiled_step().step,
            args=args,
            x=x.copy(),
            c=c,
            state=s.copy(),
            p=p,
            steps=steps,
            fine=fine,
            log=log,
            flags=flags,
            w_ref=w_ref,
            k0=k0,
            n=log.shape[0],
        )
        return original(loop, ctrl, compiled, args)

    engine_simulate.chunk_runner = spy
    try:
        engine_simulate.simulate(make_controller(controller), tracking(), progress=False)
    finally:
        engine_simulate.chunk_runner = original
    return got


def make_step_alone(step):
    """The controller's compiled step over the run's recorded samples, nothing else."""

    @nb.njit
    def run(samples, w_ref, c, s):
        acc = 0.0
        for k in range(samples.shape[0]):
            i_d, i_q, w_m, theta = samples[k, 0], samples[k, 1], samples[k, 2], samples[k, 3]
            v_d, v_q, f = step(c, s, k, i_d, i_q, w_m, theta, w_ref)
            acc += v_d + v_q + f
        return acc

    return run


def make_loop(step, off: frozenset):  # noqa: C901 (one flag per piece)
    """A compiled loop over the whole run with the pieces ``off`` left out."""
    fine_on = "fine" not in off
    record_on = "record" not in off
    integrate_on = "integrate" not in off
    control_on = "control" not in off
    log_phase = kernel._log_phase_currents
    integrate = kernel.integrate_interval
    fine_dq = "fine" in off and "fine-dq" not in off

    @nb.njit
    def period(k, v_d, v_q, x, p, steps, fine, log, row):
        s = x[0]
        p = p[0]
        inv = p.inverter
        T_s = inv.T_s
        s["v_d"] = v_d
        s["v_q"] = v_q
        if record_on:
            log[row] = s
        t0 = k * T_s
        theta_mod = kernel.modulator_angle(s["theta_e"], p.motor.n_p * s["w_m"], T_s, 0)
        v_alpha, v_beta = inverse_park(v_d, v_q, theta_mod)
        status = 0
        limited, edges, v_a, v_b = svm_period(v_alpha, v_beta, inv.V_dc, T_s)
        if limited:
            status |= kernel.OVERMODULATION
        t = t0
        for i in range(7):
            dt = edges[i + 1] - edges[i]
            if fine_on:
                log_phase(fine, 7 * row + i, t, s)
            elif fine_dq:
                r = 7 * row + i
                fine[r, 0] = t
                fine[r, 1] = s["i_d"]
                fine[r, 2] = s["i_q"]
                fine[r, 3] = s["theta_e"]
            if integrate_on and dt > 0.0:
                integrate(x, t, dt, v_a[i], v_b[i], p, steps)
            t += dt
        if not (
            math.isfinite(s["i_d"])
            and math.isfinite(s["i_q"])
            and math.isfinite(s["w_m"])
            and math.isfinite(s["theta_e"])
            and math.isfinite(s["w_L"])
            and math.isfinite(s["theta_sh"])
        ):
            status |= kernel.NOT_FINITE
        if math.sqrt(s["i_d"] * s["i_d"] + s["i_q"] * s["i_q"]) > p.solver.i_trip:
            status |= kernel.TRIPPED
        return s["i_d"], s["i_q"], s["w_m"], status

    @nb.njit
    def loop(n, k0, x, p, steps, fine, log, flags, w_ref, c, cs, cmd):
        s = x[0]
        i_d, i_q, w_m = s["i_d"], s["i_q"], s["w_m"]
        status = 0
        for k in range(n):
            v_d = cmd[k, 0]
            v_q = cmd[k, 1]
            f = 0
            if control_on:
                v_d, v_q, f = step(c, cs, k, i_d, i_q, w_m, s["theta_e"], w_ref)
            i_d, i_q, w_m, status = period(k0 + k, v_d, v_q, x, p, steps, fine, log, k)
            flags[k] = f | status
            if status > kernel.OVERMODULATION:
                break
        return status

    return loop


@nb.njit
def _svm_loop(n):
    acc = 0.0
    for k in range(n):
        limited, e, v_a, v_b = svm_period(
            200.0 * math.cos(k * 0.01), 200.0 * math.sin(k * 0.01), 540.0, 1e-3
        )
        for i in range(7):
            acc += (e[i + 1] - e[i]) * v_a[i] + v_b[i]
    return acc


@nb.njit
def _rows_trig(fine, x, n):
    s = x[0]
    for k in range(n):
        for i in range(7):
            s["theta_e"] += 0.05
            kernel._log_phase_currents(fine, 7 * k + i, k * 1e-3, s)


@nb.njit
def _rows_dq(fine, x, n):
    s = x[0]
    for k in range(n):
        for i in range(7):
            s["theta_e"] += 0.05
            r = 7 * k + i
            fine[r, 0] = k * 1e-3
            fine[r, 1] = s["i_d"]
            fine[r, 2] = s["i_q"]
            fine[r, 3] = s["theta_e"]


@nb.njit
def _record(log, x, n):
    s = x[0]
    for k in range(n):
        s["theta_e"] += 0.05
        log[k] = s


@nb.njit
def _one_step_via_interval(x, p, steps, n):
    for k in range(n):
        kernel.integrate_interval(x, 0.1 + k * 1e-9, 1e-6, 10.0, 5.0, p[0], steps)


@nb.njit
def _one_step_direct(x, p, steps, n):
    q = p[0]
    for k in range(n):
        kernel._rk4_rigid(x[0], 0.1 + k * 1e-9, 1e-6, 1, 10.0, 5.0, 0.0, q)


def parts(g: dict, repeats: int) -> None:
    """Pieces of the period timed alone (ns per call or per period, CPU, median)."""
    from pmsmlab.plant.state import initial_state

    def per(f, args, calls):
        f(*args)
        times = []
        for _ in range(repeats):
            t0 = time.process_time()
            f(*args)
            times.append(time.process_time() - t0)
        return statistics.median(times) / calls * 1e9

    n = 3000
    fine = np.zeros((7 * n, 4))
    log = np.zeros(n, dtype=g["log"].dtype)
    x = initial_state(1.0, 2.0, 50.0)
    args = (initial_state(1.0, 2.0, 50.0), g["p"], g["steps"], 100_000)
    rows = [
        ("svm_period, one period (with 20 ns of test-input trig)", _svm_loop, (100_000,), 1e5),
        ("7 phase-current rows with trigonometry, per period", _rows_trig, (fine, x, n), n),
        ("7 rows [t, i_d, i_q, θ_e] without it, per period", _rows_dq, (fine, x, n), n),
        ("the state record into the sample log, per period", _record, (log, x, n), n),
        ("integrate_interval of one RK4 sub-step, per call", _one_step_via_interval, args, 1e5),
        ("_rk4_rigid of one sub-step, direct, per call", _one_step_direct, args, 1e5),
    ]
    print("pieces alone, CPU ns")
    for name, f, f_args, calls in rows:
        print(f"  {name:<58s} {per(f, f_args, calls):7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="mpc-1", choices=("mpc-1", "pi-1"))
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--parts", action="store_true", help="only the pieces timed alone")
    args = ap.parse_args()
    g = capture(args.controller)
    if args.parts:
        parts(g, args.repeats)
        return
    step = g["step"]
    variants = [
        (),
        ("fine",),
        ("fine", "fine-dq"),
        ("record",),
        ("control",),
        ("integrate",),
        ("integrate", "control"),
        ("integrate", "control", "fine", "fine-dq"),
        ("fine", "fine-dq", "record", "integrate", "control"),
    ]
    n = g["n"]
    cmd = np.column_stack([g["log"]["v_d"], g["log"]["v_q"]])  # the run's commands
    print(f"{args.controller}, switched, 3 s tracking ({n} periods), CPU µs per period")
    engine_loop = g["loop"]
    rest = g["args"][10:]
    times = []
    for _ in range(args.repeats + 1):
        x = g["x"].copy()
        state = g["state"].copy()
        t0 = time.process_time()
        engine_loop(0, n, g["k0"], x, g["p"], g["steps"], g["fine"], g["log"], g["flags"],
                    g["w_ref"], g["c"], state, *rest, np.zeros(2, np.int64))  # fmt: skip
        times.append(time.process_time() - t0)
    print(f"  {'the engine loop (' + engine_loop.__name__[:40] + ')':<60s} "
          f"{statistics.median(times[1:]) / n * 1e6:6.3f} µs")  # fmt: skip
    samples = np.column_stack([g["log"][f] for f in ("i_d", "i_q", "w_m", "theta_e")])
    step_alone = make_step_alone(step)
    times = []
    for _ in range(args.repeats + 1):
        state = g["state"].copy()
        t0 = time.process_time()
        step_alone(samples, g["w_ref"], g["c"], state)
        times.append(time.process_time() - t0)
    print(f"  {'the controller step alone (the run samples)':<60s} "
          f"{statistics.median(times[1:]) / n * 1e6:6.3f} µs")  # fmt: skip
    times = []
    for _ in range(args.repeats):
        ctrl = make_controller(args.controller)
        t0 = time.process_time()
        engine_simulate.simulate(ctrl, tracking(), progress=False)
        times.append(time.process_time() - t0)
    print(f"  {'simulate(), all of it':<60s} {statistics.median(times) / n * 1e6:6.3f} µs")
    base = None
    for off in variants:
        loop = make_loop(step, frozenset(off))
        times = []
        for r in range(args.repeats + 1):
            x = g["x"].copy()
            cstate = g["state"].copy()
            t0 = time.process_time()
            loop(n, g["k0"], x, g["p"], g["steps"], g["fine"], g["log"], g["flags"],
                 g["w_ref"], g["c"], cstate, cmd)  # fmt: skip
            if r:  # the first call compiles
                times.append(time.process_time() - t0)
        us = statistics.median(times) / n * 1e6
        base = us if base is None else base
        name = "everything" if not off else "without " + " + ".join(off)
        print(f"  {name:<60s} {us:6.3f} µs  ({base - us:+.3f}; min {min(times) / n * 1e6:.3f})")


if __name__ == "__main__":
    main()
