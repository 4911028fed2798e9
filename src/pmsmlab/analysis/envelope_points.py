"""The points of the envelope study (:mod:`pmsmlab.analysis.envelope_study`): one
controller at one speed on the dynamometer (:func:`measured_point`), and one controller at
one operating point of the dynamics table (:func:`dynamics_point`: its linear figures, the
steady run that says whether the controller holds the point, and, for a checked point, the
simulated sweeps). Both are top-level functions of JSON-able points, for the executors
(:func:`pmsmlab.analysis.executor.run_points`); the procedure is in the study module's
docstring and docs/methods.md, "The envelope study".
"""

from __future__ import annotations

import functools
import math
import re
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from pmsmlab.analysis.bandwidth import speed_bandwidth
from pmsmlab.analysis.envelope_measure import measured_torque
from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.sweep import run_sweep
from pmsmlab.analysis.sweep_settings import SweepSettings, limiter_names
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import PmsmlabError, SimulationDiverged
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.params.motor import Motor
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state

#: Last part of a run that is averaged as its steady state.
WINDOW_FRACTION = 0.4
#: A dynamics point is steady when its speed's range over that window stays within this
#: fraction of the operating speed (plus 0.01 rad/s).
STEADY_TOL = 0.01
#: A linearization whose operating ``i_d`` departs from the steady run's by more than this
#: (A, plus 2 % of ``I_max``) does not describe the drive at the point.
ID_TOL_A = 0.05
#: The runs' current trip: this multiple of ``I_max`` (at least the paper's 200 A), so that
#: a motor rated above the paper's trip can be measured at its limit.
TRIP_FACTOR = 3.0
#: Distinct warnings a row keeps (``warnings`` column), the rest counted.
WARNINGS_KEPT = 3
#: A pole this close to the unit circle counts as on it (marginal, e.g. the speed PI's
#: integrator with a zero speed zero), not unstable: the frequency response exists.
MARGINAL = 1e-9
#: Frequencies of the stiffness columns (Hz).
STIFFNESS_HZ = (2.0, 20.0)
#: Reference-sweep frequencies of a check, as multiples of the linear bandwidth.
CHECK_BODE = (0.5, 1.0)
#: Small-signal amplitudes of the checks: the speed reference's as a fraction of the speed
#: (at least 0.1 rad/s), the load's as a fraction of the envelope torque.
CHECK_SPEED_AMPLITUDE, CHECK_LOAD_AMPLITUDE = 0.005, 0.02

MEASURED_COLUMNS = (
    "controller",
    "speed_rad_s",
    "torque_nm",
    "fraction",
    "peak_current_A",
    "torque_max_nm",
    "sampled_torque_nm",
    "torque_ripple_nm",
    "status",
    "warnings",
)
DYNAMICS_COLUMNS = (
    "controller",
    "per_unit",
    "speed_rad_s",
    "load_nm",
    "region",
    "status",
    "spectral_radius",
    "bandwidth_hz",
    "resonance_peak_db",
    "resonance_hz",
    "stiffness_2hz_nm_per_rad_s",
    "stiffness_20hz_nm_per_rad_s",
    "stiffness_2hz_db",
    "stiffness_20hz_db",
    "steady_i_d_A",
    "linear_i_d_A",
    "checked",
    "check_max_dev_db",
    "check_linear_max_dev_db",
    "check_limiters",
    "check_note",
    "warnings",
)


def _plant(point: dict[str, Any]) -> tuple[Any, InverterParams, SimulationParams, Any]:
    motor: Any = MotorParams.from_mapping(point["motor"])
    inverter = InverterParams(**point["inverter"])
    i_trip = max(SimulationParams().i_trip, TRIP_FACTOR * float(motor.I_max))
    sim = SimulationParams(
        modulation=point["modulation"], integrator=point["integrator"], i_trip=i_trip
    )
    ctrl = make_controller(point["controller"], motor, inverter, **point["options"])
    return motor, inverter, sim, ctrl


def _noting_warnings(fn: Callable[[dict[str, Any]], dict[str, Any]]):
    """``fn`` with the warnings its runs raise kept in the row's ``warnings`` column (distinct
    messages, sample numbers dropped; :data:`WARNINGS_KEPT` of them) instead of printed by
    a worker."""

    @functools.wraps(fn)
    def wrapper(point: dict[str, Any]) -> dict[str, Any]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            row = fn(point)
        msgs = list(dict.fromkeys(re.sub(r" at sample \d+", "", str(w.message)) for w in caught))
        more = f" (+{len(msgs) - WARNINGS_KEPT} more)" if len(msgs) > WARNINGS_KEPT else ""
        row["warnings"] = "; ".join(msgs[:WARNINGS_KEPT]) + more
        return row

    return wrapper


def _window(n: int) -> slice:
    return slice(min(n - 1, int((1.0 - WINDOW_FRACTION) * n)), None)


@_noting_warnings
def measured_point(point: dict[str, Any]) -> dict[str, Any]:
    """The steady shaft torque of one controller at one speed on the dynamometer, by the
    one dynamometer measurement (:func:`pmsmlab.analysis.envelope_measure.measured_torque`:
    the shaft ramped to ``ω_m`` and held, the speed reference above it, the absorbed power
    averaged over the end of the run). Top-level: it pickles by name for the executors.

    Parameters
    ----------
    point : dict
        ``controller``, ``options``, ``motor``, ``inverter``, ``modulation``,
        ``integrator``, ``w_m`` (rad/s), ``t_end`` (s, the run), ``T_max`` (N m).

    Returns
    -------
    dict
        The row of :data:`MEASURED_COLUMNS` (``status`` ``ok`` or ``diverged: ...``).
    """
    motor, inverter, sim, ctrl = _plant(point)
    w, T_max = float(point["w_m"]), float(point["T_max"])
    row: dict[str, Any] = {
        "controller": ctrl.name if hasattr(ctrl, "name") else point["controller"],
        "speed_rad_s": w,
        "torque_max_nm": T_max,
    }
    try:
        m = measured_torque(ctrl, motor, inverter, w, t_run=point["t_end"], sim=sim)
    except SimulationDiverged as exc:
        nan = math.nan
        row.update(torque_nm=nan, fraction=nan, peak_current_A=nan, sampled_torque_nm=nan)
        row.update(torque_ripple_nm=nan, status=f"diverged: {exc}")
        return row
    row.update(
        torque_nm=m.torque_nm,
        fraction=m.torque_nm / T_max if T_max > 0.0 else math.nan,
        peak_current_A=m.peak_current_A,
        sampled_torque_nm=m.sampled_torque_nm,
        torque_ripple_nm=m.ripple_nm,
        status="ok",
    )
    return row


def _linear(ctrl: Any, motor: Motor, inverter: InverterParams, w: float, T_L: float):
    cl = linear_closed_loop(ctrl, motor, inverter, w, T_L)
    rho = float(np.max(np.abs(cl.poles())))
    if rho > 1.0 + MARGINAL:
        return cl, {"spectral_radius": rho}, f"unstable: spectral radius {rho:.6g} > 1"
    bw = speed_bandwidth(cl, 0.5 / inverter.T_s)
    out = {
        "spectral_radius": rho,
        "bandwidth_hz": bw.f_3db_hz,
        "resonance_peak_db": bw.peak_db,
        "resonance_hz": bw.peak_hz,
    }
    for f in STIFFNESS_HZ:
        k = 1.0 / abs(cl.speed_per_load(f))
        out[f"stiffness_{f:g}hz_nm_per_rad_s"] = k
        out[f"stiffness_{f:g}hz_db"] = 20.0 * math.log10(k)
    return cl, out, ""


def _steady(ctrl: Any, motor: Motor, inverter, sim, w: float, T_L: float, t_end: float):
    """The steady run at the point: free shaft from ``w`` at rest currents, the reference
    ``w`` and the load ``T_L`` held; ``(status, mean i_d)``."""
    sc = Scenario(
        name="envelope-steady",
        t_end=t_end,
        speed_ref=SpeedReference(w_0=w),
        load=LoadTorque.constant(T_L),
    )
    try:
        res = simulate(ctrl, sc, motor, inverter, sim, x0=initial_state(w_m=w), progress=False)
    except SimulationDiverged as exc:
        return f"diverged: {exc}", math.nan
    win = _window(res.t.size)
    i_d = float(np.mean(res.i_d[win]))
    flags = int(np.bitwise_or.reduce(res.flags[win].astype(np.int64)))
    if flags:
        return f"limited: {limiter_names(flags)} acts in steady state", i_d
    span = float(np.ptp(res.w_m[win]))
    mean = float(np.mean(res.w_m[win]))
    if span > STEADY_TOL * abs(w) + 0.01:
        return f"not steady: the speed spans {span:.3g} rad/s about {mean:.4g} rad/s", i_d
    return "ok", i_d


def _check(point: dict[str, Any], cl: Any, bw_hz: float, T_max: float) -> dict[str, Any]:
    """The simulated sweeps of a checked point against the linear gains (module docstring)."""
    motor, inverter, sim, _ = _plant(point)
    w, T_L, name = float(point["w_m"]), float(point["T_L"]), point["controller"]
    f_n = 0.45 / inverter.T_s
    devs: list[float] = []
    free: list[float] = []  # the departures where no limiter acts: the linear model's domain
    notes: list[str] = []
    limiters: set[str] = set()
    kinds = [
        ("bode", [min(m * bw_hz, f_n) for m in CHECK_BODE if math.isfinite(bw_hz)]),
        ("stiffness", list(STIFFNESS_HZ)),
    ]
    for kind, freqs in kinds:
        if not freqs:
            continue
        amp = (
            max(CHECK_SPEED_AMPLITUDE * w, 0.1)
            if kind == "bode"
            else CHECK_LOAD_AMPLITUDE * max(T_max, 1e-3)
        )
        settings = SweepSettings(
            kind=kind,
            frequencies=tuple(freqs),
            amplitude=amp,
            w_m=w,
            T_L=T_L,
            modulation=sim.modulation,
            integrator=sim.integrator,
        )
        try:
            res = run_sweep(
                settings,
                [name],
                motor,
                inverter,
                point["options"],
                executor="serial",
                progress=False,
            )
        except PmsmlabError as exc:
            return {"checked": True, "check_note": f"{kind} sweep refused: {exc}"}
        for p in res.points:
            if p.trace_only:
                continue
            if p.error:
                devs.append(math.inf)
                notes.append(f"{kind} {p.frequency_hz:.3g} Hz: {p.error}")
                continue
            lin = (
                cl.speed_per_reference(p.frequency_hz)
                if kind == "bode"
                else cl.speed_per_load(p.frequency_hz)
            )
            dev = abs(20.0 * math.log10(abs(p.measured) / abs(lin)))
            devs.append(dev)
            if p.limiters:
                limiters.update(n for n in p.limiters.split("+") if n)
            else:
                free.append(dev)
            acting = f" ({p.limiters} acts)" if p.limiters else ""
            notes.append(f"{kind} {p.frequency_hz:.3g} Hz: {dev:.3g} dB{acting}")
    return {
        "checked": True,
        "check_max_dev_db": max(devs) if devs else math.nan,
        "check_linear_max_dev_db": max(free) if free else math.nan,
        "check_limiters": "+".join(sorted(limiters)),
        "check_note": "; ".join(notes),
    }


@_noting_warnings
def dynamics_point(point: dict[str, Any]) -> dict[str, Any]:
    """The dynamics of one controller at one operating point (module docstring).
    Top-level: it pickles by name for the executors.

    Parameters
    ----------
    point : dict
        ``controller``, ``options``, ``motor``, ``inverter``, ``modulation``,
        ``integrator``, ``per_unit``, ``w_m`` (rad/s), ``T_L`` (N m), ``T_max`` (N m),
        ``region``, ``t_end`` (s), ``check`` (bool).

    Returns
    -------
    dict
        The row of :data:`DYNAMICS_COLUMNS`.
    """
    motor, inverter, sim, ctrl = _plant(point)
    w, T_L = float(point["w_m"]), float(point["T_L"])
    row: dict[str, Any] = {
        "controller": ctrl.name if hasattr(ctrl, "name") else point["controller"],
        "per_unit": point["per_unit"],
        "speed_rad_s": w,
        "load_nm": T_L,
        "region": point["region"],
        "checked": False,
        "check_max_dev_db": math.nan,
        "check_linear_max_dev_db": math.nan,
        "check_limiters": "",
        "check_note": "",
    }
    for k in DYNAMICS_COLUMNS:
        row.setdefault(k, math.nan)
    status, i_d = _steady(ctrl, motor, inverter, sim, w, T_L, point["t_end"])
    row["steady_i_d_A"] = i_d
    try:
        cl, lin, why = _linear(
            make_controller(point["controller"], motor, inverter, **point["options"]),
            motor,
            inverter,
            w,
            T_L,
        )
    except PmsmlabError as exc:
        row["status"] = status if status != "ok" else f"no linear model: {exc}"
        return row
    row.update(lin)
    row["linear_i_d_A"] = float(cl.plant.op.i_d)
    if why:
        row["status"] = status if status != "ok" else why
        return row
    lin_id = row["linear_i_d_A"]
    tol = ID_TOL_A + 0.02 * motor.I_max
    if status == "ok" and abs(lin_id - i_d) > tol:
        status = f"linearized at i_d = {lin_id:.3g} A, the drive settles at {i_d:.3g} A"
    row["status"] = status
    if point["check"] and status == "ok":
        row.update(_check(point, cl, row["bandwidth_hz"], float(point["T_max"])))
    return row
