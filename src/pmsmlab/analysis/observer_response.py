"""PI against MPC without an encoder: each controller sensored and fed by each observer at one
operating point, the protocol's response table (docs/model.md, "Observers: the protocol").

Per controller and observer (``sensored``: none):

- the linear closed loop at ``(w, T)`` with the observer's error dynamics
  (:mod:`pmsmlab.analysis.observer_linear`): its largest pole ``|z|``, the predicted dynamic
  stiffness ``|T_L/ω_m|`` (dB) at :data:`FREQUENCIES` and the small-signal speed bandwidth
  (:func:`pmsmlab.analysis.bandwidth.speed_bandwidth`; a loop with a pole outside the unit
  circle has none);
- the simulated stiffness at the same frequencies: the operating point reached from rest,
  then a sinusoidal load of :data:`AMPLITUDE` from its snapshot
  (:func:`pmsmlab.analysis.sweep_point.measure_point`, one executor point per frequency);
- a tracking run from rest (:func:`tracking_point`): the reference steps to ``w`` at 0, the
  load to ``T`` at :data:`T_LOAD`; rise time, overshoot, the speed dip at the load step and
  the recovery (:func:`pmsmlab.analysis.metrics.tracking_metrics`), and the RMS angle error
  over the last :data:`TRACK_WINDOW` s.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from pmsmlab import __version__
from pmsmlab.analysis.bandwidth import speed_bandwidth
from pmsmlab.analysis.executor import run_simulation_points
from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.metrics import tracking_metrics
from pmsmlab.analysis.observer_points import motor_data, motor_of
from pmsmlab.analysis.sweep_point import (
    measure_point,
    observer_data,
    observer_of,
    periods_to_time,
    reach_operating_point,
)
from pmsmlab.analysis.sweep_settings import SweepSettings, window_s
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.observer_stage import state_data
from pmsmlab.engine.result import SimulationResult
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import SimulationDiverged
from pmsmlab.observers.config import ObserverConfig
from pmsmlab.params import InverterParams, SimulationParams
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import state_to_floats

#: Stiffness frequencies (Hz), the load sinusoid's amplitude (N m).
FREQUENCIES = (2.0, 20.0)
AMPLITUDE = 1.0
#: Tracking run: length, load step, the angle error's window (s).
TRACK_T_END = 2.0
T_LOAD = 1.0
TRACK_WINDOW = 0.5
#: Operating-point run before the stiffness points (s).
OP_TIME = 2.0
#: A largest pole below this has a bandwidth: a pole on the unit circle to rounding is the
#: PI's speed integrator without gain (``K_i = 0`` on a motor without friction), which the
#: speed does not see.
MARGINAL = 1.0 + 1e-9


def tracking_point(point: dict[str, Any]) -> dict[str, Any]:
    """The tracking run of one controller and observer (module docstring).

    Parameters
    ----------
    point : dict
        ``motor`` (:func:`~pmsmlab.analysis.observer_points.motor_data`), ``inverter``,
        ``controller``, ``observer`` (:func:`~pmsmlab.analysis.sweep_point.observer_data`
        or None), ``w`` (rad/s), ``T`` (N m), ``modulation``, ``integrator``.
    """
    motor = motor_of(point["motor"])
    inverter = InverterParams(**point["inverter"])
    sim = SimulationParams(modulation=point["modulation"], integrator=point["integrator"])
    sc = Scenario(
        "tracking",
        TRACK_T_END,
        SpeedReference(w_0=point["w"]),
        LoadTorque.step_profile([(T_LOAD, point["T"])]),
        (T_LOAD,),
    )
    ctrl = make_controller(point["controller"], motor, inverter)
    try:
        r = simulate(ctrl, sc, motor, inverter, sim, observer=observer_of(point["observer"], motor))
    except SimulationDiverged as exc:
        if not isinstance(exc.result, SimulationResult):
            raise
        r = exc.result
    m = tracking_metrics(r, sc.events)
    win = r.t >= TRACK_T_END - TRACK_WINDOW
    rms = (
        float(np.degrees(np.sqrt(np.mean(r.estimated[win, 2] ** 2))))
        if r.estimated is not None and win.any()
        else 0.0
    )
    return {
        "rise_time_s": m.rise_time_s,
        "overshoot_pct": m.overshoot_pct,
        "dip_rad_s": m.dips_rad_s[0] if m.dips_rad_s else math.nan,
        "recovery_s": m.recoveries_s[0] if m.recoveries_s else math.nan,
        "speed_end_rad_s": float(r.w_m[-1]),
        "angle_rms_deg": rms,
        "status": r.status,
    }


def response_rows(
    motor: Any,
    inverter: InverterParams,
    controllers: tuple[str, ...],
    observers: tuple[str, ...],
    w: float,
    T: float,
    *,
    modulation: str = "switched",
    integrator: str = "exact",
    executor: str = "process",
    workers: int | None = None,
    cache_dir: Any = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """The response table (module docstring): one row per controller and observer.

    Parameters
    ----------
    motor : Motor
        Plant, design and observer model.
    inverter : InverterParams
        The inverter.
    controllers, observers : tuple of str
        Registry names; observer kinds (each also ``sensored``).
    w, T : float
        Operating speed (rad/s) and load (N m).
    modulation, integrator : str
        Of every run.
    executor, workers, cache_dir, progress
        As for :func:`pmsmlab.analysis.executor.run_points`.
    """
    sim = SimulationParams(modulation=modulation, integrator=integrator)
    settings = SweepSettings(
        kind="stiffness",
        frequencies=FREQUENCIES,
        modulation=modulation,
        integrator=integrator,
        amplitude=AMPLITUDE,
        w_m=w,
        T_L=T,
    )
    rows: list[dict[str, Any]] = []
    stiff_points: list[dict[str, Any]] = []
    track_points: list[dict[str, Any]] = []
    for ctrl_name in controllers:
        for kind in ("sensored", *observers):
            obs = None if kind == "sensored" else ObserverConfig(kind, motor=motor)
            ctrl = make_controller(ctrl_name, motor, inverter)
            cl = linear_closed_loop(ctrl, motor, inverter, w, T, observer=obs)
            z = float(np.max(np.abs(cl.poles())))
            row: dict[str, Any] = {"controller": ctrl_name, "observer": kind, "max_pole": z}
            for f in FREQUENCIES:
                row[f"stiffness_{f:g}Hz_pred_dB"] = -20 * math.log10(abs(cl.speed_per_load(f)))
            row["bandwidth_hz"] = (  # a pole on the circle: an unused integrator (K_i = 0)
                speed_bandwidth(cl, 0.5 / inverter.T_s).f_3db_hz if z < MARGINAL else math.nan
            )
            rows.append(row)
            snap, _ = reach_operating_point(
                ctrl_name, motor, inverter, sim, settings, OP_TIME, {}, observer=obs
            )
            snap_d: dict[str, Any] = {
                "k": snap.k,
                "x": state_to_floats(snap.x),
                "controller_state": np.asarray(snap.controller_state).tolist(),
            }
            base = {
                "kind": "stiffness",
                "controller": ctrl_name,
                "options": {},
                "motor": dataclasses.asdict(motor),
                "inverter": dataclasses.asdict(inverter),
                "modulation": modulation,
                "integrator": integrator,
                "amplitude": AMPLITUDE,
                "w_m": w,
                "T_L": T,
                "snapshot": snap_d,
                "version": __version__,
            }
            if obs is not None:
                base["observer"] = observer_data(obs)
                snap_d["observer_state"] = state_data(snap.observer_state)
            for f in FREQUENCIES:
                t_settle = periods_to_time(inverter.T_s, max(1.0, 4.0 / f))
                stiff_points.append(
                    dict(base, f=f, t_settle=t_settle, window_s=window_s(settings, f), trace=False)
                )
            track_points.append(
                {
                    "motor": motor_data(motor),
                    "inverter": dataclasses.asdict(inverter),
                    "controller": ctrl_name,
                    "observer": observer_data(obs),
                    "w": w,
                    "T": T,
                    "modulation": modulation,
                    "integrator": integrator,
                    "version": __version__,
                }
            )
    run = {"cache_dir": cache_dir, "executor": executor, "workers": workers, "progress": progress}
    stiff = run_simulation_points(measure_point, stiff_points, desc="stiffness", **run)
    track = run_simulation_points(tracking_point, track_points, desc="tracking", **run)
    nf = len(FREQUENCIES)
    for i, row in enumerate(rows):
        for j, f in enumerate(FREQUENCIES):
            r = stiff[i * nf + j].result
            row[f"stiffness_{f:g}Hz_sim_dB"] = (
                -20 * math.log10(abs(complex(r["re"], r["im"]))) if r is not None else math.nan
            )
        t = track[i].result or {"status": f"failed: {track[i].error}"}
        row.update({k: t.get(k, math.nan) for k in TRACK_COLUMNS})
    return rows


#: The tracking columns of a row.
TRACK_COLUMNS = (
    "rise_time_s",
    "overshoot_pct",
    "dip_rad_s",
    "recovery_s",
    "speed_end_rad_s",
    "angle_rms_deg",
    "status",
)
#: Every column of a row, in order.
RESPONSE_COLUMNS = (
    "controller",
    "observer",
    "max_pole",
    *(f"stiffness_{f:g}Hz_pred_dB" for f in FREQUENCIES),
    *(f"stiffness_{f:g}Hz_sim_dB" for f in FREQUENCIES),
    "bandwidth_hz",
    *TRACK_COLUMNS,
)
