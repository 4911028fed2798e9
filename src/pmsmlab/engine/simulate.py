"""The discrete-time control loop around the continuous plant.

Per control period k (``t_k = k T_s``):

1. sample ``i_d, i_q, ω_m`` at ``t_k`` (centre of the zero vector: no ripple);
2. the controller computes ``v_d, v_q``;
3. the modulator turns them into αβ at the angle advanced to the middle of the application
   period, and (switched mode) into the seven SVM intervals;
4. the plant is integrated across each interval between switching instants.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pmsmlab import __version__
from pmsmlab.control.base import LIMIT_OVERMODULATION, Controller
from pmsmlab.engine.budget import check_memory
from pmsmlab.engine.result import SimulationResult, Snapshot
from pmsmlab.engine.scenario import Scenario
from pmsmlab.errors import RunInterrupted, SimulationDiverged
from pmsmlab.params import InverterParams, MotorParams, SimulationParams, check_duration
from pmsmlab.plant import kernel


def initial_state(i_d: float = 0.0, i_q: float = 0.0, w_m: float = 0.0,
                  theta_e: float = 0.0) -> np.ndarray:
    """Plant state vector ``[i_d, i_q, w_m, theta_e, E_in, E_R, E_B, E_L, pend_alpha,
    pend_beta]`` (A, A, rad/s, rad, J x4, V x2) with the energy integrals and the pending
    (delayed) voltage at zero.

    Parameters
    ----------
    i_d : float
        d-axis current (A).
    i_q : float
        q-axis current (A).
    w_m : float
        Mechanical speed (rad/s).
    theta_e : float
        Electrical angle (rad).
    """
    return np.array([i_d, i_q, w_m, theta_e, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


STATE_SIZE = 10


def motor_array(motor: MotorParams, lock_rotor: bool = False) -> np.ndarray:
    """Motor parameters packed for the kernel: ``[R, L_e, J, B_m, k_e, n_p, lock]``.

    Parameters
    ----------
    motor : MotorParams
        Motor parameters (Table I).
    lock_rotor : bool
        Hold the rotor at standstill.
    """
    return np.array([motor.R, motor.L_e, motor.J, motor.B_m, motor.k_e, float(motor.n_p),
                     1.0 if lock_rotor else 0.0])


def simulate(controller: Controller, scenario: Scenario, motor: MotorParams | None = None,
             inverter: InverterParams | None = None, sim: SimulationParams | None = None,
             start: Snapshot | None = None, x0: np.ndarray | None = None,
             progress: bool | None = None) -> SimulationResult:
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
    progress : bool, optional
        Progress bar on stderr; by default shown for runs of at least
        :data:`PROGRESS_PERIODS` periods when stderr is a terminal.

    Returns
    -------
    SimulationResult
        With ``status == "ok"``.

    Raises
    ------
    SimulationDiverged
        On NaN or a current above ``sim.i_trip``; its ``result`` holds the run up to then.
    ParameterError
        The run's arrays would exceed the memory limit (:mod:`pmsmlab.engine.budget`).
    TypeError, ValueError
        An argument of the wrong type, or an ``x0`` of the wrong shape.
    """
    motor, inverter, sim = _check_args(controller, scenario, motor, inverter, sim, start)
    T_s = inverter.T_s
    k0 = 0
    n = check_run_memory(controller, scenario, inverter, sim)
    n_int = 7 if sim.modulation == "switched" else 1
    if start is not None:
        k0 = start.k
        x = start.x.astype(float).copy()
        controller.set_state(start.controller_state)
    else:
        x = initial_state() if x0 is None else _check_x0(x0)
        controller.reset()
    t = (k0 + np.arange(n + controller.preview + 1)) * T_s
    w_ref = scenario.speed_ref(t)
    load_row, steps = scenario.load.packed()
    p = kernel.pack_params(T_s, inverter.V_dc, sim.modulation == "switched", inverter.delay,
                           sim.h_max, sim.i_trip, motor_array(motor, sim.lock_rotor),
                           load_row)
    kern = kernel if scenario.load.func is None else kernel.interpreted(scenario.load.func)
    period_step = kern.period_step
    fine = np.zeros((n * n_int, 4))
    log = np.empty((n, 10))  # i_d i_q w_m theta_e | E_in E_R E_B E_L | v_d v_q
    flags = np.zeros(n, dtype=np.int64)
    step = controller.step
    status = 0
    k = 0
    i_d, i_q, w_m = float(x[0]), float(x[1]), float(x[2])
    reads_angle = getattr(controller, "reads_angle", False)
    bar = _progress(n, progress)
    k_done = 0  # periods complete (a Ctrl-C may land inside period k_done)
    try:
        for k_from in range(0, n, _CHUNK):
            for k in range(k_from, min(n, k_from + _CHUNK)):
                if reads_angle:
                    controller.theta_e = float(x[3])
                v_d, v_q = step(k, i_d, i_q, w_m, w_ref)
                i_d, i_q, w_m, status = period_step(k0 + k, v_d, v_q, x, p, steps, fine, log,
                                                    k)
                flags[k] = controller.flags | (LIMIT_OVERMODULATION
                                               if status & kernel.OVERMODULATION else 0)
                k_done = k + 1
                if status > kernel.OVERMODULATION:
                    break
            if status > kernel.OVERMODULATION:
                break
            if bar is not None:
                bar.update(min(n, k_from + _CHUNK) - k_from)
    except KeyboardInterrupt:
        m = k_done
        result = _make_result(log[:m], flags[:m], fine[:m * n_int], t[:m], w_ref[:m],
                              scenario, motor, inverter, sim, controller, x, k0 + m)
        result.status = f"interrupted at t = {(k0 + m) * T_s:.6g} s"
        raise RunInterrupted(result.status, result) from None
    finally:
        if bar is not None:
            bar.close()
    diverged = status > kernel.OVERMODULATION
    m = k + 1 if diverged else n
    result = _make_result(log[:m], flags[:m], fine[:m * n_int], t[:m], w_ref[:m], scenario,
                          motor, inverter, sim, controller, x, k0 + m)
    if diverged:
        t_trip = (k0 + m) * T_s
        if status & kernel.BAD_COMMAND:
            bad = [n_ for n_, v in (("v_d", log[k, 8]), ("v_q", log[k, 9]))
                   if not math.isfinite(v)]
            msg = (f"simulation stopped at t = {(k0 + k) * T_s:.6g} s: controller "
                   f"{controller.name} returned a non-finite {', '.join(bad)}")
        elif status & kernel.NOT_FINITE:
            bad = [name for name, v in zip(("i_d", "i_q", "w_m", "theta_e"), x[:4],
                                           strict=True) if not math.isfinite(v)]
            msg = f"simulation diverged at t = {t_trip:.6g} s: {', '.join(bad)} not finite"
        else:
            msg = (f"current trip at t = {t_trip:.6g} s: |i_dq| = "
                   f"{math.hypot(x[0], x[1]):.4g} A exceeds i_trip = {sim.i_trip:g} A")
        result.status = msg
        raise SimulationDiverged(msg, result)
    return result


#: Periods between progress updates (a few ms of simulation; the bar shows on long runs only).
_CHUNK = 4096
#: Runs of at least this many periods show a progress bar on a terminal (about a second).
PROGRESS_PERIODS = 200_000


def _progress(n: int, progress: bool | None):
    """A tqdm bar on stderr for a long run on a terminal (None: no bar)."""
    import sys

    isatty = getattr(sys.stderr, "isatty", None)
    if progress is False or n < PROGRESS_PERIODS or not (callable(isatty) and isatty()):
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc="simulate", unit="period", unit_scale=True, file=sys.stderr,
                dynamic_ncols=True, mininterval=0.5)


def check_run_memory(controller: Controller, scenario: Scenario, inverter: InverterParams,
                     sim: SimulationParams) -> int:
    """Refuse a run whose arrays would exceed the memory limit; returns its periods.

    Parameters
    ----------
    controller : Controller
        Its ``preview`` adds reference samples.
    scenario : Scenario
        Its ``t_end`` sets the periods.
    inverter, sim : InverterParams, SimulationParams
        The control period and the modulation (7 logged intervals per period switched).
    """
    n = check_duration(scenario.t_end, inverter.T_s, "scenario.t_end")
    n_int = 7 if sim.modulation == "switched" else 1
    check_memory(run_bytes(n, n_int, controller.preview), f"a {scenario.t_end:g} s run "
                 f"({n} periods, {sim.modulation} modulation)", "shorten scenario.t_end "
                 "(--t-end), or use --modulation average (7x fewer phase-current rows)",
                 field="scenario.t_end")
    return n


def run_bytes(n: int, n_int: int, preview: int = 0) -> int:
    """Memory (bytes) a run of ``n`` periods holds at its peak.

    Parameters
    ----------
    n : int
        Control periods.
    n_int : int
        Plant intervals logged per period (7 switched, 1 average).
    preview : int
        Extra reference samples the controller looks ahead.

    Notes
    -----
    The loop fills ``fine`` (n n_int x 4 float64), ``log`` (n x 10), ``flags`` (n int64)
    and the time axis and reference (2 (n + preview + 1)); the result then copies every
    array once (``_make_result``) and adds the load torque: about twice the loop's arrays.
    """
    loop = 8 * (4 * n * n_int + 10 * n + n + 2 * (n + preview + 1))
    return 2 * loop + 8 * n


def _check_args(controller, scenario, motor, inverter, sim, start):
    """Type checks of :func:`simulate` (a wrong type is named, not an AttributeError)."""
    if not isinstance(controller, Controller):
        hint = f" (build one: make_controller({controller!r}))" if isinstance(
            controller, str) else ""
        raise TypeError(f"controller must be a Controller{hint}, got "
                        f"{type(controller).__name__}")
    if not isinstance(scenario, Scenario):
        hint = f" (get one: get_scenario({scenario!r}))" if isinstance(scenario, str) else ""
        raise TypeError(f"scenario must be a Scenario{hint}, got {type(scenario).__name__}")
    out = []
    for arg, value, cls in (("motor", motor, MotorParams), ("inverter", inverter,
                            InverterParams), ("sim", sim, SimulationParams)):
        if value is not None and not isinstance(value, cls):
            raise TypeError(f"{arg} must be a {cls.__name__} (e.g. {cls.__name__}(**fields)), "
                            f"got {type(value).__name__}")
        out.append(value if value is not None else cls())
    if start is not None and not isinstance(start, Snapshot):
        raise TypeError(f"start must be a Snapshot, got {type(start).__name__}")
    return tuple(out)


def _check_x0(x0) -> np.ndarray:
    """``x0`` as a float state vector of :func:`initial_state`'s length."""
    try:
        x = np.array(x0, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"x0 must be an array of {STATE_SIZE} numbers (see "
                         f"initial_state()), got {type(x0).__name__}") from None
    if x.size != STATE_SIZE or np.ndim(x0) != 1:
        raise ValueError(f"x0 must have shape ({STATE_SIZE},) (see initial_state()), "
                         f"got shape {np.shape(x0)}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x0 must be finite")
    return x


def _make_result(log, flags, fine, t, w_ref, scenario, motor, inverter, sim, controller, x,
                 k_end) -> SimulationResult:
    settings = {
        "pmsmlab_version": __version__,
        "motor": dataclasses.asdict(motor),
        "inverter": dataclasses.asdict(inverter),
        "simulation": dataclasses.asdict(sim),
        "scenario": scenario.describe(),
        "controller": controller.describe(),
        "t_start": float(t[0]) if t.size else 0.0,
    }
    w_m = log[:, 2]
    return SimulationResult(
        t=t.copy(), w_ref=w_ref.copy(), w_m=w_m.copy(), i_d=log[:, 0].copy(),
        i_q=log[:, 1].copy(), v_d=log[:, 8].copy(), v_q=log[:, 9].copy(),
        T_L=scenario.load(t, w_m), theta_e=log[:, 3].copy(),
        flags=flags.copy(), energy=log[:, 4:8].copy(),
        t_fine=fine[:, 0].copy(), i_abc=fine[:, 1:4].copy(),
        snapshot=Snapshot(k=k_end, x=x.copy(), controller_state=controller.get_state()),
        settings=settings)
