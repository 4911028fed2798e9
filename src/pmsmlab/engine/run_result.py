"""A run's logs and the result made of them.

:func:`run_logs` allocates the phase-current rows and the sample log a run writes;
:func:`make_result` turns the first ``m`` periods of them into a
:class:`~pmsmlab.engine.result.SimulationResult` (its own copy of every signal, the run's
settings and the snapshot to continue from).
"""

from __future__ import annotations

import math

import numpy as np

from pmsmlab import __version__
from pmsmlab.control.base import STEP_FAILED
from pmsmlab.engine.collect import collect
from pmsmlab.engine.result import SimulationResult, Snapshot
from pmsmlab.packed import copy_record
from pmsmlab.plant import kernel
from pmsmlab.plant.dynamometer import shaft_torque
from pmsmlab.plant.state import STATE_DTYPE


def run_logs(n: int, n_int: int) -> tuple[np.ndarray, np.ndarray]:
    """The run's phase-current rows (``n n_int`` of ``[t, i_a, i_b, i_c]``) and sample log
    (``n`` state records).

    A period logs its sample record first and then all its phase-current rows (7 switched,
    1 average), except a period whose command is not finite, whose rows ``simulate``
    zeroes after the run: every row a result reads is written by the run, so both start
    uninitialized. With dead time or
    drops (13 rows a period, those not used dropped from the result) the rows start NaN.

    Parameters
    ----------
    n : int
        The run's periods.
    n_int : int
        Phase-current rows a period (:func:`pmsmlab.plant.kernel.phase_current_rows`).
    """
    if n_int == 13:
        fine = np.full((n * n_int, 4), np.nan)
    else:
        fine = _uninitialized((n * n_int, 4), np.float64)
    return fine, _uninitialized((n,), STATE_DTYPE)


#: Allocates the logs (a test fills them with NaN to check that every row read is written).
_uninitialized = np.empty


def make_result(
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
    signal (the phase currents as views of the run's own ``fine``), and its settings.

    Parameters
    ----------
    log, flags, fine, t, w_ref : numpy.ndarray
        The first ``m`` periods of the run's sample log, flags, phase-current rows, time
        (s) and speed reference (rad/s).
    scenario : Scenario
        The run's scenario (its load, dynamometer and description).
    plan : RunPlan
        The run's plan (:func:`pmsmlab.engine.plan.run_plan`: its records and settings).
    controller : Controller
        The run's controller (its description and state).
    x : numpy.ndarray
        The plant state after period ``m``.
    k_end : int
        The sample index the snapshot continues from.
    two_mass : bool
        The shaft is two-mass (the load-side speed kept).
    measured : numpy.ndarray, optional
        The sensed rows (m, 6) of a run with sensors.
    sensor_state : numpy.ndarray, optional
        The sensors' memory after the run.
    """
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


def stop_message(status, k, k0, T_s, controller, log, flags, x, i_trip) -> str:
    """Why a run stopped at its period ``k`` (a stop status of the kernel): the controller
    could not compute a command or returned a non-finite one, the state is not finite, or
    the current tripped.

    Parameters
    ----------
    status : int
        The kernel's status of period ``k`` (above ``kernel.OVERMODULATION``).
    k, k0 : int
        The period (counted from the run's start) and the run's first period index.
    T_s : float
        Control period (s).
    controller : Controller
        The run's controller (its name, and ``step_failure`` when its step failed).
    log, flags : numpy.ndarray
        The run's sample log and flags.
    x : numpy.ndarray
        The plant state at the stop.
    i_trip : float
        The trip current (A).
    """
    t_trip = (k0 + k + 1) * T_s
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
            f"{i_mag:.4g} A exceeds i_trip = {i_trip:g} A"
        )
    return msg
