"""Where the constrained MPC's time per sample goes: QP build, DAQP update, DAQP solve, the
rest of the step, and the plant with the engine's loop.

Run (from the repository root)::

    PYTHONPATH=src python benchmarks/bench_qp_split.py [--repeats 7] [--t-end 3.0]

One default run of ``mpc-1c`` on ``tracking(t_end)`` (switched, the default integrator,
the compiled loop) gives the samples the controller saw (ideal sensors: ``i_d, i_q, w_m,
θ_e`` of the result) and the commands it gave. Compiled loops then replay those samples
through the parts of :func:`pmsmlab.control.mpc_qp_step.qp_step`, each from the same
state at every sample as in the run (the command history and the previous sample set
from the run's record), timed by the process's CPU time around each loop, median of
``--repeats``, per sample:

- ``model``: the augmented prediction model at the measured speed (eq. 14);
- ``build``: :func:`~pmsmlab.control.mpc_qp_step.build_sample` (the model, the start
  state, the references, the whole QP);
- ``+ DAQP``: the build and :func:`~pmsmlab.control.mpc_qp_step.solve_sample` (DAQP's
  update and solve of the QP without its current rows, the check of those rows, and the
  whole QP when one is violated);
- ``step``: the whole ``qp_step`` (the run's controller, bookkeeping included);
- ``run``: the whole ``simulate`` per period, so ``run − step`` is the plant, the
  modulator and the engine's loop (PI-1's run is printed for comparison).

The replayed step's commands are checked against the run's (equal to 1e-9), so the parts
time the run's own QPs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numba as nb
import numpy as np

from pmsmlab.control.mpc_qp_step import augmented_prediction, build_sample, qp_step, solve_sample
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate


@nb.njit(cache=True)
def _set_sample_state(s, j, i_d, i_q, w_m, v_d, v_q):
    """The state before sample ``j`` of the run: the previous sample and command."""
    st = s.state[0]
    if j > 0:
        st.started = 1.0
        st.i_d = i_d[j - 1]
        st.i_q = i_q[j - 1]
        st.w_m = w_m[j - 1]
        s.hist[0, 0] = v_d[j - 1]
        s.hist[0, 1] = v_q[j - 1]


@nb.njit(cache=True)
def _replay(part, c, s, i_d, i_q, w_m, theta, w_ref, v_d, v_q):
    """``part`` 0: the model only, 1: build, 2: build + DAQP, 3: the whole step (from the
    run's state at every sample); returns a checksum (the commands' error for part 3)."""
    acc = 0.0
    mc = c.mpc[0]
    for j in range(i_d.shape[0]):
        _set_sample_state(s, j, i_d, i_q, w_m, v_d, v_q)
        if part == 0:
            A, B = augmented_prediction(mc, mc.n_p * w_m[j], i_d[j], i_q[j])
            acc += A[0, 0] + B[0, 0]
        elif part == 3:
            a, b, _ = qp_step(c, s, j, i_d[j], i_q[j], w_m[j], theta[j], w_ref)
            acc += abs(a - v_d[j]) + abs(b - v_q[j])
        else:
            build_sample(c, s, j, i_d[j], i_q[j], w_m[j], theta[j], w_ref)
            if part == 1:
                acc += s.G[1, 1]
            else:
                solve_sample(c, s)
                acc += s.z[1]
    return acc


def _median_s(fn, repeats: int) -> float:
    """Median CPU time of ``fn()`` (s): the process's, so that other jobs on the machine
    count less than by the wall clock."""
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed repeats per row (median)")
    ap.add_argument("--t-end", type=float, default=3.0, help="simulated time of the run (s)")
    args = ap.parse_args(argv)
    print("command:", " ".join([os.path.basename(sys.executable), *sys.argv]))
    print("load average before:", " ".join(f"{x:.2f}" for x in os.getloadavg()))
    sc = tracking(t_end=args.t_end)
    runs = {}
    for name in ("mpc-1c", "pi-1"):
        ctrl = make_controller(name)
        simulate(ctrl, sc)  # warm-up: compiled, caches warm
        runs[name] = _median_s(lambda ctrl=ctrl: simulate(ctrl, sc), args.repeats)
    ctrl = make_controller("mpc-1c")
    r = simulate(ctrl, sc)
    n = r.i_d.size
    data = (r.i_d, r.i_q, r.w_m, r.theta_e, np.ascontiguousarray(r.w_ref), r.v_d, r.v_q)
    per = {}
    for part, label in enumerate(("model", "build", "+ DAQP", "step")):
        ctrl.reset()
        c, s = ctrl.compiled_step()[1:3]

        def run(part=part, c=c, s=s):
            return _replay(part, c, s, *data)

        if part == 3:
            ctrl.reset()
            assert run() <= 1e-9 * n, "the replay does not repeat the run"
        run()
        per[label] = _median_s(run, args.repeats) / n * 1e6
    print("load average after:", " ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(
        f"\nmpc-1c on tracking({args.t_end:g} s), {n} samples; µs per sample, median of "
        f"{args.repeats}"
    )
    step = per["step"]
    rows = [
        ("prediction model (eq. 14)", per["model"]),
        ("QP build (model included)", per["build"]),
        ("DAQP (solve_sample)", per["+ DAQP"] - per["build"]),
        ("rest of the step", step - per["+ DAQP"]),
        ("whole step", step),
        ("plant, modulator, loop (run − step)", runs["mpc-1c"] / n * 1e6 - step),
        ("whole run per period", runs["mpc-1c"] / n * 1e6),
        ("PI-1 whole run per period", runs["pi-1"] / n * 1e6),
    ]
    for label, us in rows:
        print(f"{label:<40} {us:8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
