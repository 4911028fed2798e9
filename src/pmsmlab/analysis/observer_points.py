"""The executor points of the observer protocol and what each computes: one simulation of a
controller fed by an observer (:func:`protocol_point`), scored by the angle and speed
errors of the estimate. Definitions in :mod:`pmsmlab.analysis.observer_protocol`. The
point function is top-level, so that it pickles by name for worker processes and Dask.

Kinds of point (``point["mode"]``):

``steady``
    The drive started at the reference speed ``w`` (rad/s), no current; the load steps to
    ``T`` (N m) at ``t_load``; scored over the last ``window`` seconds: angle error RMS and
    peak (electrical degrees), speed-estimate error RMS (rad/s), mean speed (rad/s);
    ``stable``: the run ends without a trip and the angle error stays below
    :data:`LOST_DEG` and the speed estimate within :data:`LOST_SPEED` of the rated speed
    of the truth over the window.
``converge``
    As ``steady`` without load, the estimate started ``theta_error_0`` off: the
    convergence time, the first sample after which ``|δ|`` stays below
    :data:`CONVERGED_DEG`.
``ramp``
    Rated load from the start, the reference ramped from ``w`` to zero over the run: the
    lowest stable speed, the mean speed over the last :data:`RAMP_AVERAGE_S` before the
    angle error first exceeds :data:`LOST_DEG` (the end speed when it never does).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.result import SimulationResult
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, SimulationDiverged
from pmsmlab.observers.config import ObserverConfig
from pmsmlab.params import (
    InverterParams,
    MotorParams,
    SalientMotorParams,
    SensorParams,
    SimulationParams,
)
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state

#: An angle error beyond this (electrical degrees) is a lost estimate.
LOST_DEG = 30.0
#: A speed-estimate error beyond this fraction of the rated speed is a lost estimate.
LOST_SPEED = 0.2
#: Convergence: the angle error stays below this (electrical degrees).
CONVERGED_DEG = 2.0
#: The ramp's lowest stable speed: the mean speed over this long before the loss (s).
RAMP_AVERAGE_S = 0.05

#: Motor classes by name (a point carries its motor as data).
MOTOR_CLASSES = {"MotorParams": MotorParams, "SalientMotorParams": SalientMotorParams}


def motor_data(motor: Any) -> dict[str, Any]:
    """``motor`` as a point carries it: its class name and fields.

    Parameters
    ----------
    motor : MotorParams or SalientMotorParams
        The motor.
    """
    return {"class": type(motor).__name__, "fields": dataclasses.asdict(motor)}


def motor_of(data: dict[str, Any]) -> Any:
    """The motor of :func:`motor_data`.

    Parameters
    ----------
    data : dict
        ``{"class", "fields"}``.
    """
    return MOTOR_CLASSES[data["class"]](**data["fields"])


def perturbed(motor: Any, error: dict[str, Any]) -> Any:
    """The observer's model with one parameter error: ``error = {"param": name,
    "factor": f}`` scales ``R``, ``L_d``, ``L_q`` or ``psi_f`` (through ``k_e``); other
    errors (dead time, noise) leave the model exact.

    Parameters
    ----------
    motor : MotorParams or SalientMotorParams
        The nominal motor.
    error : dict
        The error (:data:`pmsmlab.analysis.observer_protocol.ERRORS`).
    """
    p, f = error.get("param"), float(error.get("factor", 1.0))
    if p is None:
        return motor
    if p == "psi_f":
        return dataclasses.replace(motor, k_e=motor.k_e * f)
    if isinstance(motor, MotorParams):  # L = L_d = L_q of a surface motor
        if p in ("L_d", "L_q"):
            return dataclasses.replace(motor, L=motor.L * f, L_m=motor.L_m * f)
        return dataclasses.replace(motor, **{p: getattr(motor, p) * f})
    return dataclasses.replace(motor, **{p: getattr(motor, p) * f})


def _scenario(point: dict[str, Any]) -> Scenario:
    t_end, w, T = point["t_end"], point["w"], point["T"]
    if point["mode"] == "ramp":
        steps = tuple((t_end * i / 200.0, w * (1.0 - i / 200.0)) for i in range(1, 201))
        return Scenario("ramp", t_end, SpeedReference(w_0=w, steps=steps), LoadTorque.constant(T))
    load = LoadTorque.step_profile([(point["t_load"], T)]) if T else LoadTorque()
    return Scenario("protocol", t_end, SpeedReference(w_0=w), load, (point["t_load"],))


def protocol_point(point: dict[str, Any]) -> dict[str, Any]:
    """Simulate one point of the protocol (module docstring).

    Parameters
    ----------
    point : dict
        ``motor`` (:func:`motor_data`), ``inverter`` (fields), ``observer`` (kind),
        ``controller``, ``mode``, ``w`` (rad/s), ``T`` (N m), ``t_end``, ``t_load``,
        ``window`` (s), ``w_rated`` (rad/s), ``error`` (``name``, ``param``, ``factor``,
        ``dead_time``, ``sigma_i``), ``theta_error_0`` (rad), ``modulation``,
        ``integrator``.

    Returns
    -------
    dict
        ``angle_rms_deg, angle_peak_deg, speed_err_rms, w_mean, stable, t_converge,
        w_lowest, status``; an observer that cannot run on the motor (``usable`` false)
        gives ``status`` its reason and NaN figures.
    """
    motor = motor_of(point["motor"])
    err = point["error"]
    inverter = InverterParams(**dict(point["inverter"], dead_time=err.get("dead_time", 0.0)))
    sim = SimulationParams(modulation=point["modulation"], integrator=point["integrator"])
    sensors = SensorParams(sigma_i=err["sigma_i"]) if err.get("sigma_i") else None
    observer = ObserverConfig(
        point["observer"],
        theta_error_0=point["theta_error_0"],
        motor=perturbed(motor, err),
    )
    ctrl = make_controller(point["controller"], motor, inverter)
    sc = _scenario(point)
    nan = math.nan
    out: dict[str, Any] = {
        "angle_rms_deg": nan,
        "angle_peak_deg": nan,
        "speed_err_rms": nan,
        "w_mean": nan,
        "stable": False,
        "usable": True,
        "t_converge": nan,
        "w_lowest": nan,
        "status": "ok",
    }
    x0 = initial_state(0.0, 0.0, point["w"], 0.0)
    try:
        r = simulate(ctrl, sc, motor, inverter, sim, x0=x0, sensors=sensors, observer=observer)
    except SimulationDiverged as exc:
        if not isinstance(exc.result, SimulationResult):
            raise
        r = exc.result
        out["status"] = str(exc)
    except ParameterError as exc:
        if exc.field.endswith(".motor"):  # the observer cannot work on this motor
            out["usable"] = False
            out["status"] = f"unusable: {exc.reason}"
            return out
        raise
    if r.estimated is None or r.t.size == 0:
        return out
    delta = np.degrees(np.abs(r.estimated[:, 2]))
    w_err = r.estimated[:, 1] - r.w_m
    if point["mode"] == "ramp":
        lost = np.nonzero(~(delta < LOST_DEG))[0]
        if out["status"] != "ok" and lost.size == 0:
            lost = np.array([r.t.size - 1])
        k = int(lost[0]) if lost.size else r.t.size - 1
        n_avg = max(1, int(round(RAMP_AVERAGE_S / inverter.T_s)))
        out["w_lowest"] = float(np.mean(r.w_m[max(0, k - n_avg) : k + 1]))
        out["stable"] = lost.size == 0 and out["status"] == "ok"
        return out
    full = r.t.size == int(round(point["t_end"] / inverter.T_s))
    win = r.t >= point["t_end"] - point["window"]
    if point["mode"] == "converge":
        bad = np.nonzero(~(delta < CONVERGED_DEG))[0]
        if full and (bad.size == 0 or bad[-1] < r.t.size - 1):
            out["t_converge"] = float(r.t[bad[-1] + 1]) if bad.size else 0.0
    d, e = delta[win], w_err[win]
    if d.size:
        out["angle_rms_deg"] = float(np.sqrt(np.mean(d**2)))
        out["angle_peak_deg"] = float(np.max(d))
        out["speed_err_rms"] = float(np.sqrt(np.mean(e**2)))
        out["w_mean"] = float(np.mean(r.w_m[win]))
    out["stable"] = bool(
        full
        and out["status"] == "ok"
        and d.size > 0
        and np.all(d < LOST_DEG)
        and np.all(np.abs(e) < LOST_SPEED * point["w_rated"])
    )
    return out
