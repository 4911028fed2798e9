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

Effects the linear prediction leaves out (:func:`prediction_leaves_out`): the inverter's
dead time and threshold drop (``sign(i)``, not smooth) and the sensors' quantization
(encoder, ADC) and noise; the encoder's M-method speed and the speed filter are linear and
in the prediction (:mod:`pmsmlab.analysis.sensor_linear`). They are simulated at every point;
the sweep names them in its metadata and on every point, and a point whose fit residual
exceeds ``NONLINEAR_THD`` of its fundamental while any of them is on carries a quality note
(the nonlinearity dominates there). The on-resistance and the delay are linear and in the
prediction.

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
from pmsmlab.analysis.executor import check_dask_scheduler, run_points
from pmsmlab.control.base import (
    LIMIT_CURRENT,
    LIMIT_OVERMODULATION,
    LIMIT_VOLTAGE,
    QP_FAILED,
    Controller,
)
from pmsmlab.control.registry import check_options, make_controller, options_for
from pmsmlab.engine.result import Snapshot
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SensorParams,
    SimulationParams,
)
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
                 (LIMIT_OVERMODULATION, "overmodulation"), (QP_FAILED, "qp-failed"))
#: Fit residual over fundamental (``thd``) above which an effect the prediction leaves out
#: is taken to dominate a point.
NONLINEAR_THD = 0.1


def prediction_leaves_out(inverter: InverterParams,
                          sensors: SensorParams | None = None) -> tuple[str, ...]:
    """The effects that are on and that the linear prediction does not model (module
    docstring), by name.

    Parameters
    ----------
    inverter : InverterParams
        Dead time ``dead_time`` and threshold drop ``V_0``.
    sensors : SensorParams, optional
        Encoder, speed filter, ADC, noise.
    """
    out = []
    if inverter.dead_time > 0.0:
        out.append(f"dead time {inverter.dead_time:g} s")
    if inverter.V_0 > 0.0:
        out.append(f"device drop {inverter.V_0:g} V")
    if sensors is not None:
        if sensors.N_lines:
            out.append(f"encoder quantization ({sensors.N_lines} lines)")
        if sensors.adc_bits:
            out.append(f"ADC {sensors.adc_bits} bits")
        if sensors.sigma_i:
            out.append(f"current noise {sensors.sigma_i:g} A")
    return tuple(out)


def limiter_names(flags: int) -> str:
    """``"voltage+i_q*"``-style names of the limiter bits in ``flags`` ("" if none).

    Parameters
    ----------
    flags : int
        OR of ``LIMIT_*`` bits.
    """
    return "+".join(name for bit, name in LIMITER_NAMES if flags & bit)


def log_frequencies(fmin: float = 2.0, fmax: float = 200.0, points: int = 30) -> list[float]:
    """``points`` log-spaced frequencies from ``fmin`` to ``fmax`` (Hz).

    Parameters
    ----------
    fmin : float
        Lowest frequency (Hz).
    fmax : float
        Highest frequency (Hz).
    points : int
        Number of frequencies.
    """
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
        if isinstance(self.frequencies, str) or not hasattr(self.frequencies, "__iter__"):
            raise ParameterError("sweep.frequencies", "must be a sequence of frequencies in "
                                 f"Hz, got {self.frequencies!r}")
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

    def operating_point(self) -> tuple[float, float]:
        """``(w_m, T_L)`` as resolved by ``__post_init__`` (rad/s, N m).

        Returns
        -------
        (float, float)
        """
        assert self.w_m is not None and self.T_L is not None  # set in __post_init__
        return float(self.w_m), float(self.T_L)

    def check_nyquist(self, T_s: float) -> None:
        """Refuse frequencies at or above half the control rate ``1/(2 T_s)``.

        Parameters
        ----------
        T_s : float
            Control period (s).
        """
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
    leaves_out: str = ""  # effects on that the prediction leaves out ("" if none)

    @property
    def quality(self) -> str:
        """"" or a note that an effect the prediction leaves out dominates the point (its
        fit residual over the fundamental above :data:`NONLINEAR_THD`)."""
        if self.leaves_out and self.thd > NONLINEAR_THD:
            return (f"nonlinear: residual {self.thd:.2g} of the fundamental with "
                    f"{self.leaves_out}")
        return ""


@dataclass
class SweepResult:
    """All points of a sweep, with its settings and the operating points reached."""

    settings: SweepSettings
    points: list[SweepPoint]
    operating: dict[str, dict[str, Any]]
    meta: dict[str, Any]


#: Memory per sweep point held by the parent (bytes): the point, its JSON copy sent to a
#: worker, its outcome. ``benchmarks/bench_memory.py`` measures about 1 kB for the first two
#: (tracemalloc, 1000 vs 5000 points of the paper's stiffness sweep); 8 kB leaves room for
#: the outcome, the result row and Python's allocator.
POINT_BYTES = 8192


def _window_s(settings: SweepSettings, f: float) -> float:
    """The estimation window at ``f`` (s): whole periods, at least the minimum window."""
    return math.ceil(max(settings.window_periods, settings.window_min * f) - 1e-9) / f


def check_sweep_memory(settings: SweepSettings, n_controllers: int, T_s: float,
                       workers: int | None = None, trace_frequencies: tuple = ()) -> None:
    """Refuse a sweep whose points would exceed the memory limit, before any work.

    Parameters
    ----------
    settings : SweepSettings
        The frequencies, windows and the settling cap.
    n_controllers : int
        Controllers swept.
    T_s : float
        Control period (s).
    workers : int, optional
        Points simulated at once (default: the cores).
    trace_frequencies : tuple of float
        Extra points whose time traces are kept (as Python lists: 8 signals).

    Raises
    ------
    ParameterError
        Naming the lowest frequency (the longest point) or the number of points, with the
        estimate.
    """
    import os

    from pmsmlab.engine.budget import check_memory, memory_limit
    from pmsmlab.engine.simulate import run_bytes

    n_int = 7 if settings.modulation == "switched" else 1
    freqs = [*settings.frequencies, *trace_frequencies]
    f_low = min(freqs)
    n = math.ceil((settings.settle_max + _window_s(settings, f_low)) / T_s)
    per_point = run_bytes(n, n_int) + (8 * 32 * n if f_low in trace_frequencies else 0)
    if per_point > memory_limit():
        check_memory(per_point, f"one point at {f_low:g} Hz (a {_window_s(settings, f_low):g} s "
                     f"window of {settings.window_periods} periods after up to "
                     f"{settings.settle_max:g} s of settling)", "raise --fmin",
                     field="sweep.frequency")
    n_points = n_controllers * len(freqs)
    at_once = min(workers or os.cpu_count() or 1, n_points)
    check_memory(n_points * POINT_BYTES + at_once * per_point,
                 f"a sweep of {n_points} points ({n_controllers} controllers x "
                 f"{len(freqs)} frequencies, {at_once} at once)",
                 "give fewer --points or controllers, or fewer --workers",
                 field="sweep.frequencies")


def _prepare_bar(total: int, enabled: bool, desc: str):
    """A tqdm bar on stderr for the preparation of a sweep (operating points, settling
    times), so that long work shows progress at once; None when not on a terminal."""
    import sys

    from tqdm import tqdm

    isatty = getattr(sys.stderr, "isatty", None)
    if not (enabled and callable(isatty) and isatty()):
        return None
    return tqdm(total=total, desc=desc, unit="pt", file=sys.stderr, dynamic_ncols=True,
                mininterval=0.25, leave=False)


def _periods_to_time(T_s: float, t: float) -> float:
    return math.ceil(t / T_s - 1e-9) * T_s


def reach_operating_point(controller_name: str, motor: MotorParams, inverter: InverterParams,
                          sim: SimulationParams, settings: SweepSettings, op_time: float,
                          options: dict, plant_motor: MotorParams | None = None,
                          scenario: Scenario | None = None,
                          mechanics: MechanicsParams | None = None,
                          sensors: SensorParams | None = None) -> tuple[Snapshot, dict]:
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
        (:func:`pmsmlab.engine.scenario_file.sweep_operating_point`); default: the
        constant ``w_m`` and ``T_L`` from rest.
    mechanics : MechanicsParams, optional
        The shaft; rigid when omitted (the controller is designed on the rigid
        equivalent).
    sensors : SensorParams, optional
        Sensors between plant and controller (ideal when omitted).
    """
    ctrl = make_controller(controller_name, _design_motor(motor, mechanics), inverter,
                           **options)
    w_op, T_op = settings.operating_point()
    if scenario is None:
        sc = Scenario(name="operating-point", t_end=_periods_to_time(inverter.T_s, op_time),
                      speed_ref=SpeedReference(w_0=w_op), load=LoadTorque.constant(T_op))
    else:
        sc = Scenario(name=f"{scenario.name}-operating-point",
                      t_end=_periods_to_time(inverter.T_s, scenario.t_end + op_time),
                      speed_ref=scenario.speed_ref, load=scenario.load)
    res = simulate(ctrl, sc, plant_motor or motor, inverter, sim, mechanics=mechanics,
                   sensors=sensors)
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

    Parameters
    ----------
    point : dict
        The JSON-able point: controller, settings, frequency, snapshot (module docstring).
    """
    motor = MotorParams.from_mapping(point["motor"])
    design = (MotorParams.from_mapping(point["design_motor"]) if "design_motor" in point
              else motor)
    inverter = InverterParams(**point["inverter"])
    mech = (MechanicsParams(**point["mechanics"]) if point.get("mechanics") is not None
            else None)
    sim = SimulationParams(modulation=point["modulation"])
    sensors = SensorParams(**point.get("sensors", {}))
    f, A = point["f"], point["amplitude"]
    s_state = point["snapshot"].get("sensor_state")
    snap = Snapshot(k=point["snapshot"]["k"], x=state_from_floats(point["snapshot"]["x"]),
                    controller_state=np.array(point["snapshot"]["controller_state"]),
                    sensor_state=None if s_state is None else np.array(s_state))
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
        ctrl = make_controller(point["controller"], _design_motor(design, mech), inverter,
                               **point["options"])
        res = simulate(ctrl, sc, motor, inverter, sim, start=snap, mechanics=mech,
                       sensors=sensors)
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


def _check_linear(ctrl: Controller) -> None:
    """A sweep sets its settling time from the controller's linear model: refuse one without."""
    if type(ctrl).linearize is Controller.linearize:
        raise ParameterError("controllers", f"{ctrl.name} cannot be swept: a sweep needs a "
                             "closed loop with a linear model (pi-1, pi-2, mpc-1, ...)")


def _check_sweep_args(settings: SweepSettings, controllers: list[str],
                      inverter: InverterParams, executor: str,
                      trace_frequencies: tuple[float, ...]) -> None:
    """Argument checks of :func:`run_sweep` that need no simulation (run first)."""
    if not isinstance(settings, SweepSettings):
        raise TypeError(f"settings must be a SweepSettings, got {type(settings).__name__}")
    if isinstance(controllers, str) or not all(isinstance(c, str) for c in controllers):
        raise TypeError(f"controllers must be a list of names such as ['pi-1'], got "
                        f"{controllers!r}")
    settings.check_nyquist(inverter.T_s)
    for f in trace_frequencies:
        dataclasses.replace(settings, frequencies=(f,)).check_nyquist(inverter.T_s)
    if executor not in ("process", "serial", "local"):
        check_dask_scheduler(executor)  # before the operating points, not after


def _load_side(res, f: float, A: float, window_s: float, t0: float) -> dict[str, float]:
    """The load-side speed phasor per unit excitation, fitted on the same window as the
    motor side (the last ``window_s`` of the run)."""
    t = res.t - t0
    win = t >= t[-1] + res.t[1] - res.t[0] - window_s - 1e-12
    fit = fit_sinusoid(t[win], res.w_L[win], f)
    return {"re": fit.phasor.real / A, "im": fit.phasor.imag / A, "thd": fit.thd}


def _predicted(cl: ClosedLoop, kind: str, f: float) -> complex:
    return cl.speed_per_load(f) if kind == "stiffness" else cl.speed_per_reference(f)


def _point_base(settings: SweepSettings, name: str, options: dict, motor: MotorParams,
                design_motor: MotorParams, inverter: InverterParams,
                mechanics: MechanicsParams | None, sensors: SensorParams | None,
                snap: Snapshot) -> dict[str, Any]:
    """What every point of one controller shares: its settings and the operating point's
    snapshot, as plain data (it pickles, and keys the cache); ``motor`` is the plant,
    ``design_motor`` the nominal model the controller is designed from."""
    snap_d = {"k": snap.k, "x": state_to_floats(snap.x),
              "controller_state": np.asarray(snap.controller_state).tolist()}
    if snap.sensor_state is not None:
        snap_d["sensor_state"] = snap.sensor_state.tolist()
    base = {"kind": settings.kind, "controller": name, "options": options,
            "motor": dataclasses.asdict(motor), "design_motor": dataclasses.asdict(design_motor),
            "inverter": dataclasses.asdict(inverter),
            "modulation": settings.modulation, "amplitude": settings.amplitude,
            "w_m": settings.w_m, "T_L": settings.T_L, "snapshot": snap_d,
            "version": __version__}
    if mechanics is not None:
        base["mechanics"] = dataclasses.asdict(mechanics)
    if sensors is not None and sensors.enabled:
        base["sensors"] = dataclasses.asdict(sensors)
    return base


def _sweep_point(cl: ClosedLoop, display_name: str, kind: str, f: float, trace: bool,
                 pt: dict[str, Any], oc: Any, leaves: str) -> SweepPoint:
    """One point of the result: the measured outcome ``oc`` of point ``pt`` beside the
    prediction of the closed loop ``cl`` (both sides with a two-mass shaft)."""
    pred = _predicted(cl, kind, f)
    if oc.result is None:
        sp = SweepPoint(display_name, f, complex(math.nan, math.nan), pred, math.nan,
                        math.nan, "", pt["t_settle"], pt["window_s"], error=oc.error,
                        trace_only=trace, leaves_out=leaves)
    else:
        r = oc.result
        sp = SweepPoint(display_name, f, complex(r["re"], r["im"]), pred, r["thd"],
                        r["settling"], limiter_names(r["flags"]), pt["t_settle"],
                        pt["window_s"], trace=r.get("trace"), trace_only=trace,
                        leaves_out=leaves)
        if "load_side" in r:
            sp.measured_load = complex(r["load_side"]["re"], r["load_side"]["im"])
    if cl.two_mass:
        sp.predicted_load = cl.load_speed(f, kind == "stiffness")
    return sp


def run_sweep(settings: SweepSettings, controllers: list[str], motor: MotorParams | None = None,
              inverter: InverterParams | None = None, options: dict | None = None, *,
              executor: str = "process", workers: int | None = None,
              cache_dir: str | Path | None = None, progress: bool = True,
              trace_frequencies: tuple[float, ...] = (),
              plant_motor: MotorParams | None = None,
              scenario: Scenario | None = None,
              mechanics: MechanicsParams | None = None,
              sensors: SensorParams | None = None) -> SweepResult:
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
    motor : MotorParams, optional
        Default: Table I.
    inverter : InverterParams, optional
        Default: the paper's inverter.
    progress : bool
        Show a progress bar on stderr (only on a terminal).
    plant_motor : MotorParams, optional
        The motor simulated and used as the plant of the linear prediction; ``motor`` is
        then only the nominal model the controllers are designed from (default: the same).
    scenario : Scenario, optional
        The operating point as a scenario: run from rest, its final reference and load
        held (:func:`pmsmlab.engine.scenario_file.sweep_operating_point`); replaces
        ``settings.w_m`` and ``settings.T_L``.
    mechanics : MechanicsParams, optional
        The shaft; rigid when omitted. With two masses every point also carries the
        load-side speed response, measured and predicted (``measured_load``,
        ``predicted_load``); the controllers are designed on the rigid equivalent.
    sensors : SensorParams, optional
        Sensors between plant and controllers (ideal when omitted). The measured response
        is the true speed (the bench's reference sensor); the linear prediction leaves the
        sensors out (module docstring).
    """
    from pmsmlab.analysis.linear import linear_closed_loop
    from pmsmlab.control.reference import point_reference
    from pmsmlab.engine.scenario_file import sweep_operating_point

    motor = motor or MotorParams()
    plant = plant_motor or motor
    inverter = inverter or InverterParams()
    options = {k: v for k, v in (options or {}).items() if v is not None}
    if scenario is not None:
        w_op, T_op = sweep_operating_point(scenario)
        settings = dataclasses.replace(settings, w_m=w_op, T_L=T_op)
    _check_sweep_args(settings, controllers, inverter, executor, trace_frequencies)
    sim = SimulationParams(modulation=settings.modulation)
    T_s = inverter.T_s
    points: list[dict] = []
    index: list[tuple[str, float, bool]] = []
    loops: dict[str, ClosedLoop] = {}
    operating: dict[str, dict] = {}
    check_options(controllers, options)
    check_sweep_memory(settings, len(controllers), T_s, workers, tuple(trace_frequencies))
    bar = _prepare_bar(len(controllers) * (len(settings.frequencies) + len(trace_frequencies)),
                       progress, f"{settings.kind}: preparing")
    for name in controllers:
        opts = options_for(name, options)
        ctrl = make_controller(name, _design_motor(motor, mechanics), inverter, **opts)
        _check_linear(ctrl)
        cl = linear_closed_loop(ctrl, plant, inverter, *settings.operating_point(), mechanics,
                                sensors)
        loops[name] = cl
        z_max = float(np.max(np.abs(cl.poles())))
        if z_max >= 1.0:
            raise ParameterError(f"controller {ctrl.name}",
                                 f"its linear closed loop is unstable at {settings.w_m:g} "
                                 f"rad/s (pole |z| = {z_max:.4f})")
        tau = -T_s / math.log(z_max) if z_max > 0 else T_s
        op_time = settings.op_time or min(10.0, max(1.0, 8.0 * tau))
        if bar is not None:
            bar.set_description(f"{settings.kind}: operating point of {name}")
        ref, source = point_reference(name, executor)
        snap, summary = reach_operating_point(ref, motor, inverter, sim, settings, op_time,
                                              opts, plant, scenario, mechanics, sensors)
        summary.update(slowest_pole_tau_s=tau, display_name=ctrl.name, reference=ref,
                       source_sha256=source, **ctrl.settings_record())
        operating[name] = summary
        base = _point_base(settings, ref, opts, plant, motor, inverter, mechanics, sensors,
                           snap)
        if source is not None:
            base["controller_source_sha256"] = source
        wanted = [(f, False) for f in settings.frequencies] + \
                 [(f, True) for f in trace_frequencies]
        if bar is not None:
            bar.set_description(f"{settings.kind}: settling times of {name}")
        for f, trace in wanted:
            n_tr = cl.transient_samples(f, tol=settings.settle_tol,
                                        load=settings.kind == "stiffness")
            t_settle = min(settings.settle_max,
                           max(settings.settle_min_periods / f, n_tr * T_s))
            points.append(dict(base, f=f, t_settle=_periods_to_time(T_s, t_settle),
                               window_s=_window_s(settings, f), trace=trace))
            index.append((name, f, trace))
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    cache = PointCache(cache_dir, version=code_version()) if cache_dir else None
    outcomes = run_points(measure_point, points, executor=executor, workers=workers,
                          cache=cache, progress=progress, desc=settings.kind,
                          preload=("pmsmlab.analysis.warm",))
    result_points = []
    leaves = ", ".join(prediction_leaves_out(inverter, sensors))
    for (name, f, trace), pt, oc in zip(index, points, outcomes, strict=True):
        result_points.append(_sweep_point(loops[name], operating[name]["display_name"],
                                          settings.kind, f, trace, pt, oc, leaves))
    meta = {"pmsmlab_version": __version__, "settings": dataclasses.asdict(settings),
            **({"sensors": dataclasses.asdict(sensors)} if sensors and sensors.enabled
               else {}),
            **({"prediction_leaves_out": leaves.split(", ")} if leaves else {}),
            "motor": dataclasses.asdict(plant), "design_motor": dataclasses.asdict(motor),
            "inverter": dataclasses.asdict(inverter),
            "scenario": None if scenario is None else scenario.describe(),
            "controller_options": options, "controllers": controllers,
            "executor": executor, "operating_points": operating,
            "cached_points": sum(1 for o in outcomes if o.cached),
            "failed_points": sum(1 for o in outcomes if o.error)}
    if mechanics is not None:
        meta["mechanics"] = dataclasses.asdict(mechanics)
    return SweepResult(settings=settings, points=result_points, operating=operating, meta=meta)
