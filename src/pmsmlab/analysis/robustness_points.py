"""The executor points of a robustness study and what they compute: on one drawn plant,
the linear figures of each loop (stability, stiffness and Bode curves, bandwidth with its
resonance peak) and its simulated tracking run with the settling criterion
(:func:`robustness_point`); a check sweep of one drawn plant and delay
(:func:`check_point`); the bench-amplitude check of one loop on the nominal plant
(:func:`bench_point`). Definitions in :mod:`pmsmlab.analysis.robustness`. Each point
function is top-level, so that it pickles by name for worker processes and Dask."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from pmsmlab.analysis.bandwidth import Bandwidth, bench_check, speed_bandwidth
from pmsmlab.analysis.linear import closed_loop, linearize_plant, operating_point
from pmsmlab.analysis.metrics import tracking_metrics
from pmsmlab.analysis.robustness_draws import PARAMETERS, delayed_inverter, perturbed_motor
from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.control.registry import make_controller, options_for
from pmsmlab.engine.result import SimulationResult
from pmsmlab.engine.scenario_refs import resolve_scenario
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, PmsmlabWarning, SimulationDiverged
from pmsmlab.params import InverterParams, MotorParams, SimulationParams

#: Error envelope criterion of ``sim_settles`` (see :mod:`pmsmlab.analysis.robustness`).
SETTLE_WINDOW_S = 0.25
SETTLE_FRACTION = 0.2


def linear_figures(
    ctrl: Any, plants: dict[str, Any], delay: int, frequencies: list[float]
) -> dict[str, Any]:
    """Stability and linear responses of ``ctrl`` on the linearized plants.

    Parameters
    ----------
    ctrl : Controller
        The controller (designed from the nominal motor).
    plants : dict
        ``{"stiffness": PlantModel, "bode": PlantModel}`` of the drawn plant
        (:func:`pmsmlab.analysis.linear.linearize_plant`), or an error string.
    delay : int
        Computation delay (periods).
    frequencies : list of float
        Frequencies of the responses (Hz).

    Returns
    -------
    dict
        ``rho, stable, bandwidth_hz, resonance_peak_db, resonance_hz, stiffness_db,
        bode_gain_db, bode_phase_deg, linear_error`` (module docstring).
    """
    nan = [math.nan] * len(frequencies)
    out: dict[str, Any] = {
        "rho": math.nan,
        "stable": False,
        "bandwidth_hz": math.nan,
        "resonance_peak_db": math.nan,
        "resonance_hz": math.nan,
        "stiffness_db": nan,
        "bode_gain_db": nan,
        "bode_phase_deg": nan,
        "linear_error": "",
    }
    bad = [p for p in plants.values() if isinstance(p, str)]
    if bad:
        out["linear_error"] = bad[0]
        return out
    loops = {}
    for kind, pm in plants.items():
        op = pm.op
        loops[kind] = closed_loop(pm, ctrl.linearize(op.i_d, op.i_q, op.w_m), bool(delay))
    rho = max(float(np.max(np.abs(cl.poles()))) for cl in loops.values())
    out.update(rho=rho, stable=bool(rho < 1.0))
    if not out["stable"]:
        return out
    st, bd = loops["stiffness"], loops["bode"]
    h_d = [st.speed_per_load(f) for f in frequencies]
    h_r = [bd.speed_per_reference(f) for f in frequencies]
    out["stiffness_db"] = [float(-20 * np.log10(abs(h))) for h in h_d]
    out["bode_gain_db"] = [float(20 * np.log10(abs(h))) for h in h_r]
    out["bode_phase_deg"] = [float(np.degrees(np.angle(h))) for h in h_r]
    bw = speed_bandwidth(bd, 0.5 / bd.T_s)
    out.update(bandwidth_hz=bw.f_3db_hz, resonance_peak_db=bw.peak_db, resonance_hz=bw.peak_hz)
    return out


def sim_settles(
    t: np.ndarray, w_m: np.ndarray, w_ref: np.ndarray, flags: np.ndarray, status: str
) -> bool:
    """The settling criterion of a tracking run (module docstring).

    Parameters
    ----------
    t, w_m, w_ref : numpy.ndarray
        Sample times (s), speed and reference (rad/s).
    flags : numpy.ndarray
        Limiter bits per sample.
    status : str
        The run's status (``"ok"`` if it ran to the end).
    """
    if status != "ok" or t.size == 0:
        return False
    e = np.abs(np.asarray(w_m) - np.asarray(w_ref))
    if not np.all(np.isfinite(e)):
        return False
    last = t > t[-1] - SETTLE_WINDOW_S
    prev = (t > t[-1] - 2 * SETTLE_WINDOW_S) & ~last
    if np.any(np.asarray(flags)[last]):
        return False
    ref = max(abs(float(w_ref[-1])), 1.0)
    e_last = float(np.max(e[last]))
    e_prev = float(np.max(e[prev])) if prev.any() else math.inf
    return e_last <= max(e_prev, 0.01 * ref) and e_last < SETTLE_FRACTION * ref


def tracking_figures(
    ctrl: Any, scenario: Any, plant: MotorParams, inverter: InverterParams, sim: SimulationParams
) -> dict[str, Any]:
    """Simulate the tracking scenario on the drawn plant; its figures of merit.

    Parameters
    ----------
    ctrl : Controller
        A fresh controller (designed from the nominal motor).
    scenario : Scenario
        The tracking scenario.
    plant : MotorParams
        The drawn motor.
    inverter : InverterParams
        The inverter (with the draw's delay).
    sim : SimulationParams
        Modulation.

    Returns
    -------
    dict
        The flat :meth:`TrackingMetrics.as_dict` (``status`` renamed ``sim_status``) and
        ``sim_settles``.
    """
    try:
        res = simulate(ctrl, scenario, plant, inverter, sim, progress=False)
    except SimulationDiverged as exc:  # tripped or NaN: the run up to then is the result
        if not isinstance(exc.result, SimulationResult):
            raise
        res = exc.result
    m = tracking_metrics(res, scenario.events).as_dict()
    m.pop("controller")
    m["sim_status"] = m.pop("status")
    m["sim_settles"] = sim_settles(res.t, res.w_m, res.w_ref, res.flags, res.status)
    return m


def plant_models(
    plant: MotorParams, inverter: InverterParams, ops: dict[str, list[float]]
) -> dict[str, Any]:
    """The linearized drawn plant at each operating point (shared by every loop of a draw:
    a delay is a closed-loop state).

    Parameters
    ----------
    plant : MotorParams
        The drawn motor.
    inverter : InverterParams
        The inverter without delay.
    ops : dict
        ``{kind: [w_m, T_L]}`` (rad/s, N m).

    Returns
    -------
    dict
        ``{kind: PlantModel}``, or the error text where no operating point exists.
    """
    out: dict[str, Any] = {}
    for kind, (w_m, T_L) in ops.items():
        try:
            op = operating_point(plant, inverter, w_m, T_L)
            out[kind] = linearize_plant(plant, inverter, op)
        except ParameterError as exc:
            out[kind] = str(exc)
    return out


def display_name(name: str, motor: MotorParams, inverter: InverterParams, options: dict) -> str:
    """The display name of registry controller ``name`` (``"pi-1"`` -> ``"PI-1"``).

    Parameters
    ----------
    name : str
        Registry name.
    motor, inverter : MotorParams, InverterParams
        The design motor and the inverter.
    options : dict
        Controller settings.
    """
    with warnings.catch_warnings():  # mpc-1d without a delay: a result, not a warning
        warnings.simplefilter("ignore", PmsmlabWarning)
        return make_controller(name, motor, inverter, **options_for(name, options)).name


def check_row(draw: int, delay: int, p: Any) -> dict[str, Any]:
    """The row of one check-sweep point: measured and predicted stiffness and phase.

    Parameters
    ----------
    draw, delay : int
        The draw and its computation delay (periods).
    p : SweepPoint
        The swept point (speed phasor per unit load torque).

    Returns
    -------
    dict
        ``draw, delay_periods, controller, frequency_hz, stiffness_db,
        predicted_stiffness_db, phase_deg, predicted_phase_deg, delta_db, delta_deg, thd,
        limiters, error``.
    """
    meas = 1.0 / p.measured if p.measured and not np.isnan(p.measured) else complex(math.nan)
    pred = 1.0 / p.predicted
    m_db = 20 * math.log10(abs(meas)) if abs(meas) > 0 else math.nan
    p_db = 20 * math.log10(abs(pred))
    d_deg = (math.degrees(np.angle(meas) - np.angle(pred)) + 180.0) % 360.0 - 180.0
    return {
        "draw": draw,
        "delay_periods": delay,
        "controller": p.controller,
        "frequency_hz": p.frequency_hz,
        "stiffness_db": m_db,
        "predicted_stiffness_db": p_db,
        "phase_deg": math.degrees(np.angle(meas)),
        "predicted_phase_deg": math.degrees(np.angle(pred)),
        "delta_db": m_db - p_db,
        "delta_deg": d_deg,
        "thd": p.thd,
        "limiters": p.limiters,
        "error": p.error or "",
    }


def robustness_point(point: dict[str, Any]) -> dict[str, Any]:
    """Every figure of one drawn plant, for each delay and controller (an executor point).

    Parameters
    ----------
    point : dict
        ``motor`` (nominal), ``inverter``, ``factors``, ``delays``, ``controllers``,
        ``options`` (per controller), ``modulation``, ``integrator``, ``scenario``,
        ``frequencies``, ``ops`` (``{"stiffness": [w_m, T_L], "bode": [w_m, T_L]}``).

    Returns
    -------
    dict
        ``{"rows": [...]}``, one per delay and controller, in that order.
    """
    nominal = MotorParams(**point["motor"])
    plant = perturbed_motor(nominal, point["factors"])
    inverter = InverterParams(**point["inverter"])
    sim = SimulationParams(modulation=point["modulation"], integrator=point["integrator"])
    scenario = resolve_scenario(point["scenario"])
    plants = plant_models(plant, inverter, point["ops"])
    rows = []
    for delay in point["delays"]:
        inv = delayed_inverter(inverter, delay)
        for name in point["controllers"]:
            opts = point["options"].get(name, {})
            with warnings.catch_warnings():  # mpc-1d without a delay: a result, not a warning
                warnings.simplefilter("ignore", PmsmlabWarning)
                ctrl = make_controller(name, nominal, inv, **opts)
                fresh = make_controller(name, nominal, inv, **opts)
            row: dict[str, Any] = {"delay_periods": delay, "controller": ctrl.name}
            row.update(linear_figures(ctrl, plants, delay, point["frequencies"]))
            row.update(tracking_figures(fresh, scenario, plant, inv, sim))
            rows.append(row)
    return {"rows": rows}


def check_point(point: dict[str, Any]) -> dict[str, Any]:
    """The stiffness sweep of one drawn plant and delay (an executor point, serial inside).

    Parameters
    ----------
    point : dict
        ``draw, delay, factors, controllers, options, motor, inverter, frequencies,
        modulation, integrator``.

    Returns
    -------
    dict
        ``{"rows": [...]}``, :func:`~pmsmlab.analysis.robustness_loops.check_row` per point.
    """
    motor = MotorParams(**point["motor"])
    inv = delayed_inverter(InverterParams(**point["inverter"]), point["delay"])
    sw = SweepSettings(
        kind="stiffness",
        frequencies=tuple(point["frequencies"]),
        modulation=point["modulation"],
        integrator=point["integrator"],
    )
    opts: dict[str, Any] = {}
    for o in point["options"].values():
        opts.update(o)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PmsmlabWarning)
        res = run_sweep(
            sw,
            point["controllers"],
            motor,
            inv,
            opts,
            executor="serial",
            progress=False,
            plant_motor=perturbed_motor(motor, point["factors"]),
        )
    pts = [p for p in res.points if not p.trace_only]
    return {"rows": [check_row(point["draw"], point["delay"], p) for p in pts]}


def bench_point(point: dict[str, Any]) -> dict[str, Any]:
    """The bench-amplitude check of one loop on the nominal plant (an executor point).

    Parameters
    ----------
    point : dict
        ``controller, options, motor, inverter, delay, bandwidth`` (``[f_3db_hz, peak_db,
        peak_hz]``), ``integrator``.

    Returns
    -------
    dict
        :func:`~pmsmlab.analysis.bandwidth.bench_check`'s keys.
    """
    inv = delayed_inverter(InverterParams(**point["inverter"]), point["delay"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PmsmlabWarning)
        return bench_check(
            point["controller"],
            point["options"],
            MotorParams(**point["motor"]),
            inv,
            Bandwidth(*point["bandwidth"]),
            integrator=point["integrator"],
        )


def flat_row(
    i: int, f: dict[str, float], plant: MotorParams, r: dict[str, Any], frequencies: Sequence[float]
) -> dict[str, Any]:
    """A row of :func:`robustness_point` as a study row: the draw, its factors and plant
    parameters, the scalar figures, and each linear curve as one column per frequency
    (``stiffness_db@2Hz`` ...).

    Parameters
    ----------
    i : int
        The draw number (0: the nominal plant).
    f : dict
        Its factors.
    plant : MotorParams
        The drawn motor.
    r : dict
        One row of the point's result.
    frequencies : sequence of float
        The study's frequencies (Hz).
    """
    row: dict[str, Any] = {
        "draw": i,
        "delay_periods": r["delay_periods"],
        "controller": r["controller"],
    }
    row.update({f"{p}_factor": f[p] for p in PARAMETERS})
    row.update(R_ohm=plant.R, L_e_H=plant.L_e, k_e_Nm_per_A=plant.k_e, J_kgm2=plant.J)
    scalars = {
        k: v
        for k, v in r.items()
        if not isinstance(v, list) and k not in ("delay_periods", "controller")
    }
    sd = [v for v in r["stiffness_db"] if not math.isnan(v)]
    scalars["stiffness_min_db"] = min(sd) if sd else math.nan
    scalars["verdicts_agree"] = bool(r["stable"]) == bool(r["sim_settles"])
    row.update(scalars)
    for key in ("stiffness_db", "bode_gain_db", "bode_phase_deg"):
        for fr, v in zip(frequencies, r[key], strict=True):
            row[f"{key}@{fr:.4g}Hz"] = v
    return row
