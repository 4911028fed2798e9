"""The envelope study: the physical torque-speed envelope of a drive, the torque each
controller delivers on a dynamometer, and the controllers' dynamics across the plane
(docs/methods.md, "The envelope study").

Three tables:

``envelope``
    The physical envelope ``T_max(ω_m)`` at the study's speeds
    (:func:`pmsmlab.analysis.envelope.torque_envelope`: the largest torque within
    ``|i_dq| <= I_max`` and ``|v_dq| <= U_max``, R included, with its region and currents).
``measured``
    Per controller and speed (:func:`pmsmlab.analysis.envelope_points.measured_point`, by
    the one dynamometer measurement,
    :func:`pmsmlab.analysis.envelope_measure.measured_torque`): the shaft ramped to
    ``ω_m`` by a dynamometer and held, the speed reference above it, so that the speed loop
    asks for all the torque it can get; the steady shaft torque from the absorbed power
    at the end of the run, ``fraction`` its ratio to ``T_max(ω_m)`` and
    ``peak_current_A`` the largest ``|i_dq|`` of the whole run.
``dynamics``
    Per controller at ``p ω_base`` for each per-unit speed ``p`` of the settings (default
    0.5, 1, 1.5, 2; :func:`base_speed`) under half the envelope torque at that speed
    (:func:`dynamics_point`): the speed bandwidth (−3 dB of ``|δω_m/δω_ref|``) and its
    resonance peak (:func:`pmsmlab.analysis.bandwidth.speed_bandwidth`), the dynamic
    stiffness ``|δT_L/δω_m|`` at 2 and 20 Hz, all from the exact sampled-data
    linearization (:func:`pmsmlab.analysis.linear.linear_closed_loop`). A steady run at the
    point (free shaft, the reference and the load held) says whether the controller holds
    it: ``status`` is ``ok``, or names the limiter that acts in steady state or the speed it
    settles at instead (the linear figures then do not describe that drive). A seeded
    subset of the ``ok`` points (``check_points`` of them, drawn with ``seed``) is checked
    by simulated sinestream sweeps (:func:`pmsmlab.analysis.sweep.run_sweep`): the speed
    reference at the bandwidth's neighbourhood and the load at 2 and 20 Hz, the largest
    departure of the measured gain from the linear one in dB.

Every point runs on the sweeps' executors (processes, Dask, serial) and is cached by its
full settings (:func:`pmsmlab.analysis.executor.run_simulation_points`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from pmsmlab.analysis.envelope import Envelope, torque_envelope
from pmsmlab.analysis.envelope_measure import REFERENCE_MARGIN, T_RAMP, T_RUN, WINDOW
from pmsmlab.analysis.envelope_points import (
    DYNAMICS_COLUMNS,
    MEASURED_COLUMNS,
    STIFFNESS_HZ,
    dynamics_point,
    measured_point,
)
from pmsmlab.analysis.executor import run_simulation_points
from pmsmlab.analysis.study_budget import StudyBudget, workers_of
from pmsmlab.engine.budget import run_bytes
from pmsmlab.errors import ParameterError, PmsmlabError
from pmsmlab.params import InverterParams, SimulationParams
from pmsmlab.params.motor import Motor
from pmsmlab.params.simulation import default_integrator

__all__ = [
    "CONTROLLERS",
    "DYNAMICS_COLUMNS",
    "MEASURED_COLUMNS",
    "EnvelopeResult",
    "EnvelopeSettings",
    "base_speed",
    "check_speeds",
    "checked_subset",
    "default_speeds",
    "envelope_budget",
    "run_envelope",
    "study_points",
    "top_speed",
]

#: The default controllers: the paper's cascade, its MPC, the MPC with constraints.
CONTROLLERS = ("pi-1", "mpc-1", "mpc-1c")
#: Per-unit speeds (of :func:`base_speed`) of the dynamics table.
PER_UNIT = (0.5, 1.0, 1.5, 2.0)
#: Default number of speeds of the envelope and the measured table.
DEFAULT_SPEEDS = 12
#: Speeds beyond this multiple of the maximum speed (of the default table's top with an
#: MTPV region) are refused.
SPEED_LIMIT_FACTOR = 10.0
#: The default table's top speed as a fraction of a finite maximum speed (at the maximum the
#: envelope torque is zero and a fraction of it is not defined), else a multiple of the base.
TOP_OF_MAX, TOP_OF_BASE = 0.95, 3.0


@dataclass(frozen=True)
class EnvelopeSettings:
    """What the envelope study computes (module docstring).

    Attributes
    ----------
    controllers : tuple of str
        Registry names.
    speeds : tuple of float or None
        Mechanical speeds of the envelope and the measured table (rad/s); None: the default
        table (:func:`default_speeds`).
    per_unit : tuple of float
        Speeds of the dynamics table, per unit of :func:`base_speed`, > 0.
    t_end : float
        Length of every dynamometer and steady run (s), longer than the dynamometer's ramp
        over one minus its averaging window (:mod:`pmsmlab.analysis.envelope_measure`).
    check_points : int
        Dynamics points checked by simulated sweeps, >= 0.
    seed : int
        Seed of the checked subset.
    modulation, integrator : str
        Of every simulation (:class:`pmsmlab.params.SimulationParams`; the integrator's
        default is the engine's, the dynamometer's runs are RK4's in any case).
    """

    controllers: tuple[str, ...] = CONTROLLERS
    speeds: tuple[float, ...] | None = None
    per_unit: tuple[float, ...] = PER_UNIT
    t_end: float = T_RUN
    check_points: int = 2
    seed: int = 1
    modulation: str = "switched"
    integrator: str = field(default_factory=default_integrator)

    def __post_init__(self) -> None:
        if not self.controllers:
            raise ParameterError("--controllers", "give at least one controller")
        if not (isinstance(self.t_end, int | float) and math.isfinite(self.t_end)) or (
            self.t_end <= 0.0
        ):
            raise ParameterError(
                "--t-end", f"must be a positive number of seconds, got {self.t_end}"
            )
        shortest = T_RAMP / (1.0 - WINDOW)
        if self.t_end <= shortest:
            raise ParameterError(
                "--t-end",
                f"must leave the averaging window after the dynamometer's {T_RAMP:g} s ramp: "
                f"> {shortest:.4g} s, got {self.t_end:g} s",
            )
        if not self.per_unit or any(not (math.isfinite(p) and p > 0.0) for p in self.per_unit):
            raise ParameterError(
                "--per-unit", f"give positive finite per-unit speeds, got {self.per_unit}"
            )
        if isinstance(self.check_points, bool) or self.check_points < 0:
            raise ParameterError("--check-points", f"must be >= 0, got {self.check_points}")
        if self.speeds is not None:
            if not self.speeds:
                raise ParameterError("--speeds", "give at least one speed (rad/s)")
            for w in self.speeds:
                if not math.isfinite(w):
                    raise ParameterError("--speeds", f"must be finite, got {w}")
                if w < 0.0:
                    raise ParameterError("--speeds", f"must be >= 0 rad/s, got {w:g}")
        SimulationParams(modulation=self.modulation, integrator=self.integrator)


def base_speed(env: Envelope, motor: Motor) -> float:
    """The per-unit base of the dynamics table (rad/s): the corner speed, or, when the
    voltage limit already binds at standstill (``R I_max >= U_max``, corner 0), the speed
    at which the back-EMF alone reaches ``U_max``: ``U_max / (n_p ψ_f)``.

    Parameters
    ----------
    env : Envelope
        The envelope.
    motor : Motor
        Its motor.
    """
    if env.corner_speed_rad_s > 0.0:
        return env.corner_speed_rad_s
    return env.U_max / float(motor.k_e)


def top_speed(env: Envelope, motor: Motor) -> float:
    """The default table's top speed (rad/s): :data:`TOP_OF_MAX` of a finite maximum
    speed, else :data:`TOP_OF_BASE` times :func:`base_speed`.

    Parameters
    ----------
    env : Envelope
        The envelope.
    motor : Motor
        Its motor.
    """
    w_max = env.max_speed_rad_s
    return TOP_OF_MAX * w_max if math.isfinite(w_max) else TOP_OF_BASE * base_speed(env, motor)


def default_speeds(env: Envelope, motor: Motor) -> tuple[float, ...]:
    """:data:`DEFAULT_SPEEDS` evenly spaced speeds from 0 to :func:`top_speed` (rad/s).

    Parameters
    ----------
    env : Envelope
        The envelope.
    motor : Motor
        Its motor.
    """
    return tuple(float(w) for w in np.linspace(0.0, top_speed(env, motor), DEFAULT_SPEEDS))


def check_speeds(speeds: tuple[float, ...], env: Envelope, motor: Motor) -> None:
    """Refuse speeds beyond :data:`SPEED_LIMIT_FACTOR` times the maximum speed (times the
    default top speed with an MTPV region, whose maximum speed is infinite).

    Parameters
    ----------
    speeds : tuple of float
        The asked speeds (rad/s), already finite and >= 0.
    env : Envelope
        The envelope.
    motor : Motor
        Its motor.
    """
    w_max = env.max_speed_rad_s
    what = "the maximum speed" if math.isfinite(w_max) else "the default top speed (MTPV)"
    bound = w_max if math.isfinite(w_max) else top_speed(env, motor)
    for w in speeds:
        if w > SPEED_LIMIT_FACTOR * bound:
            raise ParameterError(
                "--speeds",
                f"{w:g} rad/s is beyond {SPEED_LIMIT_FACTOR:g} times {what} {bound:.4g} rad/s",
            )


@dataclass
class EnvelopeResult:
    """The study's three tables (rows as dicts) and its settings."""

    envelope: Envelope
    measured: list[dict[str, Any]]
    dynamics: list[dict[str, Any]]
    meta: dict[str, Any] = field(default_factory=dict)


def _base_point(name: str, options: dict, motor: Motor, inverter: InverterParams, s) -> dict:
    return {
        "controller": name,
        "options": options.get(name, {}),
        "motor": dataclasses.asdict(cast(Any, motor)),
        "inverter": dataclasses.asdict(inverter),
        "modulation": s.modulation,
        "integrator": s.integrator,
        "t_end": s.t_end,
    }


def study_points(
    settings: EnvelopeSettings,
    motor: Motor,
    inverter: InverterParams,
    options: dict[str, dict] | None = None,
) -> tuple[Envelope, list[dict], list[dict]]:
    """The envelope, the measured points and the dynamics points (without their checks).

    Parameters
    ----------
    settings : EnvelopeSettings
        The study.
    motor : Motor
        Either motor form.
    inverter : InverterParams
        Its inverter (``U_max = k_u V_dc/√3``).
    options : dict, optional
        Per controller name, its settings (:func:`pmsmlab.control.registry.make_controller`).

    Raises
    ------
    ParameterError
        Speeds beyond :func:`check_speeds`'s bound.
    """
    options = options or {}
    env0 = torque_envelope(motor, inverter, [0.0])
    speeds = settings.speeds or default_speeds(env0, motor)
    check_speeds(speeds, env0, motor)
    env = torque_envelope(motor, inverter, list(speeds))
    measured = [
        dict(
            _base_point(name, options, motor, inverter, settings),
            w_m=float(w),
            T_max=float(T) if math.isfinite(T) else math.nan,
        )
        for name in settings.controllers
        for w, T in zip(env.speed_rad_s, env.torque_max_nm, strict=True)
    ]
    w_base = base_speed(env0, motor)
    dyn_env = torque_envelope(motor, inverter, [p * w_base for p in settings.per_unit])
    dynamics = [
        dict(
            _base_point(name, options, motor, inverter, settings),
            per_unit=float(p),
            w_m=float(w),
            T_L=0.5 * float(T) if math.isfinite(T) else 0.0,
            T_max=float(T) if math.isfinite(T) else 0.0,
            region=region,
            check=False,
        )
        for name in settings.controllers
        for p, w, T, region in zip(
            settings.per_unit,
            dyn_env.speed_rad_s,
            dyn_env.torque_max_nm,
            dyn_env.region,
            strict=True,
        )
    ]
    return env, measured, dynamics


def checked_subset(rows: list[dict[str, Any]], count: int, seed: int) -> list[int]:
    """Indices of the dynamics rows checked by simulated sweeps: ``count`` of the ``ok``
    rows whose closed loop is strictly stable (a pole on the unit circle leaves a sweep no
    steady state to measure) drawn without replacement by NumPy's PCG64 from ``seed``, in
    increasing order.

    Parameters
    ----------
    rows : list of dict
        The dynamics rows.
    count : int
        How many (all of them if fewer are ok).
    seed : int
        The seed.
    """
    ok = [i for i, r in enumerate(rows) if r["status"] == "ok" and r["spectral_radius"] < 1.0]
    if count >= len(ok):
        return ok
    rng = np.random.default_rng(seed)
    return sorted(int(i) for i in rng.choice(ok, size=count, replace=False))


#: CPU time of one point (s): its set-up plus the periods of its run at the step's cost (PI,
#: MPC, constrained MPC); a dynamics point adds a linearization, a checked one two sweeps
#: (:data:`CHECK_SETUP_S` plus about :data:`CHECK_SIM_S` simulated seconds). Measured in
#: one process on the reference machine (benchmarks/bench_envelope.py prints the command's
#: wall time, which adds the start-up of the process and its workers and the figures).
POINT_SETUP_S, LINEAR_S, CHECK_SETUP_S, CHECK_SIM_S = 0.01, 0.07, 0.15, 7.0
PERIOD_CPU_S = {"pi": 2e-6, "mpc": 4e-6, "mpc-c": 1.4e-4}
#: Speeds of the dense envelope curve the figure draws.
CURVE_POINTS = 241
#: Memory this process holds per point (its row, bytes).
POINT_BYTES = 16_384


def _period_cpu(name: str) -> float:
    if name.startswith("pi"):
        return PERIOD_CPU_S["pi"]
    return PERIOD_CPU_S["mpc-c" if name.endswith("c") else "mpc"]


def envelope_budget(
    settings: EnvelopeSettings,
    inverter: InverterParams,
    n_speeds: int,
    executor: str = "process",
    workers: int | None = None,
) -> StudyBudget:
    """The study's time and memory before it starts (:mod:`pmsmlab.analysis.study_budget`).

    Parameters
    ----------
    settings : EnvelopeSettings
        The study.
    inverter : InverterParams
        Its rate sets the periods of a run.
    n_speeds : int
        Speeds of the measured table.
    executor, workers : str, int
        As for :func:`run_envelope`.
    """
    periods = round(settings.t_end / inverter.T_s)
    n_dyn = len(settings.per_unit)
    cpu = 0.0
    for name in settings.controllers:
        run = POINT_SETUP_S + periods * _period_cpu(name)
        cpu += n_speeds * run + n_dyn * (run + LINEAR_S)
    n_ctrl = len(settings.controllers)
    checks = min(settings.check_points, n_ctrl * n_dyn)
    per_check = CHECK_SETUP_S + CHECK_SIM_S / inverter.T_s * max(
        map(_period_cpu, settings.controllers)
    )
    cpu += checks * per_check
    points = n_ctrl * (n_speeds + n_dyn) + checks
    intervals = 7 if settings.modulation == "switched" else 1
    check_periods = round(CHECK_SIM_S / inverter.T_s) if checks else 0
    return StudyBudget(
        name="envelope",
        what=f"{n_ctrl} controllers x ({n_speeds} speeds + {n_dyn} dynamics points), "
        f"{checks} checked by sweeps",
        points=points,
        cpu_s_per_point=cpu / max(points, 1),
        parent_bytes_per_point=POINT_BYTES,
        worker_bytes=run_bytes(max(periods, check_periods), intervals),
        workers=workers_of(executor, workers),
        field="--speeds",
        remedy="give fewer --speeds or --controllers, a shorter --t-end or fewer --check-points",
    )


def _rows(outcomes: list, what: str) -> list[dict[str, Any]]:
    for o in outcomes:
        if not o.ok:
            raise PmsmlabError(
                f"envelope study {what} point {o.point['controller']} at "
                f"{o.point['w_m']:g} rad/s failed: {o.error}"
            )
    return [dict(o.result or {}) for o in outcomes]


def run_envelope(
    settings: EnvelopeSettings,
    motor: Motor,
    inverter: InverterParams,
    options: dict[str, dict] | None = None,
    *,
    executor: str = "process",
    workers: int | None = None,
    cache_dir: str | Path | None = None,
    progress: bool = True,
) -> EnvelopeResult:
    """Compute the study's three tables (module docstring).

    Parameters
    ----------
    settings : EnvelopeSettings
        The study.
    motor : Motor
        Either motor form.
    inverter : InverterParams
        Its inverter.
    options : dict, optional
        Per controller name, its settings.
    executor : str
        ``"process"``, ``"serial"``, ``"local"`` or a Dask address
        (:func:`pmsmlab.analysis.executor.run_points`).
    workers : int, optional
        Worker processes.
    cache_dir : path, optional
        The point cache (None: none).
    progress : bool
        The estimate line on stderr and a progress bar (on a terminal).

    Raises
    ------
    ParameterError
        Bad speeds, or the memory estimate exceeds the limit (before any work).
    PmsmlabError
        A point failed (its one-line error).
    """
    env, measured, dynamics = study_points(settings, motor, inverter, options)
    budget = envelope_budget(settings, inverter, env.speed_rad_s.size, executor, workers)
    budget.start(progress)
    run: dict[str, Any] = {
        "executor": executor,
        "workers": workers,
        "cache_dir": cache_dir,
        "progress": progress,
    }
    m_rows = _rows(run_simulation_points(measured_point, measured, desc="envelope", **run), "")
    d_rows = _rows(run_simulation_points(dynamics_point, dynamics, desc="dynamics", **run), "")
    chosen = checked_subset(d_rows, settings.check_points, settings.seed)
    if chosen:
        pts = [dict(dynamics[i], check=True) for i in chosen]
        checked = _rows(run_simulation_points(dynamics_point, pts, desc="checks", **run), "")
        for i, r in zip(chosen, checked, strict=True):
            d_rows[i] = r
    env0 = torque_envelope(motor, inverter, [0.0])
    top = max(float(np.max(env.speed_rad_s)), top_speed(env0, motor))
    curve = torque_envelope(motor, inverter, np.linspace(0.0, top, CURVE_POINTS))
    meta = {
        "settings": dataclasses.asdict(settings),
        "motor": dataclasses.asdict(cast(Any, motor)),
        "inverter": dataclasses.asdict(inverter),
        "speeds": [float(w) for w in env.speed_rad_s],
        "reference_margin": list(REFERENCE_MARGIN),
        "base_speed_rad_s": base_speed(env0, motor),
        "stiffness_hz": list(STIFFNESS_HZ),
        "checked_rows": chosen,
        "curve": {k: curve.columns()[k] for k in ("speed_rad_s", "torque_max_nm", "region")},
        "executor": executor,
        **env.summary(),
    }
    return EnvelopeResult(envelope=env, measured=m_rows, dynamics=d_rows, meta=meta)
