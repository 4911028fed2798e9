"""Cost of one controller step, and engine throughput with each controller in the loop.

Run (from the repository root)::

    PYTHONPATH=src python benchmarks/bench_controllers.py [--repeats 7] [--calls 20000]

1. One ``Controller.step`` call in isolation, for the presets ``pi-1``, ``pi-2``, ``mpc-1``
   and ``mpc-2``, at the tracking operating point (10 rad/s, 20 N m: i_q = 2.38 A). The
   measured speed cycles through 1024 values within ±0.5 rad/s of 10 rad/s, so the MPC
   rebuilds its prediction model and gain (eq. 19) for a different ω_r at every call, as it
   does in the loop. Each repeat times ``--calls`` calls with :mod:`timeit` (the time per
   call is the repeat's total over its calls); the table gives the median and the minimum
   over ``--repeats`` repeats, in µs. Three reference rows: a no-op Python call with the same
   signature (the floor of any controller called from the engine's Python loop), the bare
   compiled MPC increment (the math without the Python method around it), and the MPC with
   ``H``, ``Φ`` and the full gain formed explicitly each step (``MPC.matrices``).
2. Engine throughput: simulated seconds per wall second on the 3 s tracking scenario,
   switched and average modulation, median of ``--engine-repeats`` (5) runs after one
   warm-up run (which also fills the numba cache).

3. The constrained MPC (``mpc-1c``, a DAQP QP per sample): every ``step`` call of a whole
   run timed with ``time.perf_counter_ns`` inside the engine's interpreted loop (the
   Python ``step``, which calls the compiled step: the Python call is in the figure), on
   the ``tracking`` and ``large-step`` scenarios (after one warm-up run of each), median
   and 99th percentile over all calls of ``--qp-runs`` runs; target median < 20 µs, p99 <
   100 µs. The same for ``mpc-1c --prediction exact`` (the exact model, a 5×5 matrix
   exponential, rebuilt every sample) and for MPC-1 as reference. ``--only-constrained``
   prints this section alone; ``bench_qp_split.py`` splits the compiled step's time.

The paper's budget is printed beside the numbers: its MPC took at most 0.1 ms = 100 µs, 10 %
of the 1 ms control period, in computer simulation; this project's target is < 10 µs per
MPC step.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
import timeit
from collections.abc import Callable

import numpy as np
from bench_engine import throughput  # same folder: one definition of throughput

from pmsmlab.control.mpc_increment import first_increment
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import get_scenario
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import MotorParams

PRESETS = ("pi-1", "pi-2", "mpc-1", "mpc-2")
#: The paper's computation time of the MPC step (s): 10 % of T_s = 1 ms.
PAPER_BUDGET_US = 100.0
#: This project's target for one MPC step (µs).
TARGET_US = 10.0

W_OP = 10.0  # rad/s
T_L_OP = 20.0  # N m


def _operating_inputs(n: int = 1024) -> tuple[float, float, np.ndarray]:
    m = MotorParams()
    i_q = (T_L_OP + m.B_m * W_OP) / (1.5 * m.k_e)
    rng = np.random.default_rng(0)
    speeds = W_OP + rng.uniform(-0.5, 0.5, n)
    return 0.0, i_q, speeds


def _per_call_us(
    run: Callable[[], None], calls_per_run: int, number: int, repeats: int
) -> tuple[float, float]:
    """Median and minimum over ``repeats`` of the time per call (µs)."""
    run()  # warm-up (compilation, caches)
    totals = timeit.repeat(run, number=number, repeat=repeats)
    per = [1e6 * tot / (number * calls_per_run) for tot in totals]
    return statistics.median(per), min(per)


def bench_step(name: str, calls: int, repeats: int) -> tuple[float, float]:
    """Time per ``step`` call (µs) of controller ``name`` at the operating point."""
    ctrl = make_controller(name)
    i_d, i_q, speeds = _operating_inputs()
    k = 100
    w_ref = np.full(k + 1 + ctrl.preview + 1, W_OP)
    step = ctrl.step
    ctrl.reset()
    for w in speeds[:10]:  # leave the first-step branch behind
        step(k, i_d, i_q, w, w_ref)
    seq = [float(w) for w in speeds]

    def run() -> None:
        for w in seq:
            step(k, i_d, i_q, w, w_ref)

    return _per_call_us(run, len(seq), max(1, calls // len(seq)), repeats)


def bench_noop(calls: int, repeats: int) -> tuple[float, float]:
    """A Python call with the ``step`` signature that does nothing (µs)."""
    _, i_q, speeds = _operating_inputs()
    w_ref = np.full(200, W_OP)
    seq = [float(w) for w in speeds]

    def step(k: int, i_d: float, i_q: float, w_m: float, w_ref: np.ndarray) -> tuple[float, float]:
        return 0.0, 0.0

    def run() -> None:
        for w in seq:
            step(100, 0.0, i_q, w, w_ref)

    return _per_call_us(run, len(seq), max(1, calls // len(seq)), repeats)


def _mpc_at_operating_point():
    """An MPC-1, its augmented state and Y_ref at the operating point, and the sequence of
    electrical speeds (rad/s) the calls cycle through."""
    ctrl = make_controller("mpc-1")
    _, _, speeds = _operating_inputs()
    x = np.array([0.0, 0.0, 0.0, 0.0, W_OP])
    Y = np.zeros(2 * ctrl.N)
    Y[1::2] = W_OP
    seq = [float(ctrl.motor.n_p) * float(w) for w in speeds]
    return ctrl, x, Y, seq


def bench_kernel(calls: int, repeats: int) -> tuple[float, float]:
    """The compiled increment of eq. (19) alone, gain rebuilt at each ω_r (µs)."""
    ctrl, x, Y, seq = _mpc_at_operating_point()
    c = ctrl.coefficients[0]
    x_t = tuple(float(v) for v in x)

    def run() -> None:
        for w_r in seq:
            first_increment(c, w_r, x_t, Y, 0.0)

    return _per_call_us(run, len(seq), max(1, calls // len(seq)), repeats)


def bench_explicit(calls: int, repeats: int) -> tuple[float, float]:
    """``H``, ``Φ`` and the full gain formed explicitly, then eq. (19) (µs)."""
    ctrl, x, Y, seq = _mpc_at_operating_point()
    seq = seq[:64]

    def run() -> None:
        for w_r in seq:
            mats = ctrl.matrices(w_r)
            mats["K"][:2] @ (Y - mats["Phi"] @ x)

    return _per_call_us(run, len(seq), max(1, calls // (20 * len(seq))), repeats)


#: Targets of the constrained MPC step (µs): median, 99th percentile.
QP_TARGET_US = (20.0, 100.0)


def _timed_run(name: str, scenario: str, **options) -> list[int]:
    """Per-call times (ns) of the step over one run of the interpreted loop (which calls a
    record controller's ``step_with_flags``)."""
    ctrl = make_controller(name, **options)
    steps: list[int] = []
    inner = ctrl.step_with_flags
    clock = time.perf_counter_ns

    def timed(k, i_d, i_q, w_m, theta_e, w_ref):
        t0 = clock()
        out = inner(k, i_d, i_q, w_m, theta_e, w_ref)
        steps.append(clock() - t0)
        return out

    ctrl.step_with_flags = timed
    simulate(ctrl, get_scenario(scenario), engine="python")
    return steps


def bench_constrained(runs: int) -> None:
    """Print the median and p99 of the constrained step (section 3 of the docstring)."""
    print(
        f"\nconstrained MPC step inside the engine loop (µs per call; all calls of {runs} "
        "runs per scenario, after a warm-up run)"
    )
    print(f"{'controller / scenario':<36} {'median':>8} {'p99':>8} {'max':>8}   target")
    for name, opts in (("mpc-1c", {}), ("mpc-1c", {"prediction": "exact"}), ("mpc-1", {})):
        label = name + (" exact" if opts else "")
        target = name == "mpc-1c" and not opts
        every: list[int] = []
        for sc in ("tracking", "large-step"):
            _timed_run(name, sc, **opts)  # warm-up
            times: list[int] = []
            for _ in range(runs):
                times += _timed_run(name, sc, **opts)
            every += times
            if not opts:
                _print_row(f"{label}.step / {sc}", times, target)
        _print_row(f"{label}.step / both", every, target)


def _print_row(label: str, ns: list[int], target: bool) -> None:
    us = np.asarray(ns) / 1e3
    med, p99, mx = np.median(us), np.percentile(us, 99), np.max(us)
    note = ""
    if target:
        ok = med < QP_TARGET_US[0] and p99 < QP_TARGET_US[1]
        note = f"median < {QP_TARGET_US[0]:g}, p99 < {QP_TARGET_US[1]:g}: " + (
            "meets" if ok else "MISSES"
        )
    print(f"{label:<36} {med:8.2f} {p99:8.2f} {mx:8.1f}   {note}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timeit repeats per step row")
    ap.add_argument("--calls", type=int, default=20000, help="calls per timeit repeat")
    ap.add_argument("--engine-repeats", type=int, default=5)
    ap.add_argument("--qp-runs", type=int, default=3, help="timed runs per scenario (QP)")
    ap.add_argument(
        "--only-constrained", action="store_true", help="only the constrained-MPC section"
    )
    args = ap.parse_args()
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"{platform.machine()} {platform.processor() or ''}".rstrip()
    )
    if args.only_constrained:
        bench_constrained(args.qp_runs)
        return
    print(
        f"\none controller step at 10 rad/s, 20 N m (µs per call; timeit, "
        f"{args.repeats} repeats of ~{args.calls} calls)"
    )
    print(f"{'controller':<36} {'median':>8} {'min':>8}   budget")
    rows: list[tuple[str, tuple[float, float], str]] = []
    for name in PRESETS:
        note = ""
        if name.startswith("mpc"):
            note = f"paper {PAPER_BUDGET_US:g} µs, target < {TARGET_US:g} µs"
        rows.append((f"{name}.step", bench_step(name, args.calls, args.repeats), note))
    rows.append(("(floor: no-op Python call)", bench_noop(args.calls, args.repeats), ""))
    rows.append(("(first_increment kernel alone)", bench_kernel(args.calls, args.repeats), ""))
    rows.append(
        ("(MPC with H, Phi, K formed each step)", bench_explicit(args.calls, args.repeats), "")
    )
    for label, (med, lo), note in rows:
        if note:
            verdict = "meets target" if med < TARGET_US else "MISSES target"
            note = f"{note}: {verdict}, {med / PAPER_BUDGET_US:.1%} of the paper's budget"
        print(f"{label:<36} {med:8.2f} {lo:8.2f}   {note}")
    print(
        f"\nengine throughput, 3 s tracking scenario, median of {args.engine_repeats} runs "
        "(simulated s / wall s)"
    )
    print(f"{'controller':<12} {'switched':>10} {'average':>10}")
    for name in ("open-loop", *PRESETS):
        sw = throughput(name, "switched", args.engine_repeats)
        av = throughput(name, "average", args.engine_repeats)
        print(f"{name:<12} {sw:10.1f} {av:10.1f}")
    print("real time = 1.0; one simulated second has 1000 control periods")
    bench_constrained(args.qp_runs)


if __name__ == "__main__":
    main()
