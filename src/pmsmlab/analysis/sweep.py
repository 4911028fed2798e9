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
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from pmsmlab import __version__
from pmsmlab.analysis.dask_backend import check_dask_scheduler
from pmsmlab.analysis.executor import run_simulation_points
from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.sweep_point import (
    design_motor,
    measure_point,
    observer_data,
    periods_to_time,
    reach_operating_point,
)
from pmsmlab.analysis.sweep_settings import (
    SweepPoint,
    SweepResult,
    SweepSettings,
    check_sweep_memory,
    limiter_names,
    prediction_leaves_out,
    window_s,
)
from pmsmlab.control.base import Controller
from pmsmlab.control.registry import check_options, make_controller, options_for, point_reference
from pmsmlab.engine.observer_stage import state_data
from pmsmlab.engine.result import Snapshot
from pmsmlab.engine.scenario import Scenario
from pmsmlab.engine.scenario_refs import sweep_operating_point
from pmsmlab.errors import ParameterError
from pmsmlab.observers.config import with_model
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SensorParams,
    SimulationParams,
)
from pmsmlab.plant.state import state_to_floats

if TYPE_CHECKING:
    from pmsmlab.analysis.linear import ClosedLoop


def _prepare_bar(total: int, enabled: bool, desc: str):
    """A tqdm bar on stderr for the preparation of a sweep (operating points, settling
    times), so that long work shows progress at once; None when not on a terminal."""

    isatty = getattr(sys.stderr, "isatty", None)
    if not (enabled and callable(isatty) and isatty()):
        return None
    return tqdm(
        total=total,
        desc=desc,
        unit="pt",
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=0.25,
        leave=False,
    )


def check_linear(ctrl: Controller) -> None:
    """Refuse a controller without a linear model: a sweep (and every study) sets its
    settling time and its prediction from it.

    Parameters
    ----------
    ctrl : Controller
        The controller.

    Raises
    ------
    ParameterError
        Naming ``controllers``.
    """
    if type(ctrl).linearize is Controller.linearize:
        raise ParameterError(
            "controllers",
            f"{ctrl.name} cannot be swept: a sweep needs a "
            "closed loop with a linear model (pi-1, pi-2, mpc-1, ...)",
        )


def _check_sweep_args(
    settings: SweepSettings,
    controllers: list[str],
    inverter: InverterParams,
    executor: str,
    trace_frequencies: tuple[float, ...],
    observer: Any = None,
) -> None:
    """Argument checks of :func:`run_sweep` that need no simulation (run first)."""
    if observer is not None and observer.start != "none":
        raise ParameterError(
            "observer.start",
            "a sweep continues from a snapshot at its operating point: no start-up",
        )
    if not isinstance(settings, SweepSettings):
        raise TypeError(f"settings must be a SweepSettings, got {type(settings).__name__}")
    if isinstance(controllers, str) or not all(isinstance(c, str) for c in controllers):
        raise TypeError(
            f"controllers must be a list of names such as ['pi-1'], got {controllers!r}"
        )
    settings.check_nyquist(inverter.T_s)
    for f in trace_frequencies:
        dataclasses.replace(settings, frequencies=(f,)).check_nyquist(inverter.T_s)
    if executor not in ("process", "serial", "local"):
        check_dask_scheduler(executor)  # before the operating points, not after


def _predicted(cl: ClosedLoop, kind: str, f: float) -> complex:
    return cl.speed_per_load(f) if kind == "stiffness" else cl.speed_per_reference(f)


def _point_base(
    settings: SweepSettings,
    name: str,
    options: dict,
    motor: MotorParams,
    design_motor: MotorParams,
    inverter: InverterParams,
    mechanics: MechanicsParams | None,
    sensors: SensorParams | None,
    snap: Snapshot,
) -> dict[str, Any]:
    """What every point of one controller shares: its settings and the operating point's
    snapshot, as plain data (it pickles, and keys the cache); ``motor`` is the plant,
    ``design_motor`` the nominal model the controller is designed from."""
    snap_d = {
        "k": snap.k,
        "x": state_to_floats(snap.x),
        "controller_state": np.asarray(snap.controller_state).tolist(),
    }
    if snap.sensor_state is not None:
        snap_d["sensor_state"] = snap.sensor_state.tolist()
    base = {
        "kind": settings.kind,
        "controller": name,
        "options": options,
        "motor": dataclasses.asdict(motor),
        "design_motor": dataclasses.asdict(design_motor),
        "inverter": dataclasses.asdict(inverter),
        "modulation": settings.modulation,
        "integrator": settings.integrator,
        "amplitude": settings.amplitude,
        "w_m": settings.w_m,
        "T_L": settings.T_L,
        "snapshot": snap_d,
        "version": __version__,
    }
    if mechanics is not None:
        base["mechanics"] = dataclasses.asdict(mechanics)
    if sensors is not None and sensors.enabled:
        base["sensors"] = dataclasses.asdict(sensors)
    return base


def _sweep_point(
    cl: ClosedLoop,
    display_name: str,
    kind: str,
    f: float,
    trace: bool,
    pt: dict[str, Any],
    oc: Any,
    leaves: str,
) -> SweepPoint:
    """One point of the result: the measured outcome ``oc`` of point ``pt`` beside the
    prediction of the closed loop ``cl`` (both sides with a two-mass shaft)."""
    pred = _predicted(cl, kind, f)
    if oc.result is None:
        sp = SweepPoint(
            display_name,
            f,
            complex(math.nan, math.nan),
            pred,
            math.nan,
            math.nan,
            "",
            pt["t_settle"],
            pt["window_s"],
            error=oc.error,
            trace_only=trace,
            leaves_out=leaves,
        )
    else:
        r = oc.result
        sp = SweepPoint(
            display_name,
            f,
            complex(r["re"], r["im"]),
            pred,
            r["thd"],
            r["settling"],
            limiter_names(r["flags"]),
            pt["t_settle"],
            pt["window_s"],
            trace=r.get("trace"),
            trace_only=trace,
            leaves_out=leaves,
        )
        if "load_side" in r:
            sp.measured_load = complex(r["load_side"]["re"], r["load_side"]["im"])
    if cl.two_mass:
        sp.predicted_load = cl.load_speed(f, kind == "stiffness")
    return sp


def run_sweep(
    settings: SweepSettings,
    controllers: list[str],
    motor: MotorParams | None = None,
    inverter: InverterParams | None = None,
    options: dict | None = None,
    *,
    executor: str = "process",
    workers: int | None = None,
    cache_dir: str | Path | None = None,
    progress: bool = True,
    trace_frequencies: tuple[float, ...] = (),
    plant_motor: MotorParams | None = None,
    scenario: Scenario | None = None,
    mechanics: MechanicsParams | None = None,
    sensors: SensorParams | None = None,
    observer: Any = None,
) -> SweepResult:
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
        held (:func:`pmsmlab.engine.scenario_refs.sweep_operating_point`); replaces
        ``settings.w_m`` and ``settings.T_L``.
    mechanics : MechanicsParams, optional
        The shaft; rigid when omitted. With two masses every point also carries the
        load-side speed response, measured and predicted (``measured_load``,
        ``predicted_load``); the controllers are designed on the rigid equivalent.
    sensors : SensorParams, optional
        Sensors between plant and controllers (ideal when omitted). The measured response
        is the true speed (the bench's reference sensor); the linear prediction leaves the
        sensors out (module docstring).
    observer : ObserverConfig, optional
        An observer between the sensors and the controllers, in the simulations and, with
        its linearized error dynamics, in the prediction
        (:mod:`pmsmlab.analysis.observer_linear`).

    Examples
    --------
    MPC-1's dynamic stiffness at 20 Hz, measured on the averaged inverter and predicted by
    the linear model of the same sampled loop:

    >>> from pmsmlab.analysis.sweep_settings import SweepSettings
    >>> settings = SweepSettings(kind="stiffness", frequencies=(20.0,), modulation="average")
    >>> result = run_sweep(settings, ["mpc-1"], executor="serial", progress=False)
    >>> point = result.points[0]
    >>> point.controller, point.frequency_hz
    ('MPC-1', 20.0)
    >>> round(abs(point.measured / point.predicted), 3)
    1.0
    """
    motor = motor or MotorParams()
    plant = plant_motor or motor
    inverter = inverter or InverterParams()
    options = {k: v for k, v in (options or {}).items() if v is not None}
    if scenario is not None:
        w_op, T_op = sweep_operating_point(scenario)
        settings = dataclasses.replace(settings, w_m=w_op, T_L=T_op)
    _check_sweep_args(settings, controllers, inverter, executor, trace_frequencies, observer)
    sim = SimulationParams(modulation=settings.modulation, integrator=settings.integrator)
    T_s = inverter.T_s
    points: list[dict] = []
    index: list[tuple[str, float, bool]] = []
    loops: dict[str, ClosedLoop] = {}
    operating: dict[str, dict] = {}
    check_options(controllers, options)
    check_sweep_memory(settings, len(controllers), inverter, workers, tuple(trace_frequencies))
    bar = _prepare_bar(
        len(controllers) * (len(settings.frequencies) + len(trace_frequencies)),
        progress,
        f"{settings.kind}: preparing",
    )
    for name in controllers:
        opts = options_for(name, options)
        ctrl = make_controller(name, design_motor(motor, mechanics), inverter, **opts)
        check_linear(ctrl)
        cl = linear_closed_loop(
            ctrl,
            plant,
            inverter,
            *settings.operating_point(),
            mechanics,
            sensors,
            observer=with_model(observer, design_motor(motor, mechanics)),
        )
        loops[name] = cl
        z_max = float(np.max(np.abs(cl.poles())))
        if z_max >= 1.0:
            raise ParameterError(
                f"controller {ctrl.name}",
                f"its linear closed loop is unstable at {settings.w_m:g} "
                f"rad/s (pole |z| = {z_max:.4f})",
            )
        tau = -T_s / math.log(z_max) if z_max > 0 else T_s
        op_time = settings.op_time or min(10.0, max(1.0, 8.0 * tau))
        if bar is not None:
            bar.set_description(f"{settings.kind}: operating point of {name}")
        ref, source = point_reference(name, executor)
        snap, summary = reach_operating_point(
            ref,
            motor,
            inverter,
            sim,
            settings,
            op_time,
            opts,
            plant,
            scenario,
            mechanics,
            sensors,
            observer,
        )
        summary.update(
            slowest_pole_tau_s=tau,
            display_name=ctrl.name,
            reference=ref,
            source_sha256=source,
            **ctrl.settings_record(),
        )
        operating[name] = summary
        base = _point_base(settings, ref, opts, plant, motor, inverter, mechanics, sensors, snap)
        if observer is not None:
            base["observer"] = observer_data(observer)
            base["snapshot"]["observer_state"] = state_data(snap.observer_state)
        if source is not None:
            base["controller_source_sha256"] = source
        wanted = [(f, False) for f in settings.frequencies] + [(f, True) for f in trace_frequencies]
        if bar is not None:
            bar.set_description(f"{settings.kind}: settling times of {name}")
        for f, trace in wanted:
            n_tr = cl.transient_samples(
                f, tol=settings.settle_tol, load=settings.kind == "stiffness"
            )
            t_settle = min(settings.settle_max, max(settings.settle_min_periods / f, n_tr * T_s))
            points.append(
                dict(
                    base,
                    f=f,
                    t_settle=periods_to_time(T_s, t_settle),
                    window_s=window_s(settings, f),
                    trace=trace,
                )
            )
            index.append((name, f, trace))
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    outcomes = run_simulation_points(
        measure_point,
        points,
        cache_dir=cache_dir,
        executor=executor,
        workers=workers,
        progress=progress,
        desc=settings.kind,
    )
    result_points = []
    leaves = ", ".join(prediction_leaves_out(inverter, sensors))
    for (name, f, trace), pt, oc in zip(index, points, outcomes, strict=True):
        result_points.append(
            _sweep_point(
                loops[name],
                operating[name]["display_name"],
                settings.kind,
                f,
                trace,
                pt,
                oc,
                leaves,
            )
        )
    meta = {
        "pmsmlab_version": __version__,
        "settings": dataclasses.asdict(settings),
        **({"sensors": dataclasses.asdict(sensors)} if sensors and sensors.enabled else {}),
        **({"prediction_leaves_out": leaves.split(", ")} if leaves else {}),
        "motor": dataclasses.asdict(plant),
        "design_motor": dataclasses.asdict(motor),
        "inverter": dataclasses.asdict(inverter),
        "scenario": None if scenario is None else scenario.describe(),
        **({"observer": observer_data(observer)} if observer is not None else {}),
        "controller_options": options,
        "controllers": controllers,
        "executor": executor,
        "operating_points": operating,
        "cached_points": sum(1 for o in outcomes if o.cached),
        "failed_points": sum(1 for o in outcomes if o.error),
    }
    if mechanics is not None:
        meta["mechanics"] = dataclasses.asdict(mechanics)
    return SweepResult(settings=settings, points=result_points, operating=operating, meta=meta)
