"""The switching-frequency study: what the control rate buys each controller.

The control rate equals the switching frequency (``InverterParams(f_sw=...)``). Each
controller is studied in two tunings at every rate:

``held``
    The paper's gains as printed for 1 kHz: PI with the same ω_ci = 628, ω_cω = 62.8 rad/s
    and ω_z; MPC with the same N = 8, M = 2 and weights (its horizon *time* N T_s then
    shrinks with the period).
``redesigned``
    Re-designed for the rate: PI by the IMC rule with every bandwidth scaled with the rate,
    ω_ci = 628 rad/s · f_sw/1 kHz, ω_cω = 62.8 rad/s · f_sw/1 kHz and ω_z = factor · B_m/J ·
    f_sw/1 kHz (so ω_ci T_s, ω_cω/ω_ci and ω_z/ω_cω stay the paper's); MPC with the paper's
    horizon time, N = round(8 f_sw/1 kHz), M = round(2 f_sw/1 kHz) (at least 1), weights as
    the paper's.

Per point (:func:`study_point`):

* the closed-loop speed bandwidth and the resonance peak of the same curve: the first
  downward crossing of −3 dB by ``|ω_m/ω_ref|`` of the exact sampled-data linearization
  (:mod:`pmsmlab.analysis.linear`) at the Bode sweep's operating point, up to Nyquist
  (:func:`pmsmlab.analysis.bandwidth.speed_bandwidth`), and the same bandwidth measured by
  a simulated sweep at the bench amplitude, with the frequencies at which a limiter acts
  (:func:`pmsmlab.analysis.bandwidth.bench_check`);
* the dynamic stiffness ``|δT_L/δω_m|`` at 2 and 20 Hz from the same linearization at the
  stiffness sweep's operating point;
* the current ripple RMS, the mean |i| and the switching-loss proxy
  ``f_sw V_dc mean|i|`` from a switched run at 10 rad/s and 20 N m
  (:mod:`pmsmlab.analysis.ripple`);
* the computation budget: the controller's step time (``time.perf_counter`` around every
  call of a replay of the run's last :data:`BUDGET_STEPS` samples, median) against the
  period T_s.

A design that is invalid at a rate (a PI bandwidth at or above Nyquist, a closed loop with
spectral radius >= 1, a run that trips) is a row with that status, not an error.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pmsmlab.analysis.bandwidth import (
    BANDWIDTH_DB,
    RESONANT_DB,
    Bandwidth,
    bench_check,
    speed_bandwidth,
)
from pmsmlab.analysis.executor import run_points
from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.ripple import current_ripple, switching_loss_proxy, window_periods
from pmsmlab.analysis.study_budget import StudyBudget, workers_of
from pmsmlab.analysis.sweep_settings import DEFAULTS
from pmsmlab.analysis.switching_design import (
    COLUMNS,
    CONTROLLERS,
    F_PAPER,
    FIGURES,
    TUNINGS,
    StudySettings,
    check_settings,
    design_columns,
    design_options,
    nyquist_violation,
)
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.budget import run_bytes
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, PmsmlabError, SimulationDiverged
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.plant.load import LoadTorque

__all__ = [
    "BUDGET_STEPS",
    "COLUMNS",
    "CONTROLLERS",
    "FIGURES",
    "STIFFNESS_HZ",
    "TUNINGS",
    "StudyResult",
    "StudySettings",
    "add_relative_loss",
    "check_settings",
    "design_columns",
    "design_options",
    "nyquist_violation",
    "run_study",
    "step_times",
    "study_point",
    "study_points",
]

#: Frequencies of the stiffness figures (Hz).
STIFFNESS_HZ = (2.0, 20.0)
#: Controller steps timed per point: the run's last ones, replayed from a reset controller
#: (the step's cost does not depend on the state for the built-in controllers).
BUDGET_STEPS = 2000


def _linear_figures(ctrl: Any, motor: MotorParams, inverter: InverterParams) -> dict[str, Any]:
    """Spectral radius, bandwidth and stiffness of one design (module docstring)."""
    b, s = DEFAULTS["bode"], DEFAULTS["stiffness"]
    cl_b = linear_closed_loop(ctrl, motor, inverter, b["w_m"], b["T_L"])
    cl_s = linear_closed_loop(ctrl, motor, inverter, s["w_m"], s["T_L"])
    rho = float(max(np.max(np.abs(cl_b.poles())), np.max(np.abs(cl_s.poles()))))
    out: dict[str, Any] = {"spectral_radius": rho}
    if rho >= 1.0:
        return out
    bw = speed_bandwidth(cl_b, inverter.f_sw / 2.0)
    out.update(bandwidth_hz=bw.f_3db_hz, resonance_peak_db=bw.peak_db, resonance_hz=bw.peak_hz)
    for f in STIFFNESS_HZ:
        k = 1.0 / abs(cl_s.speed_per_load(f))
        out[f"stiffness_{f:g}hz_nm_per_rad_s"] = k
        out[f"stiffness_{f:g}hz_db"] = 20.0 * math.log10(k)
    return out


def step_times(
    ctrl: Any, i_d: np.ndarray, i_q: np.ndarray, w_m: np.ndarray, w_ref: np.ndarray
) -> np.ndarray:
    """Wall time (s) of every ``ctrl.step`` call over a replay of a run's samples.

    Parameters
    ----------
    ctrl : Controller
        A controller (reset here).
    i_d, i_q, w_m : numpy.ndarray
        The run's samples (A, A, rad/s).
    w_ref : numpy.ndarray
        Speed reference samples, padded by ``ctrl.preview + 1`` (rad/s).
    """
    ctrl.reset()
    step = ctrl.step
    clock = time.perf_counter
    out = np.empty(i_d.size)
    for k in range(i_d.size):
        t0 = clock()
        step(k, float(i_d[k]), float(i_q[k]), float(w_m[k]), w_ref)
        out[k] = clock() - t0
    return out


def _simulated_figures(
    name: str, options: dict, motor: MotorParams, inverter: InverterParams, point: dict
) -> dict[str, Any]:
    """Ripple, loss proxy and computation budget from the steady switched run."""

    sim = SimulationParams(integrator=point["integrator"])
    sc = Scenario(
        name="switching-steady",
        t_end=point["t_end"],
        speed_ref=SpeedReference(w_0=point["w_m"]),
        load=LoadTorque.constant(point["T_L"]),
    )
    ctrl = make_controller(name, motor, inverter, **options)
    try:
        res = simulate(ctrl, sc, motor, inverter, sim, progress=False)
    except SimulationDiverged as exc:
        return {"status": f"diverged: {exc}"}
    n = window_periods(inverter.T_s, point["w_m"], motor.n_p, point["fundamentals"])
    if n >= res.t.size:
        raise ParameterError(
            "--t-end",
            f"the run of {point['t_end']:g} s is shorter than the "
            f"ripple window of {point['fundamentals']} electrical periods",
        )
    rp = current_ripple(res, motor, inverter, sim, n)
    w_ref = sc.speed_ref(np.arange(res.t.size + ctrl.preview + 1) * inverter.T_s)
    last = slice(max(0, res.t.size - BUDGET_STEPS), None)
    times = step_times(
        make_controller(name, motor, inverter, **options),
        res.i_d[last],
        res.i_q[last],
        res.w_m[last],
        w_ref[last],
    )
    med = float(np.median(times))
    return {
        "ripple_rms_a": rp.ripple_rms_A,
        "fundamental_a": rp.fundamental_A,
        "mean_abs_a": rp.mean_abs_A,
        "ripple_window_s": rp.window_s,
        "replay_mismatch_a": rp.max_mismatch_A,
        "loss_proxy_w_per_s": switching_loss_proxy(inverter.f_sw, inverter.V_dc, rp.mean_abs_A),
        "speed_error_rad_s": float(abs(res.w_m[-1] - point["w_m"])),
        "step_median_us": med * 1e6,
        "budget_fraction": med / inverter.T_s,
    }


def study_point(point: dict[str, Any]) -> dict[str, Any]:
    """All figures of one (f_sw, controller, tuning) point (module docstring).

    Parameters
    ----------
    point : dict
        ``f_sw``, ``controller``, ``tuning``, ``motor`` (fields of :class:`MotorParams`),
        ``V_dc``, ``t_end``, ``w_m``, ``T_L``, ``fundamentals``.

    Returns
    -------
    dict
        The row: the design, ``status`` (``"ok"``, ``"invalid: ..."``, ``"unstable: ..."``
        or ``"diverged: ..."``) and the figures (NaN where the status forbids them).
    """

    f, name, tuning = float(point["f_sw"]), point["controller"], point["tuning"]
    motor = MotorParams(**point["motor"])
    inverter = InverterParams(V_dc=point["V_dc"], f_sw=f)
    options = design_options(name, tuning, f)
    row: dict[str, Any] = {
        "f_sw_hz": f,
        "controller": name.upper(),
        "tuning": tuning,
        "status": "ok",
        **design_columns(name, options, f, motor),
    }
    why = nyquist_violation(name, tuning, f)
    if why:
        row["status"] = f"invalid: {why}"
        return _fill(row)
    try:
        ctrl = make_controller(name, motor, inverter, **options)
    except PmsmlabError as exc:
        row["status"] = f"invalid: {exc}"
        return _fill(row)
    row.update(_linear_figures(ctrl, motor, inverter))
    if row["spectral_radius"] >= 1.0:
        row["status"] = f"unstable: spectral radius {row['spectral_radius']:.6g} >= 1"
        return _fill(row)
    sim = _simulated_figures(name, options, motor, inverter, point)
    row["status"] = sim.pop("status", "ok")
    row.update(sim)
    if point.get("bench_check", True) and row["status"] == "ok":
        bw = Bandwidth(row["bandwidth_hz"], row["resonance_peak_db"], row["resonance_hz"])
        sim_int = point["integrator"]
        row.update(bench_check(name, options, motor, inverter, bw, integrator=sim_int))
    return _fill(row)


def _fill(row: dict[str, Any]) -> dict[str, Any]:
    for k in FIGURES:
        row.setdefault(k, math.nan)
    row.setdefault("bench_limiters", "")
    row.setdefault("bench_points", [])
    return row


@dataclass
class StudyResult:
    """The rows (one per f_sw, controller and tuning, in that order) and the settings."""

    rows: list[dict[str, Any]]
    meta: dict[str, Any] = field(default_factory=dict)


def study_points(
    settings: StudySettings, motor: MotorParams | None = None, V_dc: float = 540.0
) -> list[dict[str, Any]]:
    """The executor points of the study, in row order.

    Parameters
    ----------
    settings : StudySettings
        The study.
    motor : MotorParams, optional
        The paper's motor when omitted.
    V_dc : float
        DC-link voltage (V).
    """
    m = dataclasses.asdict(motor or MotorParams())
    return [
        {
            "f_sw": float(f),
            "controller": c,
            "tuning": t,
            "motor": m,
            "V_dc": float(V_dc),
            "t_end": settings.t_end,
            "w_m": settings.w_m,
            "T_L": settings.T_L,
            "fundamentals": settings.fundamentals,
            "integrator": settings.integrator,
            "bench_check": settings.bench_check,
        }
        for f in settings.f_sw
        for c in settings.controllers
        for t in settings.tunings
    ]


#: CPU time of a point besides its simulations (linearization, ripple and step-time replays,
#: s) and of one simulated period (s): a PI step, an MPC step with the paper's horizons
#: (N M = 16; a longer horizon costs about sqrt(N M / 16) times more). Measured by
#: benchmarks/bench_switching.py; the bench check simulates about this many seconds.
POINT_CPU_S = 0.05
PERIOD_CPU_S = {"pi": 1.5e-6, "mpc": 4e-6}
BENCH_SIM_S = 7.0
#: Memory this process holds per point (its row and its bench-check points, bytes).
POINT_BYTES = 32_768


def study_budget(
    settings: StudySettings, executor: str = "serial", workers: int | None = None
) -> StudyBudget:
    """The study's time and memory before it starts (:mod:`pmsmlab.analysis.study_budget`).

    Parameters
    ----------
    settings : StudySettings
        The study.
    executor, workers : str, int
        As for :func:`run_study`.

    Returns
    -------
    StudyBudget
        Its memory: the rows, plus the largest switched run (7 intervals a period) of each
        worker.
    """
    cpu, periods = 0.0, 0
    for f in settings.f_sw:
        n = round(settings.t_end * f)
        periods = max(periods, n)
        sim_s = settings.t_end + (BENCH_SIM_S if settings.bench_check else 0.0)
        for c in settings.controllers:
            kind = "pi" if c.startswith("pi") else "mpc"
            for t in settings.tunings:
                o = design_options(c, t, f)
                scale = math.sqrt(o.get("N", 8) * o.get("M", 2) / 16.0) if kind == "mpc" else 1.0
                cpu += POINT_CPU_S + sim_s * f * PERIOD_CPU_S[kind] * scale
    n_points = len(settings.f_sw) * len(settings.controllers) * len(settings.tunings)
    return StudyBudget(
        name="switching-frequency",
        what=f"{len(settings.f_sw)} rates x {len(settings.controllers)} controllers x "
        f"{len(settings.tunings)} tunings",
        points=n_points,
        cpu_s_per_point=cpu / n_points,
        parent_bytes_per_point=POINT_BYTES,
        worker_bytes=run_bytes(periods, 7),
        workers=workers_of(executor, workers),
        field="--t-end",
        remedy="shorten --t-end or give fewer or lower --fsw",
    )


def run_study(
    settings: StudySettings,
    motor: MotorParams | None = None,
    V_dc: float = 540.0,
    *,
    executor: str = "process",
    workers: int | None = None,
    progress: bool = True,
) -> StudyResult:
    """Compute every point of the study.

    Parameters
    ----------
    settings : StudySettings
        The study.
    motor : MotorParams, optional
        The paper's motor when omitted.
    V_dc : float
        DC-link voltage (V).
    executor : str
        ``"process"``, ``"serial"``, ``"local"`` or a Dask address
        (:func:`pmsmlab.analysis.executor.run_points`).
    workers : int, optional
        Worker processes.
    progress : bool
        The estimate line on stderr and a progress bar (on a terminal).

    Raises
    ------
    ParameterError
        The study's memory estimate exceeds the limit (before any work).
    PmsmlabError
        A point failed (its one-line error).
    """
    check_settings(settings, motor)
    study_budget(settings, executor, workers).start(progress)
    points = study_points(settings, motor, V_dc)
    outcomes = run_points(
        study_point, points, executor=executor, workers=workers, progress=progress, desc="switching"
    )
    for o in outcomes:
        if not o.ok:
            raise PmsmlabError(
                f"switching study point {o.point['controller']} "
                f"{o.point['tuning']} {o.point['f_sw']:g} Hz failed: {o.error}"
            )
    rows = [dict(o.result or {}) for o in outcomes]
    add_relative_loss(rows)
    meta = {
        "settings": dataclasses.asdict(settings),
        "motor": points[0]["motor"],
        "V_dc": V_dc,
        "bode_operating_point": DEFAULTS["bode"],
        "stiffness_operating_point": DEFAULTS["stiffness"],
        "stiffness_hz": list(STIFFNESS_HZ),
        "bandwidth_db": BANDWIDTH_DB,
        "resonant_db": RESONANT_DB,
        "executor": executor,
    }
    return StudyResult(rows=rows, meta=meta)


def add_relative_loss(rows: Sequence[dict[str, Any]]) -> None:
    """Set ``loss_relative_1khz``: the loss proxy over that of the same controller and
    tuning at 1 kHz (NaN without a 1 kHz row), in place.

    Parameters
    ----------
    rows : sequence of dict
        Study rows.
    """
    ref = {
        (r["controller"], r["tuning"]): r["loss_proxy_w_per_s"]
        for r in rows
        if r["f_sw_hz"] == F_PAPER
    }
    for r in rows:
        base = ref.get((r["controller"], r["tuning"]), math.nan)
        r["loss_relative_1khz"] = (
            r["loss_proxy_w_per_s"] / base if base and math.isfinite(base) else math.nan
        )
