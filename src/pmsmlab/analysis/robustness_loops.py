"""Per-loop figures of a robustness study on one drawn plant: the linear ones (stability,
stiffness and Bode curves, bandwidth) and the simulated tracking run with its settling
criterion (definitions in :mod:`pmsmlab.analysis.robustness`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pmsmlab.errors import ParameterError, SimulationDiverged
from pmsmlab.params import InverterParams, MotorParams, SimulationParams

#: Error envelope criterion of ``sim_settles`` (see :mod:`pmsmlab.analysis.robustness`).
SETTLE_WINDOW_S = 0.25
SETTLE_FRACTION = 0.2


def _bandwidth_hz(A: np.ndarray, B_ref: np.ndarray, T_s: float) -> float:
    """First −3 dB crossing of the linear reference → speed gain (Hz), NaN if none."""
    f = np.geomspace(0.1, 0.45 / T_s, 400)
    z = np.exp(2j * np.pi * f * T_s)
    b = (z[:, None] ** np.arange(B_ref.shape[1])[None, :]) @ B_ref.T  # (n_f, n)
    M = z[:, None, None] * np.eye(A.shape[0])[None] - A[None]
    g = np.abs(np.linalg.solve(M, b[:, :, None])[:, 2, 0])
    below = np.nonzero(g < 10 ** (-3 / 20))[0]
    if below.size == 0 or below[0] == 0:
        return math.nan
    k = int(below[0])
    lg = 20 * np.log10(g[k - 1 : k + 1])
    lf = np.log10(f[k - 1 : k + 1])
    return float(10 ** (lf[0] + (-3 - lg[0]) * (lf[1] - lf[0]) / (lg[1] - lg[0])))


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
        ``rho, stable, bandwidth_hz, stiffness_db, bode_gain_db, bode_phase_deg,
        linear_error`` (module docstring).
    """
    from pmsmlab.analysis.linear import closed_loop

    nan = [math.nan] * len(frequencies)
    out: dict[str, Any] = {
        "rho": math.nan,
        "stable": False,
        "bandwidth_hz": math.nan,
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
    out["bandwidth_hz"] = _bandwidth_hz(bd.A, bd.B_ref, bd.T_s)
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

    Returns
    -------
    bool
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
    from pmsmlab.analysis.metrics import tracking_metrics
    from pmsmlab.engine.result import SimulationResult
    from pmsmlab.engine.simulate import simulate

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


def _plant_models(
    plant: MotorParams, inverter: InverterParams, ops: dict[str, list[float]]
) -> dict[str, Any]:
    from pmsmlab.analysis.linear import linearize_plant, operating_point

    out: dict[str, Any] = {}
    for kind, (w_m, T_L) in ops.items():
        try:
            op = operating_point(plant, inverter, w_m, T_L)
            out[kind] = linearize_plant(plant, inverter, op)
        except ParameterError as exc:
            out[kind] = str(exc)
    return out
