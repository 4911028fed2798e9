"""Throughput of pmsmlab's default ``simulate`` against motulator's ``Simulation.simulate``.

Run (from the repository root, in an environment where both are installed)::

    python benchmarks/bench_motulator.py [--repeats 5] [--motulator-repeats 3]
        [--t-end 3.0] [--no-paper-sampling] [--extra-integrator exact]

Both simulators run in this one process on the same drive and the same experiment, and the
script prints simulated seconds per second of each, by the process's CPU time
(``time.process_time``) and by the wall clock, the median of the runs after a warm-up (for
pmsmlab one full run per controller: numba compiled, caches warm; for motulator one 0.2 s
run), the ratios pmsmlab / motulator against the targets (MPC-1 and PI-1 at least 2000×,
``mpc-1c`` at least 1000×), the command line, the versions and the load average. Without
motulator importable it prints one line and exits 0.

pmsmlab runs ``simulate(make_controller(name), tracking(t_end))``: no option and no
environment variable (``PMSMLAB_INTEGRATOR`` and ``PMSMLAB_ENGINE`` are removed from this
process's environment first, with a note), i.e. switched modulation, the default interval
integrator (printed) and the compiled loop, for ``pi-1``, ``mpc-1`` and ``mpc-1c``.
``--extra-integrator`` adds rows with that integrator set explicitly (not the default
path). Building the controller is outside the timer, as building motulator's objects is.

What is the same in both setups:

* The motor: the paper's Table I values read from :class:`pmsmlab.params.MotorParams`
  (``R`` = 15.5 Ω, ``L_d = L_q = L − L_m`` = 38 mH, ``n_p`` = 24, ``λ_m = k_e / n_p``,
  ``J``, viscous friction ``B_m ω_m``, given to motulator as its speed-dependent load), a
  rigid shaft, ideal sensors (motulator ``sensorless=False``), ``V_dc`` = 540 V from
  :class:`pmsmlab.params.InverterParams`.
* The experiment: :func:`pmsmlab.engine.scenario.tracking`, a speed step to
  ``w_0`` = 10 rad/s at t = 0 and the load steps 20 N m from 1 s and 30 N m from 2 s, both
  read from the scenario; both runs end tracking 10 rad/s (the final speed is printed).
* A switched inverter at 1 kHz: the motor sees the piecewise-constant bridge voltage of
  every switching state, not its period mean.

What is not the same (the comparison is each simulator's cost per simulated second of
this drive, not identical physics):

* Sampling and PWM. pmsmlab samples once per carrier period, ``T_s = 1/f_sw`` = 1 ms,
  and applies symmetric SVM as the seven switching intervals of the period (docs/model.md,
  "Inverter and modulation"). motulator's ``CarrierComparison`` treats ``T_s`` as half the
  carrier period (one edge per phase per sample, duty ratios quantized to 2¹² levels):
  1 kHz switching is ``T_s`` = 0.5 ms, two samples and up to eight intervals per carrier
  period. The reference row is this one. The second motulator row (off with
  ``--no-paper-sampling``) samples at the paper's 1 ms instead, so switches at 500 Hz,
  with the current-control bandwidth lowered from motulator's 2π·200 rad/s to
  2π·50 rad/s (at 1 ms sampling the default limit-cycles: |i_s| swings 2-10 A at no load).
* Integration. motulator calls ``scipy.integrate.solve_ivp`` (RK45, adaptive, its default
  tolerances ``rtol`` 1e-3, ``atol`` 1e-6, no ``max_step``) once per non-empty switching
  interval on a Python right-hand side (complex stator flux in rotor coordinates, angles,
  speed) and keeps every solver point in Python lists. pmsmlab integrates the currents
  and the shaft in one compiled loop (its default integrator: RK4 sub-steps of at most
  ``h_max``, or the exact integrator) and logs one sample per period.
* Delay. motulator models a one-sample computation delay (its PWM compensates the
  angle); pmsmlab's default has none, as in the paper.
* Controller. motulator: its ``control.sm.VectorCtrl`` (a 2DOF PI speed controller of
  bandwidth 2π·4 rad/s, MTPA/field-weakening current references from look-up tables with
  ``i_s_max`` = ``I_max`` = 20 A, a flux-linkage-based complex-vector 2DOF PI current
  controller, SVPWM with overmodulation), in Python at every sample. pmsmlab: the paper's
  cascaded PI (``pi-1``), the unconstrained cascade-free MPC (``mpc-1``) and the
  constrained MPC with a DAQP quadratic program per sample (``mpc-1c``), compiled.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from importlib import metadata

#: pmsmlab controllers timed, and the least ratio (pmsmlab / motulator) asked of each.
TARGETS: dict[str, float] = {"mpc-1": 2000.0, "pi-1": 2000.0, "mpc-1c": 1000.0}
#: Environment variables that would move ``simulate`` off its default path.
PATH_ENV = ("PMSMLAB_INTEGRATOR", "PMSMLAB_ENGINE")
#: motulator runs: label -> (sampling period T_s (s), current-control bandwidth (rad/s)
#: or None for motulator's own). The first is the reference of the ratios.
MOTULATOR_RUNS: dict[str, tuple[float, float | None]] = {
    "motulator, f_sw 1 kHz (T_s 0.5 ms)": (0.5e-3, None),
    "motulator, T_s 1 ms (f_sw 500 Hz)": (1e-3, 2 * 3.141592653589793 * 50),
}
WARMUP_T_END = 0.2  # s, motulator's warm-up run


def _step_load(steps: tuple[tuple[float, float], ...], T_0: float) -> Callable:
    """The scenario's piecewise-constant load (N m) as a function of t (s), a float or an
    array (motulator also calls it on the time axis of its results): ``T_0``, then
    ``T_k`` from ``t_k``, written as a sum of steps like motulator's own examples."""
    rises, T_prev = [], T_0
    for t_k, T_k in steps:
        rises.append((t_k, T_k - T_prev))
        T_prev = T_k

    def tau_L(t):
        return T_0 + sum((t >= t_k) * dT for t_k, dT in rises)

    return tau_L


def motulator_run(
    T_s: float, alpha_c: float | None, t_end: float
) -> Callable[[], tuple[float, float, float, float]]:
    """A callable that builds motulator's drive of the paper's motor for the tracking
    experiment at sampling period ``T_s`` (s) and current-control bandwidth ``alpha_c``
    (rad/s; None: motulator's), runs ``Simulation.simulate`` for ``t_end`` (s) and returns
    the simulated time (s), the CPU and wall seconds of ``simulate`` alone and the final
    speed (rad/s)."""
    from motulator import control, model

    from pmsmlab.engine.scenario import tracking
    from pmsmlab.params import InverterParams, MotorParams

    m, inv, sc = MotorParams(), InverterParams(), tracking(t_end)
    n_p = m.P // 2
    psi_f = m.k_e / n_p  # V s, magnet flux linkage λ_m
    tau_L_t = _step_load(sc.load.steps, sc.load.T_0)
    w_ref = n_p * sc.speed_ref.w_0  # electrical rad/s, motulator's speed reference

    def run() -> tuple[float, float, float, float]:
        machine = model.sm.SynchronousMachine(n_p=n_p, R_s=m.R, L_d=m.L_d, L_q=m.L_q, psi_f=psi_f)
        mechanics = model.Mechanics(J=m.J, tau_L_w=lambda w_M: m.B_m * w_M, tau_L_t=tau_L_t)
        mdl = model.sm.Drive(machine, mechanics, model.Inverter(u_dc=inv.V_dc))
        mdl.pwm = model.CarrierComparison()
        par = control.sm.ModelPars(n_p=n_p, R_s=m.R, L_d=m.L_d, L_q=m.L_q, psi_f=psi_f, J=m.J)
        # w_m_nom only sets the field-weakening gain; field weakening stays idle at 10 rad/s
        ref = control.sm.CurrentReferencePars(par, w_m_nom=n_p * 100.0, i_s_max=m.I_max)
        ctrl = control.sm.VectorCtrl(par, ref, T_s=T_s, sensorless=False)
        if alpha_c is not None:
            from motulator.control.sm._vector import CurrentCtrl

            ctrl.current_ctrl = CurrentCtrl(par, alpha_c)
        ctrl.w_m_ref = lambda t: w_ref
        sim = model.Simulation(mdl, ctrl)
        c0, w0 = time.process_time(), time.perf_counter()
        sim.simulate(t_stop=t_end)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        # the loop runs while t <= t_stop, so it ends one sample past t_end
        return float(sim.mdl.t0), cpu, wall, float(sim.mdl.data.w_M[-1])

    return run


def motulator_rate(
    T_s: float, alpha_c: float | None, t_end: float, repeats: int
) -> tuple[float, float, float]:
    """Simulated s per CPU s and per wall s (medians of ``repeats`` runs after a 0.2 s
    warm-up), and the final speed (rad/s)."""
    motulator_run(T_s, alpha_c, WARMUP_T_END)()
    run = motulator_run(T_s, alpha_c, t_end)
    results = [run() for _ in range(repeats)]
    sim_s, w_end = results[-1][0], results[-1][3]
    cpu = statistics.median(r[1] for r in results)
    wall = statistics.median(r[2] for r in results)
    return sim_s / cpu, sim_s / wall, w_end


def pmsmlab_rate(
    name: str, t_end: float, repeats: int, integrator: str | None = None
) -> tuple[float, float, float]:
    """Simulated s per CPU s and per wall s of ``simulate`` (medians of ``repeats`` runs
    after one warm-up run), and the final speed (rad/s); ``integrator`` None is the
    default path (no ``sim`` argument)."""
    from pmsmlab.control.registry import make_controller
    from pmsmlab.engine.scenario import tracking
    from pmsmlab.engine.simulate import simulate
    from pmsmlab.params import SimulationParams

    sc = tracking(t_end)
    kw = {} if integrator is None else {"sim": SimulationParams(integrator=integrator)}
    simulate(make_controller(name), sc, **kw)  # warm-up: numba compile, caches
    cpu, wall, w_end = [], [], float("nan")
    for _ in range(repeats):
        ctrl = make_controller(name)
        c0, w0 = time.process_time(), time.perf_counter()
        res = simulate(ctrl, sc, **kw)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        w_end = float(res.w_m[-1])
    return t_end / statistics.median(cpu), t_end / statistics.median(wall), w_end


def _versions() -> str:
    names = ("motulator", "pmsmlab", "numpy", "scipy", "numba", "daqp")
    found = []
    for n in names:
        try:
            found.append(f"{n} {metadata.version(n)}")
        except metadata.PackageNotFoundError:
            found.append(f"{n} (not installed)")
    return f"Python {platform.python_version()}, " + ", ".join(found)


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _word(met: bool) -> str:
    return "met" if met else "NOT met"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--repeats", type=int, default=5, help="pmsmlab runs per row (median)")
    p.add_argument("--motulator-repeats", type=int, default=3, help="motulator runs per row")
    p.add_argument("--t-end", type=float, default=3.0, help="simulated time per run (s)")
    p.add_argument(
        "--no-paper-sampling", action="store_true", help="leave out motulator at T_s = 1 ms"
    )
    p.add_argument(
        "--extra-integrator", choices=("rk4", "exact"), help="also pmsmlab with this integrator"
    )
    args = p.parse_args(argv)
    try:
        import motulator
    except ImportError as exc:
        print(f"bench_motulator: skipped, motulator is not importable ({exc})")
        return 0
    model, control = getattr(motulator, "model", None), getattr(motulator, "control", None)
    if not (hasattr(model, "sm") and hasattr(control, "sm") and hasattr(model, "Simulation")):
        print(
            f"bench_motulator: skipped, motulator {metadata.version('motulator')} lacks the "
            "0.1.x interface this script drives (model.sm.Drive, control.sm.VectorCtrl)"
        )
        return 0
    for var in PATH_ENV:
        if var in os.environ:
            print(f"note: removed {var}={os.environ.pop(var)} (this benchmark times the default)")

    from pmsmlab.params import SimulationParams

    print("command:", " ".join([sys.executable, *sys.argv]))
    print("versions:", _versions())
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; load average {_load()}")
    print(
        f"pmsmlab default path: integrator {SimulationParams().integrator}, "
        f"modulation {SimulationParams().modulation}, engine auto"
    )
    rows: list[tuple[str, float, float, float]] = []
    runs = list(MOTULATOR_RUNS.items())[: 1 if args.no_paper_sampling else None]
    for label, (T_s, alpha_c) in runs:
        rows.append((label, *motulator_rate(T_s, alpha_c, args.t_end, args.motulator_repeats)))
    ref_cpu, ref_wall = rows[0][1], rows[0][2]
    for name in TARGETS:
        rows.append((f"pmsmlab {name}", *pmsmlab_rate(name, args.t_end, args.repeats)))
    if args.extra_integrator:
        for name in TARGETS:
            rate = pmsmlab_rate(name, args.t_end, args.repeats, args.extra_integrator)
            rows.append((f"pmsmlab {name} --integrator {args.extra_integrator}", *rate))
    print(f"load average after: {_load()}")
    print(
        f"\n{args.t_end:g} s of the tracking scenario, switched; simulated s per s "
        f"(median; motulator of {args.motulator_repeats}, pmsmlab of {args.repeats}); "
        f"ratio = pmsmlab / {rows[0][0]}"
    )
    head = f"{'run':<44} {'per CPU s':>10} {'per wall s':>10} {'ratio CPU':>10} {'ratio wall':>10}"
    print(head + f" {'w_m end':>8}  target")
    print("-" * (len(head) + 18))
    for label, cpu, wall, w_end in rows:
        ratio = verdict = ""
        if label.startswith("pmsmlab"):
            r_cpu, r_wall = cpu / ref_cpu, wall / ref_wall
            target = TARGETS[label.split()[1]]
            ratio = f"{r_cpu:>10.0f} {r_wall:>10.0f}"
            verdict = (
                f"≥{target:.0f}×: CPU {_word(r_cpu >= target)}, wall {_word(r_wall >= target)}"
            )
        print(f"{label:<44} {cpu:>10.3f} {wall:>10.3f} {ratio:>21} {w_end:>8.3f}  {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
