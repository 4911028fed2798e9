"""One sweep point, simulated: the operating point from rest, then one frequency from its
snapshot (settling stretch, estimation window), as :mod:`pmsmlab.analysis.sweep` describes.

:func:`measure_point` is what the executor runs in a worker; it takes and returns plain
data (it pickles by name, and keys the point cache).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from pmsmlab.analysis.estimate import fit_sinusoid
from pmsmlab.analysis.sweep_settings import SweepSettings
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.observer_stage import state_of_data
from pmsmlab.engine.result import Snapshot
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.observers.config import observer_from_mapping, with_model
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SensorParams,
    SimulationParams,
)
from pmsmlab.params.motor import Motor
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import state_from_floats


def periods_to_time(T_s: float, t: float) -> float:
    """``t`` rounded up to whole control periods (s).

    Parameters
    ----------
    T_s : float
        Control period (s).
    t : float
        A duration (s).
    """
    return math.ceil(t / T_s - 1e-9) * T_s


def reach_operating_point(
    controller_name: str,
    motor: MotorParams,
    inverter: InverterParams,
    sim: SimulationParams,
    settings: SweepSettings,
    op_time: float,
    options: dict,
    plant_motor: MotorParams | None = None,
    scenario: Scenario | None = None,
    mechanics: MechanicsParams | None = None,
    sensors: SensorParams | None = None,
    observer: Any = None,
) -> tuple[Snapshot, dict]:
    """Run from rest to the operating point; returns the snapshot and a summary.

    Parameters
    ----------
    controller_name : str
        Registry name or user controller reference.
    motor : MotorParams
        The nominal model the controller is designed from (Table I).
    inverter : InverterParams
        Inverter parameters (V_dc, control period T_s).
    sim : SimulationParams
        Simulation settings (modulation).
    settings : SweepSettings
        The sweep (its operating point ``w_m``, ``T_L``).
    op_time : float
        How long to run towards the operating point (s; rounded up to whole control
        periods).
    options : dict
        Controller settings passed to the registry.
    plant_motor : MotorParams, optional
        The motor simulated (default ``motor``).
    scenario : Scenario, optional
        Run this scenario first and then hold its final values for ``op_time``
        (:func:`pmsmlab.engine.scenario_refs.sweep_operating_point`); default: the
        constant ``w_m`` and ``T_L`` from rest.
    mechanics : MechanicsParams, optional
        The shaft; rigid when omitted (the controller is designed on the rigid
        equivalent).
    sensors : SensorParams, optional
        Sensors between plant and controller (ideal when omitted).
    observer : ObserverConfig, optional
        An observer between the sensors and the controller (its model the design motor
        unless it names one).
    """
    ctrl = make_controller(controller_name, design_motor(motor, mechanics), inverter, **options)
    w_op, T_op = settings.operating_point()
    if scenario is None:
        sc = Scenario(
            name="operating-point",
            t_end=periods_to_time(inverter.T_s, op_time),
            speed_ref=SpeedReference(w_0=w_op),
            load=LoadTorque.constant(T_op),
        )
    else:
        sc = Scenario(
            name=f"{scenario.name}-operating-point",
            t_end=periods_to_time(inverter.T_s, scenario.t_end + op_time),
            speed_ref=scenario.speed_ref,
            load=scenario.load,
        )
    res = simulate(
        ctrl,
        sc,
        plant_motor or motor,
        inverter,
        sim,
        mechanics=mechanics,
        sensors=sensors,
        observer=with_model(observer, design_motor(motor, mechanics)),
    )
    last = slice(-100, None)
    summary = {
        "t_s": float(sc.t_end),
        "w_m_rad_s": float(res.w_m[-1]),
        "i_d_A": float(res.i_d[-1]),
        "i_q_A": float(res.i_q[-1]),
        "v_d_V": float(res.v_d[-1]),
        "v_q_V": float(res.v_q[-1]),
        "speed_error_last_0.1s_rad_s": float(np.max(np.abs(res.w_m[last] - settings.w_m))),
    }
    return res.snapshot, summary


def design_motor(motor: Motor, mechanics: MechanicsParams | None) -> Motor:
    """The motor the controllers are designed on: the rigid equivalent of the drive.

    Parameters
    ----------
    motor : MotorParams or SalientMotorParams
        The motor (the motor side of a two-mass drive).
    mechanics : MechanicsParams, optional
        The shaft (None: rigid).
    """
    return motor if mechanics is None else mechanics.rigid_equivalent(motor)


def sinestream_point(
    run: Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]],
    f: float,
    amplitude: float,
    t_settle: float,
    window_s: float,
    T_s: float,
) -> dict[str, Any]:
    """One sinestream point on any system: settle, then estimate over the window.

    Parameters
    ----------
    run : callable
        ``run(t_end) -> (t, y, flags)``: simulates ``t_end`` seconds with the sinusoid
        ``amplitude · sin(2π f t)`` injected from ``t = 0`` and returns the sample times
        (s, from the start of the injection), the response and the limiter flags per sample.
    f, amplitude : float
        Excitation frequency (Hz) and amplitude.
    t_settle, window_s : float
        Settling stretch and estimation window (s); the window is the last ``window_s`` of
        the run.
    T_s : float
        Sample period (s); the run lasts a whole number of samples.

    Returns
    -------
    dict
        ``re, im``: the response phasor per unit excitation (relative to sin 2πft);
        ``thd, settling``: quality figures of the fit; ``flags`` in the window and
        ``flags_settle`` before it.
    """
    t_end = periods_to_time(T_s, t_settle + window_s)
    t, y, flags = run(t_end)
    win = t >= t_end - window_s - 1e-12
    fit = fit_sinusoid(t[win], y[win], f)
    return {
        "re": fit.phasor.real / amplitude,
        "im": fit.phasor.imag / amplitude,
        "thd": fit.thd,
        "settling": fit.settling,
        "flags": int(np.bitwise_or.reduce(flags[win])),
        "flags_settle": int(np.bitwise_or.reduce(flags[~win])) if (~win).any() else 0,
    }


def measure_point(point: dict[str, Any]) -> dict[str, Any]:
    """Simulate one sweep point of the drive from its snapshot (see the module docstring).

    Top-level so that it pickles by name for worker processes and Dask.

    Parameters
    ----------
    point : dict
        The JSON-able point: controller, settings, frequency, snapshot (module docstring).
    """
    motor = MotorParams.from_mapping(point["motor"])
    design = MotorParams.from_mapping(point["design_motor"]) if "design_motor" in point else motor
    inverter = InverterParams(**point["inverter"])
    mech = MechanicsParams(**point["mechanics"]) if point.get("mechanics") is not None else None
    sim = SimulationParams(modulation=point["modulation"], integrator=point["integrator"])
    sensors = SensorParams(**point.get("sensors", {}))
    f, A = point["f"], point["amplitude"]
    s_state = point["snapshot"].get("sensor_state")
    observer = observer_of(point.get("observer"), design_motor(design, mech))
    o_state = point["snapshot"].get("observer_state")
    snap = Snapshot(
        k=point["snapshot"]["k"],
        x=state_from_floats(point["snapshot"]["x"]),
        controller_state=np.array(point["snapshot"]["controller_state"]),
        sensor_state=None if s_state is None else np.array(s_state),
        observer_state=None
        if observer is None
        else state_of_data(observer, observer.motor, inverter, o_state),
    )
    t0 = snap.k * inverter.T_s
    phi = -2.0 * math.pi * f * t0  # the sinusoid starts at zero at the snapshot
    if point["kind"] == "stiffness":
        ref = SpeedReference(w_0=point["w_m"])
        load = LoadTorque(T_0=point["T_L"], A=A, f=f, phi=phi)
    else:
        ref = SpeedReference(w_0=point["w_m"], A=A, f=f, phi=phi)
        load = LoadTorque.constant(point["T_L"])
    results = []

    def run(t_end: float):
        sc = Scenario(name=f"{point['kind']}-{f:g}Hz", t_end=t_end, speed_ref=ref, load=load)
        ctrl = make_controller(
            point["controller"], design_motor(design, mech), inverter, **point["options"]
        )
        res = simulate(
            ctrl,
            sc,
            motor,
            inverter,
            sim,
            start=snap,
            mechanics=mech,
            sensors=sensors,
            observer=observer,
        )
        results.append(res)
        return res.t - t0, res.w_m, res.flags

    out = sinestream_point(run, f, A, point["t_settle"], point["window_s"], inverter.T_s)
    if results[0].w_L is not None:
        out["load_side"] = _load_side(results[0], f, A, point["window_s"], t0)
    if point.get("trace"):
        res = results[0]
        out["trace"] = {
            "time_s": (res.t - t0).tolist(),
            "speed_ref_rad_s": res.w_ref.tolist(),
            "speed_rad_s": res.w_m.tolist(),
            "load_torque_Nm": res.T_L.tolist(),
            "i_d_A": res.i_d.tolist(),
            "i_q_A": res.i_q.tolist(),
            "v_d_V": res.v_d.tolist(),
            "v_q_V": res.v_q.tolist(),
            "window_start_s": float(res.t[-1] - t0 + inverter.T_s - point["window_s"]),
        }
    return out


def observer_data(observer: Any) -> dict | None:
    """A sweep's observer as a point carries it (kind, settings, initial error), or None.

    Parameters
    ----------
    observer : ObserverConfig or None
        The observer.
    """
    if observer is None:
        return None
    d = observer.describe()
    return {"kind": d["kind"], "theta_error_0": d["theta_error_0"], **d.get("settings", {})}


def observer_of(data: dict | None, motor: Motor) -> Any:
    """The observer of :func:`observer_data`, its model ``motor`` (None: none).

    Parameters
    ----------
    data : dict or None
        From :func:`observer_data`.
    motor : Motor
        The observer's model (the design motor).
    """
    if data is None:
        return None
    return with_model(observer_from_mapping(data), motor)


def _load_side(res, f: float, A: float, window_s: float, t0: float) -> dict[str, float]:
    """The load-side speed phasor per unit excitation, fitted on the same window as the
    motor side (the last ``window_s`` of the run)."""
    t = res.t - t0
    win = t >= t[-1] + res.t[1] - res.t[0] - window_s - 1e-12
    fit = fit_sinusoid(t[win], res.w_L[win], f)
    return {"re": fit.phasor.real / A, "im": fit.phasor.imag / A, "thd": fit.thd}
