"""Sinestream frequency-response experiments, measured the way a test bench does.

One frequency at a time, a sinusoid is injected on top of an operating point — a load
torque ``T_L + A sin(2π f t')`` (dynamic stiffness, paper Figs. 6-8) or a speed reference
``ω̂ + A sin(2π f t')`` (reference sweep, Figs. 9-12), ``t'`` the time since the injection
started — and the sampled speed is analysed at ``f``.

Procedure, per controller:

1. **Operating point, once.** The drive starts at rest with the constant reference ``ω̂``
   and load ``T_L`` and runs for ``op_time`` (default: eight times the slowest closed-loop
   time constant of the linear model, between 1 s and 10 s); the final state of plant and
   controller is kept as a snapshot. Every frequency starts from that snapshot.
2. **Settling stretch.** ``max(settle_min_periods / f, t_tr)``, capped at ``settle_max``, where
   ``t_tr`` is the time the linear closed loop needs for the transient of switching the
   sinusoid on to fall below ``settle_tol`` (1e-3) of the steady-state speed amplitude: long
   enough for the slowest closed-loop pole *that the excitation actually excites*.
3. **Estimation window.** The following whole periods, at least ``window_periods`` (4) and
   ``window_min`` (0.1 s). The speed's component at ``f`` is taken by least squares on
   ``sin, cos, offset, trend`` (:func:`pmsmlab.analysis.estimate.fit_sinusoid`).

Per point: the response phasor (speed per unit excitation), and the quality figures a user
needs to trust it: the harmonic distortion of the speed in the window, which limiters
(voltage, i_q*, overmodulation) were active in the window, and the relative change of the
estimate between the two halves of the window. Frequencies at or above half the control
rate are refused: the sampled loop cannot excite or observe them.

Points run through :func:`pmsmlab.analysis.executor.run_points` (serial, processes, Dask)
and are cached on disk by their full settings.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pmsmlab import __version__
from pmsmlab.analysis.cache import PointCache, code_version
from pmsmlab.analysis.estimate import fit_sinusoid
from pmsmlab.analysis.executor import run_points
from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_OVERMODULATION, LIMIT_VOLTAGE
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.result import Snapshot
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, MechanicsParams, MotorParams, SimulationParams
from pmsmlab.params.validation import positive
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import state_from_floats, state_to_floats

if TYPE_CHECKING:
    from pmsmlab.analysis.linear import ClosedLoop

KINDS = ("stiffness", "bode")
#: Paper defaults per kind: operating speed (rad/s), load (N m), excitation amplitude.
DEFAULTS = {"stiffness": {"w_m": 10.0, "T_L": 20.0, "amplitude": 5.0},
            "bode": {"w_m": 5.0, "T_L": 20.0, "amplitude": 1.0}}
LIMITER_NAMES = ((LIMIT_VOLTAGE, "voltage"), (LIMIT_CURRENT, "i_q*"),
                 (LIMIT_OVERMODULATION, "overmodulation"))


def limiter_names(flags: int) -> str:
    """``"voltage+i_q*"``-style names of the limiter bits in ``flags`` ("" if none)."""
    return "+".join(name for bit, name in LIMITER_NAMES if flags & bit)


def log_frequencies(fmin: float = 2.0, fmax: float = 200.0, points: int = 30) -> list[float]:
    """``points`` log-spaced frequencies from ``fmin`` to ``fmax`` (Hz)."""
    fmin = positive("fmin", fmin)
    fmax = positive("fmax", fmax)
    if fmax < fmin:
        raise ParameterError("fmax", f"must be >= fmin = {fmin:g} Hz, got {fmax:g} Hz")
    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise ParameterError("points", f"must be a whole number >= 1, got {points!r}")
    if points == 1:
        return [fmin]
    return [float(f) for f in np.geomspace(fmin, fmax, points)]


@dataclass(frozen=True)
class SweepSettings:
    """How a sinestream sweep is run (defaults: the paper's experiment of ``kind``).

    Parameters
    ----------
    kind : str
        ``"stiffness"`` (sinusoidal load torque) or ``"bode"`` (sinusoidal speed reference).
    frequencies : tuple of float
        Excitation frequencies (Hz), each below half the control rate.
    amplitude : float
        Excitation amplitude: N m (stiffness) or rad/s (bode).
    w_m : float
        Operating speed ``ω̂`` (rad/s).
    T_L : float
        Constant load torque at the operating point (N m).
    modulation : str
        ``"switched"`` or ``"average"``.
    window_periods, window_min : int, float
        Estimation window: at least this many whole periods and this long (s).
    settle_min_periods, settle_tol, settle_max : int, float, float
        Settling stretch (module docstring).
    op_time : float or None
        Time to reach the operating point (s); None = derived from the slowest pole.
    """

    kind: str
    frequencies: tuple[float, ...] = field(default_factory=lambda: tuple(log_frequencies()))
    amplitude: float | None = None
    w_m: float | None = None
    T_L: float | None = None
    modulation: str = "switched"
    window_periods: int = 4
    window_min: float = 0.1
    settle_min_periods: int = 2
    settle_tol: float = 1e-3
    settle_max: float = 5.0
    op_time: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError("sweep.kind", f"must be one of {', '.join(KINDS)}, "
                                 f"got {self.kind!r}")
        for name in ("amplitude", "w_m", "T_L"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, DEFAULTS[self.kind][name])
        positive("sweep.amplitude", self.amplitude)
        for name in ("w_m", "T_L"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"sweep.{name}", f"must be a finite number, got {v!r}")
        SimulationParams(modulation=self.modulation)
        if not self.frequencies:
            raise ParameterError("sweep.frequencies", "give at least one frequency")
        object.__setattr__(self, "frequencies",
                           tuple(positive("sweep.frequency", f) for f in self.frequencies))
        positive("sweep.window_min", self.window_min)
        positive("sweep.settle_tol", self.settle_tol)
        positive("sweep.settle_max", self.settle_max)
        for name in ("window_periods", "settle_min_periods"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(f"sweep.{name}", f"must be a whole number >= 1, got {v!r}")
        if self.op_time is not None:
            positive("sweep.op_time", self.op_time)

    def check_nyquist(self, T_s: float) -> None:
        """Refuse frequencies at or above half the control rate ``1/(2 T_s)``."""
        f_n = 0.5 / T_s
        bad = [f for f in self.frequencies if f >= f_n]
        if bad:
            raise ParameterError(
                "sweep.frequency",
                f"{bad[0]:g} Hz is at or above half the control rate ({f_n:g} Hz): the loop "
                "samples at 1/T_s, so it can neither inject nor observe that frequency "
                "(it would alias to a lower one)")


@dataclass
class SweepPoint:
    """One measured point beside its linear prediction."""

    controller: str
    frequency_hz: float
    measured: complex  # speed phasor per unit excitation (rad/s per N m, or 1)
    predicted: complex
    thd: float
    settling: float
    limiters: str  # active in the estimation window, "" if none
    t_settle: float
    window_s: float
    error: str | None = None
    trace: dict | None = None
    trace_only: bool = False  # an extra point run for its time traces (--save-traces)
    measured_load: complex | None = None  # load-side speed phasor (two-mass shaft)
    predicted_load: complex | None = None


@dataclass
class SweepResult:
    """All points of a sweep, with its settings and the operating points reached."""

    settings: SweepSettings
    points: list[SweepPoint]
    operating: dict[str, dict[str, Any]]
    meta: dict[str, Any]


def _periods_to_time(T_s: float, t: float) -> float:
    return math.ceil(t / T_s - 1e-9) * T_s


def reach_operating_point(controller_name: str, motor: MotorParams, inverter: InverterParams,
                          sim: SimulationParams, settings: SweepSettings, op_time: float,
                          options: dict,
                          mechanics: MechanicsParams | None = None) -> tuple[Snapshot, dict]:
    """Run from rest to the operating point; returns the snapshot and a summary.

    Parameters
    ----------
    controller_name : str
        Registry name.
    motor, inverter, sim : parameter dataclasses
        The plant (motor side with a shaft) and the simulation settings.
    settings : SweepSettings
        Operating speed and load.
    op_time : float
        How long to run (s).
    options : dict
        Controller options.
    mechanics : MechanicsParams, optional
        The shaft; the controller is designed on its rigid equivalent.
    """
    ctrl = make_controller(controller_name, _design_motor(motor, mechanics), inverter,
                           **options)
    sc = Scenario(name="operating-point", t_end=_periods_to_time(inverter.T_s, op_time),
                  speed_ref=SpeedReference(w_0=settings.w_m),
                  load=LoadTorque.constant(settings.T_L))
    res = simulate(ctrl, sc, motor, inverter, sim, mechanics=mechanics)
    last = slice(-100, None)
    summary = {"t_s": float(sc.t_end), "w_m_rad_s": float(res.w_m[-1]),
               "i_d_A": float(res.i_d[-1]), "i_q_A": float(res.i_q[-1]),
               "v_d_V": float(res.v_d[-1]), "v_q_V": float(res.v_q[-1]),
               "speed_error_last_0.1s_rad_s": float(np.max(np.abs(res.w_m[last]
                                                                   - settings.w_m)))}
    return res.snapshot, summary


def _design_motor(motor, mechanics: MechanicsParams | None):
    """The motor the controllers are designed on: the rigid equivalent of the drive."""
    return motor if mechanics is None else mechanics.rigid_equivalent(motor)


def sinestream_point(run: Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]],
                     f: float, amplitude: float, t_settle: float, window_s: float,
                     T_s: float) -> dict[str, Any]:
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
    t_end = _periods_to_time(T_s, t_settle + window_s)
    t, y, flags = run(t_end)
    win = t >= t_end - window_s - 1e-12
    fit = fit_sinusoid(t[win], y[win], f)
    return {"re": fit.phasor.real / amplitude, "im": fit.phasor.imag / amplitude,
            "thd": fit.thd, "settling": fit.settling,
            "flags": int(np.bitwise_or.reduce(flags[win])),
            "flags_settle": int(np.bitwise_or.reduce(flags[~win])) if (~win).any() else 0}


def measure_point(point: dict[str, Any]) -> dict[str, Any]:
    """Simulate one sweep point of the drive from its snapshot (see the module docstring).

    Top-level so that it pickles by name for worker processes and Dask.
    """
    motor = MotorParams.from_mapping(point["motor"])
    inverter = InverterParams(**point["inverter"])
    mech = (MechanicsParams(**point["mechanics"]) if point.get("mechanics") is not None
            else None)
    sim = SimulationParams(modulation=point["modulation"])
    f, A = point["f"], point["amplitude"]
    snap = Snapshot(k=point["snapshot"]["k"], x=state_from_floats(point["snapshot"]["x"]),
                    controller_state=np.array(point["snapshot"]["controller_state"]))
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
        ctrl = make_controller(point["controller"], _design_motor(motor, mech), inverter,
                               **point["options"])
        res = simulate(ctrl, sc, motor, inverter, sim, start=snap, mechanics=mech)
        results.append(res)
        return res.t - t0, res.w_m, res.flags

    out = sinestream_point(run, f, A, point["t_settle"], point["window_s"], inverter.T_s)
    if results[0].w_L is not None:
        out["load_side"] = _load_side(results[0], f, A, point["window_s"], t0)
    if point.get("trace"):
        res = results[0]
        out["trace"] = {"time_s": (res.t - t0).tolist(), "speed_ref_rad_s": res.w_ref.tolist(),
                        "speed_rad_s": res.w_m.tolist(), "load_torque_Nm": res.T_L.tolist(),
                        "i_d_A": res.i_d.tolist(), "i_q_A": res.i_q.tolist(),
                        "v_d_V": res.v_d.tolist(), "v_q_V": res.v_q.tolist(),
                        "window_start_s": float(res.t[-1] - t0 + inverter.T_s
                                                - point["window_s"])}
    return out


def _load_side(res, f: float, A: float, window_s: float, t0: float) -> dict[str, float]:
    """The load-side speed phasor per unit excitation, fitted on the same window as the
    motor side (the last ``window_s`` of the run)."""
    t = res.t - t0
    win = t >= t[-1] + res.t[1] - res.t[0] - window_s - 1e-12
    fit = fit_sinusoid(t[win], res.w_L[win], f)
    return {"re": fit.phasor.real / A, "im": fit.phasor.imag / A, "thd": fit.thd}


def _predicted(cl: ClosedLoop, kind: str, f: float) -> complex:
    return cl.speed_per_load(f) if kind == "stiffness" else cl.speed_per_reference(f)


def run_sweep(settings: SweepSettings, controllers: list[str], motor: MotorParams | None = None,
              inverter: InverterParams | None = None, options: dict | None = None, *,
              executor: str = "process", workers: int | None = None,
              cache_dir: str | Path | None = None, progress: bool = True,
              trace_frequencies: tuple[float, ...] = (),
              mechanics: MechanicsParams | None = None) -> SweepResult:
    """Measure the sweep for every controller (see the module docstring).

    Parameters
    ----------
    settings : SweepSettings
        The experiment.
    controllers : list of str
        Registry names (``pi-1``, ...).
    options : dict, optional
        Controller settings passed to :func:`pmsmlab.control.registry.make_controller`.
    executor, workers : str, int
        See :func:`pmsmlab.analysis.executor.run_points`.
    cache_dir : path, optional
        Where finished points are cached (None: no cache).
    trace_frequencies : tuple of float
        Frequencies (Hz) at which the full time traces are kept as well.
    mechanics : MechanicsParams, optional
        The shaft; rigid when omitted. With two masses every point also carries the
        load-side speed response, measured and predicted (``measured_load``,
        ``predicted_load``); the controllers are designed on the rigid equivalent.
    """
    from pmsmlab.analysis.linear import linear_closed_loop

    motor = motor or MotorParams()
    inverter = inverter or InverterParams()
    options = {k: v for k, v in (options or {}).items() if v is not None}
    settings.check_nyquist(inverter.T_s)
    for f in trace_frequencies:
        dataclasses.replace(settings, frequencies=(f,)).check_nyquist(inverter.T_s)
    sim = SimulationParams(modulation=settings.modulation)
    T_s = inverter.T_s
    points: list[dict] = []
    index: list[tuple[str, float, bool]] = []
    loops: dict[str, ClosedLoop] = {}
    operating: dict[str, dict] = {}
    for name in controllers:
        ctrl = make_controller(name, _design_motor(motor, mechanics), inverter, **options)
        cl = linear_closed_loop(ctrl, motor, inverter, settings.w_m, settings.T_L, mechanics)
        loops[name] = cl
        z_max = float(np.max(np.abs(cl.poles())))
        if z_max >= 1.0:
            raise ParameterError(f"controller {ctrl.name}",
                                 f"its linear closed loop is unstable at {settings.w_m:g} "
                                 f"rad/s (pole |z| = {z_max:.4f})")
        tau = -T_s / math.log(z_max) if z_max > 0 else T_s
        op_time = settings.op_time or min(10.0, max(1.0, 8.0 * tau))
        snap, summary = reach_operating_point(name, motor, inverter, sim, settings, op_time,
                                              options, mechanics)
        summary.update(slowest_pole_tau_s=tau, display_name=ctrl.name)
        operating[name] = summary
        snap_d = {"k": snap.k, "x": state_to_floats(snap.x),
                  "controller_state": np.asarray(snap.controller_state).tolist()}
        base = {"kind": settings.kind, "controller": name, "options": options,
                "motor": dataclasses.asdict(motor), "inverter": dataclasses.asdict(inverter),
                "modulation": settings.modulation, "amplitude": settings.amplitude,
                "w_m": settings.w_m, "T_L": settings.T_L, "snapshot": snap_d,
                "version": __version__}
        if mechanics is not None:
            base["mechanics"] = dataclasses.asdict(mechanics)
        wanted = [(f, False) for f in settings.frequencies] + \
                 [(f, True) for f in trace_frequencies]
        for f, trace in wanted:
            n_tr = cl.transient_samples(f, tol=settings.settle_tol,
                                        load=settings.kind == "stiffness")
            t_settle = min(settings.settle_max,
                           max(settings.settle_min_periods / f, n_tr * T_s))
            n_win = math.ceil(max(settings.window_periods, settings.window_min * f) - 1e-9)
            points.append(dict(base, f=f, t_settle=_periods_to_time(T_s, t_settle),
                               window_s=n_win / f, trace=trace))
            index.append((name, f, trace))
    cache = PointCache(cache_dir, version=code_version()) if cache_dir else None
    outcomes = run_points(measure_point, points, executor=executor, workers=workers,
                          cache=cache, progress=progress, desc=settings.kind,
                          preload=("pmsmlab.analysis.warm",))
    result_points = []
    for (name, f, trace), pt, oc in zip(index, points, outcomes, strict=True):
        pred = _predicted(loops[name], settings.kind, f)
        disp = operating[name]["display_name"]
        if oc.result is None:
            sp = SweepPoint(disp, f, complex(math.nan, math.nan), pred, math.nan, math.nan,
                            "", pt["t_settle"], pt["window_s"], error=oc.error,
                            trace_only=trace)
        else:
            r = oc.result
            sp = SweepPoint(disp, f, complex(r["re"], r["im"]), pred, r["thd"], r["settling"],
                            limiter_names(r["flags"]), pt["t_settle"], pt["window_s"],
                            trace=r.get("trace"), trace_only=trace)
            if "load_side" in r:
                sp.measured_load = complex(r["load_side"]["re"], r["load_side"]["im"])
        if loops[name].two_mass:
            sp.predicted_load = loops[name].load_speed(f, settings.kind == "stiffness")
        result_points.append(sp)
    meta = {"pmsmlab_version": __version__, "settings": dataclasses.asdict(settings),
            "motor": dataclasses.asdict(motor), "inverter": dataclasses.asdict(inverter),
            "controller_options": options, "controllers": controllers,
            "executor": executor, "operating_points": operating,
            "cached_points": sum(1 for o in outcomes if o.cached),
            "failed_points": sum(1 for o in outcomes if o.error)}
    if mechanics is not None:
        meta["mechanics"] = dataclasses.asdict(mechanics)
    return SweepResult(settings=settings, points=result_points, operating=operating, meta=meta)
