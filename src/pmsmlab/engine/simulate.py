"""A run: the discrete-time control loop around the continuous plant, and its result.

Per control period k (``t_k = k T_s``), in the engine's one loop
(:func:`pmsmlab.engine.loop.run_periods`):

1. sample ``i_d, i_q, ω_m, θ_e`` at ``t_k`` (centre of the zero vector: no ripple), through
   the sensors when any is set (:mod:`pmsmlab.plant.sensors`: encoder, speed filter,
   current ADC and noise; the controller then sees the measured values, the result keeps
   both);
2. the controller's step computes ``v_d, v_q``;
3. the modulator turns them into αβ at the angle advanced to the middle of the application
   period, and (switched mode) into the seven SVM intervals;
4. the plant is integrated across each interval between switching instants.

:func:`simulate` checks the arguments and the memory, builds the run's arrays, chooses the
compiled or the interpreted form of the loop, runs it in chunks (a progress bar, Ctrl-C)
and makes the result.
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any

import numpy as np
from tqdm import tqdm

from pmsmlab import __version__
from pmsmlab.control.base import STEP_FAILED, CompiledStep, Controller
from pmsmlab.engine.budget import check_run_memory
from pmsmlab.engine.collect import collect
from pmsmlab.engine.loop import (
    ENGINE_ENV,
    ENGINES,
    compiled_loop,
    interpreted_loop,
    no_sensors,
    python_step,
    record_step,
)
from pmsmlab.engine.observer_stage import annotate, for_run
from pmsmlab.engine.plan import run_plan
from pmsmlab.engine.result import SimulationResult, Snapshot
from pmsmlab.engine.scenario import Scenario
from pmsmlab.errors import ParameterError, RunInterrupted, SimulationDiverged
from pmsmlab.packed import copy_record
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    Motor,
    MotorParams,
    SalientMotorParams,
    SensorParams,
    SimulationParams,
)
from pmsmlab.plant import kernel
from pmsmlab.plant import sensors as sensor_models
from pmsmlab.plant.dynamometer import shaft_torque
from pmsmlab.plant.paths import kernel_for, path_of, specialized
from pmsmlab.plant.state import STATE_DTYPE, as_state, initial_state

__all__ = ["initial_state", "simulate"]


def simulate(
    controller: Controller,
    scenario: Scenario,
    motor: Motor | None = None,
    inverter: InverterParams | None = None,
    sim: SimulationParams | None = None,
    start: Snapshot | None = None,
    x0: np.ndarray | None = None,
    mechanics: MechanicsParams | None = None,
    sensors: SensorParams | None = None,
    progress: bool | None = None,
    engine: str = "auto",
    observer: Any = None,
) -> SimulationResult:
    """Run ``scenario`` with ``controller`` in the loop.

    Parameters
    ----------
    controller : Controller
        Any implementation of :class:`pmsmlab.control.base.Controller`.
    scenario : Scenario
        Duration, speed reference and load.
    motor, inverter, sim : optional
        Parameters; the paper's defaults when omitted.
    start : Snapshot, optional
        Continue from a snapshot (plant, pending voltage and controller state); the
        scenario's time axis then starts at the snapshot's time.
    x0 : numpy.ndarray, optional
        Initial plant state (see :func:`initial_state`); default at rest.
    mechanics : MechanicsParams, optional
        The shaft; rigid (the paper) when omitted.
    sensors : SensorParams, optional
        Encoder, speed filter, current ADC and noise; ideal sensors when omitted (the
        controller then sees the plant's samples exactly, as in the paper).
    progress : bool, optional
        Progress bar on stderr; by default shown for runs of at least
        :data:`PROGRESS_PERIODS` periods when stderr is a terminal.
    engine : {"auto", "compiled", "python"}
        The form of the loop (:mod:`pmsmlab.engine.loop`): ``"auto"`` (default) compiles it
        with the controller's step when the controller has a compiled step and the load is
        not a Python callable, else runs it through the interpreter (also when the
        environment variable ``PMSMLAB_ENGINE`` is ``python``, as the CLI's
        ``--python-loop`` sets it); ``"python"`` always runs it through the interpreter,
        calling :meth:`~pmsmlab.control.base.Controller.step` (the same numbers: a built-in
        controller's ``step`` is its compiled step); ``"compiled"`` refuses a run that cannot
        be compiled.
    observer : ObserverConfig, optional
        An observer between the sensors and the controller
        (:mod:`pmsmlab.engine.observer_stage`): the controller then sees the estimated
        angle and speed, and the result holds the estimates.

    Returns
    -------
    SimulationResult
        With ``status == "ok"``.

    Raises
    ------
    SimulationDiverged
        On NaN or a current above ``sim.i_trip``; its ``result`` holds the run up to then.
    RunInterrupted
        On Ctrl-C; its ``result`` holds the periods completed.
    ParameterError
        The run's arrays would exceed the memory limit (:mod:`pmsmlab.engine.budget`), or
        ``x0`` is not a plant state.
    TypeError
        An argument of the wrong type.

    Examples
    --------
    >>> from pmsmlab.control.registry import make_controller
    >>> from pmsmlab.engine.scenario import tracking
    >>> result = simulate(make_controller("mpc-1"), tracking(t_end=0.5))  # 500 periods of 1 ms
    >>> result.status, result.w_m.shape, round(float(result.w_m[-1]), 3)  # w_m in rad/s
    ('ok', (500,), 10.0)
    """
    motor, inverter, sim, mechanics, sensors = _check_args(
        controller, scenario, motor, inverter, sim, start, mechanics, sensors
    )
    if engine not in ENGINES:
        raise ParameterError("engine", f"must be one of {', '.join(ENGINES)}, got {engine!r}")
    T_s = inverter.T_s
    k0 = 0
    n = check_run_memory(controller, scenario, inverter, sim, sensors)
    if start is not None:
        k0 = start.k
        x = as_state(start.x)
        controller.set_state(start.controller_state)
    else:
        x = initial_state() if x0 is None else as_state(x0)
        if x0 is None and scenario.dynamometer is not None:  # at rest: the profile's speed
            x[0]["w_m"] = x[0]["w_L"] = float(scenario.dynamometer.speed(0.0))
        controller.reset()
    plan = run_plan(motor, inverter, sim, mechanics, sensors, scenario, n, k0, controller.preview)
    t, w_ref, steps, n_int = plan.t, plan.w_ref, plan.steps, plan.n_int
    fine, log = _logs(n, n_int)
    p: Any = (plan.record,) if plan.packed is None else plan.packed  # the kernel's record
    flags = np.zeros(n, dtype=np.int64)
    measured = s_state = None
    if sensors.enabled:
        rec = sensor_models.make_record(
            motor.n_p,
            T_s,
            sensors.N_lines,
            sensors.tau_w,
            sensors.adc_bits,
            sensors.I_range,
            sensors.sigma_i,
            inverter.n_delay,
        )
        s_state = (
            start.sensor_state.astype(float).copy()
            if start is not None and start.sensor_state is not None
            else sensor_models.initial_state(rec, float(x[0]["theta_e"]), float(x[0]["w_m"]))
        )
        measured = np.empty((n, 6))  # i_d i_q w_m theta_e (measured) | v_d v_q (command)
        sens: tuple = (
            True,
            rec,
            s_state,
            sensor_models.noise(sensors.sigma_i, sensors.seed, k0, n),
            measured,
        )
    else:
        sens = no_sensors()
    stage = for_run(observer, controller, motor, inverter, x, n, start)
    loop, c, s, compiled = _loop(
        controller, engine, scenario, x, p, steps, fine, log, sens, stage, path_of(plan.record)
    )
    stage = stage.with_controller_state(s if compiled else None)
    run = _chunks(
        loop,
        controller,
        compiled,
        (k0, x, p, steps, fine, log, flags, w_ref, c, s, *sens, stage.ob),
    )

    def result_of(m: int) -> SimulationResult:  # the first m periods of the run
        return annotate(
            _make_result(
                log[:m],
                flags[:m],
                fine[: m * n_int],
                t[:m],
                w_ref[:m],
                scenario,
                plan,
                controller,
                x,
                k0 + m,
                mechanics is not None and mechanics.two_mass,
                None if measured is None else measured[:m],
                s_state,
            ),
            stage,
            m,
        )

    try:
        k, status = _run_in_chunks(run, n, progress)
    except _InterruptedError as stop:
        m = stop.done
        result = result_of(m)
        result.status = f"interrupted at t = {(k0 + m) * T_s:.6g} s"
        raise RunInterrupted(result.status, result) from None
    diverged = status > kernel.OVERMODULATION
    m = k + 1 if diverged else n
    if status & kernel.BAD_COMMAND and n_int != 13:  # the period stopped before its rows
        fine[k * n_int : m * n_int] = 0.0
    result = result_of(m)
    if diverged:
        t_trip = (k0 + m) * T_s
        if status & kernel.BAD_COMMAND and flags[k] & STEP_FAILED:
            reason = getattr(controller, "step_failure", "its step failed")
            msg = (
                f"simulation stopped at t = {(k0 + k) * T_s:.6g} s: controller "
                f"{controller.name} could not compute a command: {reason}"
            )
        elif status & kernel.BAD_COMMAND:
            bad = [n_ for n_ in ("v_d", "v_q") if not math.isfinite(log[k][n_])]
            msg = (
                f"simulation stopped at t = {(k0 + k) * T_s:.6g} s: controller "
                f"{controller.name} returned a non-finite {', '.join(bad)}"
            )
        elif status & kernel.NOT_FINITE:
            bad = [
                name
                for name in ("i_d", "i_q", "w_m", "theta_e", "w_L", "theta_sh")
                if not math.isfinite(x[0][name])
            ]
            msg = f"simulation diverged at t = {t_trip:.6g} s: {', '.join(bad)} not finite"
        else:
            i_mag = math.hypot(x[0]["i_d"], x[0]["i_q"])
            msg = (
                f"current trip at t = {t_trip:.6g} s: |i_dq| = "
                f"{i_mag:.4g} A exceeds i_trip = {sim.i_trip:g} A"
            )
        result.status = msg
        raise SimulationDiverged(msg, result)
    return result


def _logs(n: int, n_int: int) -> tuple[np.ndarray, np.ndarray]:
    """The run's phase-current rows (``n n_int`` of ``[t, i_a, i_b, i_c]``) and sample log
    (``n`` state records).

    A period logs its sample record first and then all its phase-current rows (7 switched,
    1 average), except a period whose command is not finite, whose rows ``simulate``
    zeroes after the run: every row a result reads is written by the run, so both start
    uninitialized. With dead time or
    drops (13 rows a period, those not used dropped from the result) the rows start NaN.
    """
    if n_int == 13:
        fine = np.full((n * n_int, 4), np.nan)
    else:
        fine = _uninitialized((n * n_int, 4), np.float64)
    return fine, _uninitialized((n,), STATE_DTYPE)


#: Allocates the logs (a test fills them with NaN to check that every row read is written).
_uninitialized = np.empty


class _InterruptedError(Exception):
    """Ctrl-C inside a loop, with the number of periods completed."""

    def __init__(self, done: int) -> None:
        super().__init__(done)
        self.done = done


def _loop(controller, engine, scenario, x, p, steps, fine, log, sens, stage, path):
    """The loop for this run and what it passes to the step: ``(loop, c, s, compiled)``
    (``compiled`` the :class:`CompiledStep` run, or None): the compiled loop with the
    controller's compiled step where there is one (and the load is not a Python callable),
    else the interpreted one calling ``controller.step``; either with the kernel of the
    plant's ``path`` (:mod:`pmsmlab.plant.paths`)."""
    compiled = controller.compiled_step()
    callable_load = scenario.load.func is not None
    interpreted = engine == "python" or (
        engine == "auto" and os.environ.get(ENGINE_ENV) == "python"
    )
    if compiled is not None and not callable_load and not interpreted:
        hooks = (None,) if stage.config is None else (stage,)
        loop = compiled_loop(compiled.step, *hooks, path=path, sensed=sens[0])
        return loop, compiled.c, compiled.s, compiled
    if engine == "compiled":
        why = (
            "a callable load runs interpreted"
            if callable_load
            else f"controller {controller.name} has no compiled step"
        )
        raise ParameterError(
            "engine", f"no compiled loop for this run: {why}; use engine='auto' or 'python'"
        )
    if callable_load:
        ik = kernel.interpreted(scenario.load.func)
        fns = {
            "period_step": ik.period_step,
            "exact_switched_step": ik.exact_switched_step,
            "exact_switched": ik.exact_switched,
        }
    else:
        plant = kernel_for(path)
        fns = {
            "period_step": specialized(x, p, steps, fine, log, plant.period_step),
            "exact_switched_step": specialized(x, p, steps, fine, log, plant.exact_switched_step),
            "exact_switched": lambda p: bool(kernel.exact_switched(p)),
        }
    sensed, rec, s_state, noise, measured = sens
    if sensed:
        fns["sample"], fns["command"] = sensor_models.compiled(rec, s_state, x, noise, measured)
    # a record controller's own step from Python; any other controller's Python step
    function = getattr(controller, "compiled_function", None)
    own = compiled is not None and function is not None and compiled.step is function()
    step = record_step if own else python_step
    return interpreted_loop(step, x, fns, stage), controller, None, None


def _chunks(loop, controller, compiled: CompiledStep | None, args: tuple):
    """``run(k_from, k_to) -> (k, status)``: the loop over one chunk of periods; a compiled
    step's last flags go to ``controller.flags`` and its ``finish`` is called; Ctrl-C raises
    :class:`_InterruptedError` with the periods completed."""
    k0, *rest = args
    done: Any = np.zeros(2, dtype=np.int64) if compiled else [0, 0]

    def run(k_from: int, k_to: int) -> tuple[int, int]:
        done[0] = k_from
        try:
            k, status = loop(k_from, k_to, k0, *rest, done)
            # calls inside the try: a Ctrl-C that came during the compiled call (seen when
            # it returns, at the next call) is caught here, with ``done`` complete
            k, status = int(k), int(status)
            if compiled:
                controller.flags = int(done[1])
        except KeyboardInterrupt:
            if compiled:
                controller.flags = int(done[1]) if done[0] > k_from else 0
            raise _InterruptedError(int(done[0])) from None
        finally:
            if compiled and compiled.finish is not None:
                compiled.finish()
        return k, status

    return run


def _run_in_chunks(run, n: int, progress: bool | None) -> tuple[int, int]:
    """``run`` over ``n`` periods in chunks of :data:`_CHUNK` (a progress bar on long runs);
    returns the last period run and its status (a stop status ends it early)."""
    bar = _progress(n, progress)
    k, status = 0, 0
    try:
        for k_from in range(0, n, _CHUNK):
            k, status = run(k_from, min(n, k_from + _CHUNK))
            if status > kernel.OVERMODULATION:
                break
            if bar is not None:
                bar.update(min(n, k_from + _CHUNK) - k_from)
    finally:
        if bar is not None:
            bar.close()
    return k, status


def _make_result(
    log,
    flags,
    fine,
    t,
    w_ref,
    scenario,
    plan,
    controller,
    x,
    k_end,
    two_mass,
    measured=None,
    sensor_state=None,
) -> SimulationResult:
    """The result of the first ``m`` periods (the arrays' length): its own copy of every
    signal (the phase currents as views of the run's own ``fine``), and its settings."""
    settings = {
        "pmsmlab_version": __version__,
        "motor": plan.settings_of("motor"),
        "inverter": plan.settings_of("inverter"),
        "simulation": plan.settings_of("simulation"),
        **({"sensors": plan.settings_of("sensors")} if "sensors" in plan.settings else {}),
        "scenario": scenario.describe(),
        "controller": controller.describe(),
        "t_start": float(t[0]) if t.size else 0.0,
    }
    if "mechanics" in plan.settings:
        settings["mechanics"] = plan.settings_of("mechanics")
    sig = collect(log, fine, two_mass)
    w_m, w_L = sig.w_m, sig.w_L
    # with sensors the command in the controller's (measured) frame
    v_d, v_q = (
        (sig.v_d, sig.v_q) if measured is None else (measured[:, 4].copy(), measured[:, 5].copy())
    )
    # the phase-current log's columns as views (no copy) where every row was written;
    # with dead time the unused rows (NaN) are dropped, a copy
    keep = slice(None) if not sig.nan_time else ~np.isnan(fine[:, 0])
    return SimulationResult(
        t=t.copy(),
        w_ref=w_ref.copy(),
        w_m=w_m,
        i_d=sig.i_d,
        i_q=sig.i_q,
        v_d=v_d,
        v_q=v_q,
        T_L=scenario.load(t, w_m if w_L is None else w_L),
        theta_e=sig.theta_e,
        flags=flags.copy(),
        energy=sig.energy,
        t_fine=fine[keep, 0],
        i_abc=fine[keep, 1:4],
        snapshot=Snapshot(
            k=k_end,
            x=copy_record(x),
            controller_state=controller.get_state(),
            sensor_state=None if sensor_state is None else sensor_state.copy(),
        ),
        settings=settings,
        w_L=w_L,
        measured=None if measured is None else measured[:, :4].copy(),
        T_sh=_shaft_torque(sig, t, plan.record, scenario.dynamometer),
    )


def _shaft_torque(sig, t, record, dyno):
    """The torque the dynamometer holds at the samples (N m), None without one."""
    if dyno is None:
        return None
    return shaft_torque(sig.i_d, sig.i_q, sig.w_m, t, record.motor, record.mech, dyno)


#: Periods between progress updates (a few ms of simulation; the bar shows on long runs only).
_CHUNK = 4096
#: Runs of at least this many periods show a progress bar on a terminal (about a second).
PROGRESS_PERIODS = 200_000


def _progress(n: int, progress: bool | None):
    """A tqdm bar on stderr for a long run on a terminal (None: no bar)."""
    isatty = getattr(sys.stderr, "isatty", None)
    if progress is False or n < PROGRESS_PERIODS or not (callable(isatty) and isatty()):
        return None

    return tqdm(
        total=n,
        desc="simulate",
        unit="period",
        unit_scale=True,
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=0.5,
    )


def _check_args(controller, scenario, motor, inverter, sim, start, mechanics, sensors):
    """Type checks of :func:`simulate` (a wrong type is named, not an AttributeError); the
    parameters with their defaults filled in."""
    if not isinstance(controller, Controller):
        hint = (
            f" (build one: make_controller({controller!r}))" if isinstance(controller, str) else ""
        )
        raise TypeError(f"controller must be a Controller{hint}, got {type(controller).__name__}")
    if not isinstance(scenario, Scenario):
        hint = f" (get one: get_scenario({scenario!r}))" if isinstance(scenario, str) else ""
        raise TypeError(f"scenario must be a Scenario{hint}, got {type(scenario).__name__}")
    if motor is not None and not isinstance(motor, MotorParams | SalientMotorParams):
        raise TypeError(
            f"motor must be a MotorParams or SalientMotorParams (e.g. "
            f"MotorParams(**fields)), got {type(motor).__name__}"
        )
    out = [motor or MotorParams()]
    for arg, value, cls in (
        ("inverter", inverter, InverterParams),
        ("sim", sim, SimulationParams),
        ("mechanics", mechanics, MechanicsParams),
        ("sensors", sensors, SensorParams),
    ):
        if value is not None and not isinstance(value, cls):
            raise TypeError(
                f"{arg} must be a {cls.__name__} (e.g. {cls.__name__}(**fields)), "
                f"got {type(value).__name__}"
            )
        out.append(value if value is not None or arg == "mechanics" else cls())
    if start is not None and not isinstance(start, Snapshot):
        raise TypeError(f"start must be a Snapshot, got {type(start).__name__}")
    return tuple(out)
