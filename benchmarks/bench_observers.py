"""Cost of one observer step inside compiled code, and of one call from Python.

Run (from the repository root)::

    PYTHONPATH=src python benchmarks/bench_observers.py [--repeats 9] [--samples 200000]

Each observer's ``update`` (the compiled step on its records, as a compiled loop would
inline it) runs over ``--samples`` samples of the 2.2 kW IPMSM's sampled steady state at
0.5 p.u. (750 r/min, i_d = −2 A, i_q = 5 A: the closed form of
:func:`pmsmlab.observers.linear.sampled_steady_state`, the currents and voltages the plant
gives at that point) inside one compiled driver loop; the time per sample is the loop's
wall time over its samples, median and minimum of ``--repeats`` repeats, in ns (the
driver's own loop over the arrays, without a step, is the first row). The last column
compares it with the compiled engine loop's period (0.8 µs for MPC-1 switched,
docs/benchmarks.md): the target is an observer under 30 % of it. Then the Python call of
``step`` (one-element record arrays), with :mod:`timeit`.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
import timeit

import numba as nb
import numpy as np

from pmsmlab.observers import injection, mechanical, ortega, reduced_order
from pmsmlab.observers.linear import sampled_steady_state
from pmsmlab.params import InverterParams, SalientMotorParams
from pmsmlab.plant.transforms import inverse_park

IPMSM = SalientMotorParams(R=3.6, L_d=0.036, L_q=0.051, J=0.015, B_m=0.0, P=6, k_e=3 * 0.545)
#: The compiled engine loop's period, MPC-1 switched (docs/benchmarks.md), µs.
LOOP_US = 0.8


def signals(n: int) -> tuple[np.ndarray, ...]:
    """Angle, αβ currents and αβ voltages of the sampled steady state, ``n`` samples."""
    inv = InverterParams()
    w_r = 3 * 0.5 * 2 * math.pi * 25.0
    ss = sampled_steady_state(IPMSM, w_r, -2.0, 5.0, inv.T_s)
    th = np.arange(n) * w_r * inv.T_s
    i = np.array([inverse_park(-2.0, 5.0, t) for t in th])
    u = np.array([inverse_park(ss.v_d, ss.v_q, t - 0.5 * w_r * inv.T_s) for t in th])
    return th, i[:, 0].copy(), i[:, 1].copy(), u[:, 0].copy(), u[:, 1].copy()


def driver(update):
    """A compiled loop running ``update`` over the samples (``update`` a compile-time
    constant of it, so inlined as a compiled engine loop would; returns a checksum)."""

    @nb.njit
    def drive(c, s, i_a, i_b, u_a, u_b):
        acc = 0.0
        for k in range(i_a.size):
            th, w = update(c[0], s[0], i_a[k], i_b[k], u_a[k], u_b[k])
            acc += th
        return acc

    return drive


@nb.njit(cache=True)
def drive_mechanical(c, s, th, i_a, i_b):
    """The speed and load-torque observer over the samples (the angle measured)."""
    acc = 0.0
    for k in range(i_a.size):
        t, w = mechanical.update(c[0], s[0], th[k], i_a[k], i_b[k])
        acc += w
    return acc


@nb.njit(cache=True)
def drive_empty(i_a, i_b, u_a, u_b):
    """The driver's loop alone."""
    acc = 0.0
    for k in range(i_a.size):
        acc += i_a[k] + i_b[k] + u_a[k] + u_b[k]
    return acc


def timed(run, repeats: int, n: int) -> tuple[float, float]:
    """Median and minimum time per sample (ns) of ``run()`` over ``repeats``."""
    run()  # compile / warm
    t = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        t.append((time.perf_counter() - t0) / n * 1e9)
    return statistics.median(t), min(t)


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--samples", type=int, default=200_000)
    a = ap.parse_args()
    n = a.samples
    th, i_a, i_b, u_a, u_b = signals(n)
    inv = InverterParams()
    print(f"observer step in a compiled loop, {n} samples, median/min of {a.repeats} (ns)")
    print(f"{'':16s} {'median':>8s} {'min':>8s} {'of 0.8 us':>10s}")
    med, mn = timed(lambda: drive_empty(i_a, i_b, u_a, u_b), a.repeats, n)
    print(f"{'(loop only)':16s} {med:8.1f} {mn:8.1f}")
    calls = {}
    for name, mod in (
        ("ortega", ortega),
        ("reduced_order", reduced_order),
        ("injection", injection),
    ):
        c = mod.coefficients(IPMSM, inv)
        s = mod.initial_state(c, 0.0, 0.5 * 2 * math.pi * 25.0, i_a[0], i_b[0])

        drive = driver(mod.update)

        def run(drive=drive, c=c, s=s):
            return drive(c, s, i_a, i_b, u_a, u_b)

        med, mn = timed(run, a.repeats, n)
        print(f"{name:16s} {med:8.1f} {mn:8.1f} {med / (10 * LOOP_US):9.1f} %")
        calls[name] = (mod, c, s)
    c = mechanical.coefficients(IPMSM, inv)
    s = mechanical.initial_state(c, 0.0, 0.5 * 2 * math.pi * 25.0)
    med, mn = timed(lambda: drive_mechanical(c, s, th, i_a, i_b), a.repeats, n)
    print(f"{'mechanical':16s} {med:8.1f} {mn:8.1f} {med / (10 * LOOP_US):9.1f} %")
    print("\none step called from Python (µs, median of repeats of 20000 calls)")
    for name, (mod, c, s) in calls.items():
        args = (c, s, float(i_a[5]), float(i_b[5]), float(u_a[5]), float(u_b[5]))
        mod.step(*args)
        t = timeit.repeat(
            lambda mod=mod, args=args: mod.step(*args), number=20000, repeat=a.repeats
        )
        print(f"{name:16s} {statistics.median(t) / 20000 * 1e6:8.3f}")


if __name__ == "__main__":
    main()
