"""The observer protocol: every observer with every controller, scored by one set of runs
(docs/model.md, "Observers: the protocol").

For each observer and controller (the controller sees only the observer's estimate):

- **speeds** ``ProtocolSettings.speeds`` (p.u. of the rated speed) at the loads
  ``ProtocolSettings.loads`` (p.u. of the rated torque): angle error RMS and peak
  (electrical degrees), speed-estimate error, stable or not (``steady`` points of
  :mod:`pmsmlab.analysis.observer_points`);
- **parameter errors**, each alone, at ``error_speeds`` and rated torque: the observer's
  model with ``R`` ±30 %, ``ψ_f`` ±20 %, ``L_d`` and ``L_q`` ±20 % (the plant and the
  controller exact), the inverter's dead time on (uncompensated), current noise on;
- **convergence** from ``theta_error_0`` (90°) at ``converge_speed``, no load;
- **the lowest stable speed at rated torque**: the reference ramped from ``ramp_from`` to
  zero in 200 equal steps over ``ramp_time`` (``ramp`` points), with exact parameters and
  with the dead time on (:data:`RAMP_ERRORS`).

An observer that cannot run on the motor (the injection on a motor without saliency) gives
rows with ``usable`` false and its reason as ``status``: reported, never a number.
One executor point per run (:func:`pmsmlab.analysis.executor.run_simulation_points`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pmsmlab import __version__
from pmsmlab.analysis.executor import run_simulation_points
from pmsmlab.analysis.observer_points import motor_data, protocol_point
from pmsmlab.analysis.observer_response import response_rows
from pmsmlab.analysis.study_budget import StudyBudget, workers_of
from pmsmlab.errors import ParameterError
from pmsmlab.observers.config import KINDS
from pmsmlab.params import InverterParams

#: The parameter errors, each alone: name -> the observer model's error.
ERRORS: dict[str, dict[str, Any]] = {
    "R+30%": {"param": "R", "factor": 1.3},
    "R-30%": {"param": "R", "factor": 0.7},
    "psi_f+20%": {"param": "psi_f", "factor": 1.2},
    "psi_f-20%": {"param": "psi_f", "factor": 0.8},
    "L_d+20%": {"param": "L_d", "factor": 1.2},
    "L_d-20%": {"param": "L_d", "factor": 0.8},
    "L_q+20%": {"param": "L_q", "factor": 1.2},
    "L_q-20%": {"param": "L_q", "factor": 0.8},
    "dead time": {"dead_time": 2e-6},
    "noise": {"sigma_i": 0.02},
}
#: The ramps to zero speed at rated torque: exact parameters, and with the inverter's dead
#: time (uncompensated), which sets a real drive's lowest speed.
RAMP_ERRORS = ("none", "dead time")
#: CPU time of one point (a 0.6 s switched run at 1 kHz with its scoring, warm), measured
#: by benchmarks/bench_observers.py (s).
POINT_CPU_S = 0.08
#: Memory this process holds per point (the point, its outcome, its row), bytes.
POINT_BYTES = 4000


@dataclass(frozen=True)
class ProtocolSettings:
    """The protocol (module docstring).

    Parameters
    ----------
    observers : tuple of str
        Observer kinds (:data:`pmsmlab.observers.config.KINDS`).
    controllers : tuple of str
        Registry names.
    speeds : tuple of float
        Reference speeds (p.u. of the rated speed).
    loads : tuple of float
        Load torques (p.u. of the rated torque).
    error_speeds : tuple of float
        Speeds (p.u.) of the parameter-error points (rated torque).
    converge_speed : float
        Speed (p.u.) of the convergence point.
    theta_error_0 : float
        Initial angle error of the convergence point (electrical degrees).
    ramp_from : float
        Start (p.u.) of the ramp to zero at rated torque.
    t_end, t_load, window : float
        Length of a run, time of its load step, the scored window at its end (s).
    ramp_time : float
        Length of the ramp (s).
    modulation, integrator : str
        Of every run.
    response : bool
        Also the response table at ``converge_speed`` and half the rated torque, each
        controller sensored and with each observer
        (:mod:`pmsmlab.analysis.observer_response`).
    """

    observers: tuple[str, ...] = ("ortega", "reduced-order", "injection")
    controllers: tuple[str, ...] = ("pi-1", "mpc-1c")
    speeds: tuple[float, ...] = (0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 1.5, 2.0)
    loads: tuple[float, ...] = (0.0, 0.5, 1.0)
    error_speeds: tuple[float, ...] = (0.1, 0.5)
    converge_speed: float = 0.5
    theta_error_0: float = 90.0
    ramp_from: float = 0.3
    t_end: float = 0.6
    t_load: float = 0.1
    window: float = 0.3
    ramp_time: float = 3.0
    modulation: str = "switched"
    integrator: str = "exact"
    response: bool = True

    def __post_init__(self) -> None:
        for name in ("observers", "controllers", "speeds", "loads", "error_speeds"):
            value = tuple(getattr(self, name))
            if not value and name in ("observers", "controllers"):
                raise ParameterError(f"protocol.{name}", "must name at least one")
            object.__setattr__(self, name, value)
        for kind in self.observers:
            if kind not in KINDS or kind == "encoder":
                known = ", ".join(k for k in KINDS if k != "encoder")
                raise ParameterError("--observers", f"unknown observer {kind!r} (known: {known})")
        for name in ("t_end", "window", "ramp_time"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"protocol.{name}", f"must be > 0, got {getattr(self, name)}")
        if not 0 <= self.t_load < self.t_end - self.window:
            raise ParameterError(
                "protocol.t_load", "must fall before the scored window (t_end - window)"
            )

    def pairs(self) -> int:
        """Observer-controller pairs."""
        return len(self.observers) * len(self.controllers)

    def points_per_pair(self) -> int:
        """Runs per observer and controller."""
        n = len(self.speeds) * len(self.loads) + len(self.error_speeds) * len(ERRORS)
        return n + 1 + len(RAMP_ERRORS)


@dataclass
class ProtocolResult:
    """The protocol's rows (one per run, with its settings and figures), the lowest stable
    speeds (one per pair) and what ran."""

    settings: ProtocolSettings
    rows: list[dict[str, Any]]
    lowest: list[dict[str, Any]]
    meta: dict[str, Any]
    response: list[dict[str, Any]] = dataclasses.field(default_factory=list)


def ratings(motor: Any, inverter: InverterParams) -> tuple[float, float]:
    """The rated speed (rad/s) and torque (N m) of the p.u. scales: the motor's ratings,
    else the speed where the magnet's back-EMF reaches the voltage limit and the nominal
    load.

    Parameters
    ----------
    motor : Motor
        The motor.
    inverter : InverterParams
        Gives the voltage limit.
    """
    w = motor.w_rated or inverter.U_max / motor.k_e
    T = motor.T_rated or motor.T_L_nom
    return float(w), float(T)


def protocol_budget(
    settings: ProtocolSettings, executor: str = "process", workers: int | None = None
) -> StudyBudget:
    """The protocol's time and memory before it starts.

    Parameters
    ----------
    settings : ProtocolSettings
        The protocol.
    executor, workers : str, int
        As for :func:`run_protocol`.
    """
    n = settings.pairs() * settings.points_per_pair()
    if settings.response:  # per pair and the sensored loops: 2 stiffness points, 1 tracking
        n += 3 * (settings.pairs() + len(settings.controllers))
    ramp_share = (
        len(RAMP_ERRORS) * (settings.ramp_time / settings.t_end - 1) / settings.points_per_pair()
    )
    return StudyBudget(
        name="observers",
        what=f"{len(settings.observers)} observers x {len(settings.controllers)} controllers "
        f"x {settings.points_per_pair()} runs",
        points=n,
        cpu_s_per_point=POINT_CPU_S * (1.0 + ramp_share),
        parent_bytes_per_point=POINT_BYTES,
        worker_bytes=0.0,
        workers=workers_of(executor, workers),
        field="--observers",
        remedy="give fewer observers, controllers or --speeds",
    )


def points(settings: ProtocolSettings, motor: Any, inverter: InverterParams) -> list[dict]:
    """The protocol's executor points, in the order of its rows.

    Parameters
    ----------
    settings : ProtocolSettings
        The protocol.
    motor : Motor
        The motor (plant, controller design and observer model).
    inverter : InverterParams
        The inverter (its dead time off: the dead-time points add it).
    """
    w_r, T_r = ratings(motor, inverter)
    base = {
        "motor": motor_data(motor),
        "inverter": dataclasses.asdict(dataclasses.replace(inverter, dead_time=0.0)),
        "modulation": settings.modulation,
        "integrator": settings.integrator,
        "t_load": settings.t_load,
        "window": settings.window,
        "w_rated": w_r,
        "theta_error_0": 0.0,
        "version": __version__,
    }
    none = {"name": "none"}
    out = []
    for obs in settings.observers:
        for ctrl in settings.controllers:
            pair = dict(base, observer=obs, controller=ctrl, t_end=settings.t_end)
            for s in settings.speeds:
                for ld in settings.loads:
                    out.append(
                        dict(pair, mode="steady", s=s, l=ld, w=s * w_r, T=ld * T_r, error=none)
                    )
            for s in settings.error_speeds:
                for name, e in ERRORS.items():
                    err = dict(e, name=name)
                    out.append(dict(pair, mode="steady", s=s, l=1.0, w=s * w_r, T=T_r, error=err))
            out.append(
                dict(
                    pair,
                    mode="converge",
                    s=settings.converge_speed,
                    l=0.0,
                    w=settings.converge_speed * w_r,
                    T=0.0,
                    error=none,
                    theta_error_0=math.radians(settings.theta_error_0),
                )
            )
            ramp = dict(pair, t_end=settings.ramp_time, mode="ramp", s=settings.ramp_from)
            for name in RAMP_ERRORS:
                err = dict(ERRORS.get(name, {}), name=name)
                out.append(dict(ramp, l=1.0, w=settings.ramp_from * w_r, T=T_r, error=err))
    return out


#: The columns of observers.csv.
COLUMNS = (
    "observer",
    "controller",
    "mode",
    "speed_pu",
    "load_pu",
    "parameter_error",
    "angle_error_rms_deg",
    "angle_error_peak_deg",
    "speed_error_rms_rad_s",
    "speed_mean_pu",
    "stable",
    "convergence_s",
    "lowest_stable_speed_pu",
    "status",
)


def run_protocol(
    settings: ProtocolSettings,
    motor: Any,
    inverter: InverterParams | None = None,
    *,
    executor: str = "process",
    workers: int | None = None,
    cache_dir: str | Path | None = None,
    progress: bool = True,
) -> ProtocolResult:
    """Run the protocol: its budget checked and told, every point, the rows.

    Parameters
    ----------
    settings : ProtocolSettings
        The protocol.
    motor : Motor
        The motor.
    inverter : InverterParams, optional
        The paper's by default.
    executor, workers : str, int
        See :func:`pmsmlab.analysis.executor.run_points`.
    cache_dir : path, optional
        Point cache (None: none).
    progress : bool
        The estimate line and the progress bar on stderr (the bar only on a terminal).
    """
    protocol_budget(settings, executor, workers).start(progress)
    inverter = inverter or InverterParams()
    pts = points(settings, motor, inverter)
    outcomes = run_simulation_points(
        protocol_point,
        pts,
        cache_dir=cache_dir,
        executor=executor,
        workers=workers,
        progress=progress,
        desc="observers",
    )
    w_r, _ = ratings(motor, inverter)
    rows, lowest, failed = [], [], []
    for p, oc in zip(pts, outcomes, strict=True):
        r = oc.result
        if r is None:
            failed.append(
                {"observer": p["observer"], "controller": p["controller"], "error": oc.error}
            )
            r = {"status": f"failed: {oc.error}", "stable": False}
        row = {
            "observer": p["observer"],
            "controller": p["controller"],
            "mode": p["mode"],
            "speed_pu": p["s"],
            "load_pu": p["l"],
            "parameter_error": p["error"]["name"],
            "angle_error_rms_deg": r.get("angle_rms_deg", math.nan),
            "angle_error_peak_deg": r.get("angle_peak_deg", math.nan),
            "speed_error_rms_rad_s": r.get("speed_err_rms", math.nan),
            "speed_mean_pu": r.get("w_mean", math.nan) / w_r,
            "stable": bool(r.get("stable", False)),
            "convergence_s": r.get("t_converge", math.nan),
            "lowest_stable_speed_pu": r.get("w_lowest", math.nan) / w_r,
            "status": r.get("status", "ok"),
        }
        rows.append(row)
        if p["mode"] == "ramp":
            lowest.append(row)
    response = []
    if settings.response:
        response = response_rows(
            motor,
            inverter,
            settings.controllers,
            settings.observers,
            settings.converge_speed * w_r,
            0.5 * ratings(motor, inverter)[1],
            modulation=settings.modulation,
            integrator=settings.integrator,
            executor=executor,
            workers=workers,
            cache_dir=cache_dir,
            progress=progress,
        )
    meta = {
        "pmsmlab_version": __version__,
        "motor": motor_data(motor),
        "inverter": dataclasses.asdict(inverter),
        "rated_speed_rad_s": w_r,
        "rated_torque_Nm": ratings(motor, inverter)[1],
        "executor": executor,
        "failed_points": failed,
        "cached_points": sum(1 for o in outcomes if o.cached),
        "errors": ERRORS,
    }
    return ProtocolResult(settings, rows, lowest, meta, response)
