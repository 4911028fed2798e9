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
compiled or the interpreted form of the loop, runs it in chunks (a progress bar, Ctrl-C:
:mod:`pmsmlab.engine.chunks`) and makes the result (:mod:`pmsmlab.engine.run_result`).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from pmsmlab.control.base import Controller
from pmsmlab.engine.budget import check_run_memory
from pmsmlab.engine.chunks import ChunkInterruptedError, chunk_runner, run_in_chunks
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
from pmsmlab.engine.run_result import make_result, run_logs, stop_message
from pmsmlab.engine.scenario import Scenario
from pmsmlab.errors import ParameterError, RunInterrupted, SimulationDiverged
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
from pmsmlab.plant.paths import kernel_for, path_of, specialized
from pmsmlab.plant.state import as_state, initial_state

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
    fine, log = run_logs(n, n_int)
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
    run = chunk_runner(
        loop,
        controller,
        compiled,
        (k0, x, p, steps, fine, log, flags, w_ref, c, s, *sens, stage.ob),
    )

    def result_of(m: int) -> SimulationResult:  # the first m periods of the run
        return annotate(
            make_result(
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
        k, status = run_in_chunks(run, n, progress)
    except ChunkInterruptedError as stop:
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
        msg = stop_message(status, k, k0, T_s, controller, log, flags, x, sim.i_trip)
        result.status = msg
        raise SimulationDiverged(msg, result)
    return result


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
        fns = {"period_step": ik.period_step}
    else:
        plant = kernel_for(path)
        fns = {"period_step": specialized(x, p, steps, fine, log, plant.period_step)}
    sensed, rec, s_state, noise, measured = sens
    if sensed:
        fns["sample"], fns["command"] = sensor_models.compiled(rec, s_state, x, noise, measured)
    # a record controller's own step from Python; any other controller's Python step
    function = getattr(controller, "compiled_function", None)
    own = compiled is not None and function is not None and compiled.step is function()
    step = record_step if own else python_step
    return interpreted_loop(step, x, fns, stage), controller, None, None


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
