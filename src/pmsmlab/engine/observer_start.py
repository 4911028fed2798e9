"""The loop's hooks of the start-ups from standstill, handing over to the observer
(:mod:`pmsmlab.observers.config`; docs/model.md, "Observers in the loop").

Until the hand-over the start-up's voltage replaces the controller's command; at the
hand-over the compiled controller's state is restored to its initial value (``ob[4]``, its
bytes, from the copy ``ob[5]``). ``ob = (c, s, mem, est, controller state, its initial
copy)`` for the position start-up, with the I-f start's coefficient and state records after.
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.engine.observer_hooks import (
    HOOKS,
    RING,
    command_to_sensed,
    model_hook,
    sensed_currents,
    to_controller,
)
from pmsmlab.observers import if_start, ortega, position, reduced_order
from pmsmlab.observers.if_start import IfSettings
from pmsmlab.observers.position import PositionSettings
from pmsmlab.plant.transforms import park

__all__ = ["START_HOOKS", "start_stage"]


@nb.njit(cache=True, inline="always")
def start_command(ob, k, v_d, v_q, inj_a, inj_b, injecting):
    """A start-up's command: its own voltage until the hand-over (status 1), then the
    controller's, restarted from its initial state at the hand-over (``ob[4][:] =
    ob[5]``); zero voltage after a failed start-up (status −1).

    Parameters
    ----------
    ob : tuple
        The stage's arguments (module docstring): ``mem = ob[2]``
        (:data:`~pmsmlab.engine.observer_hooks.MEM`: ``start_status``,
        ``start_u_a, start_u_b`` read, ``handed_over_k`` written at the hand-over),
        ``est = ob[3]``, the compiled controller's state record ``ob[4]`` (bytes) and its
        initial copy ``ob[5]``.
    k : int
        Period index.
    v_d, v_q : float
        The controller's command (V, in the estimated frame), used from the hand-over on.
    inj_a, inj_b : float
        The observer's injected αβ voltage (V), added from the hand-over on.
    injecting : bool
        Add ``inj_a, inj_b`` after the hand-over.

    Returns
    -------
    v_d, v_q : float
        The command in the sensed frame (V)
        (:func:`~pmsmlab.engine.observer_hooks.command_to_sensed`): before the hand-over
        the start-up's αβ voltage ``start_u_a, start_u_b`` alone (zero after a failure).
    """
    mem, est = ob[2], ob[3]
    status = mem[8]
    if status == 1.0:
        if mem[11] < 0.0:
            mem[11] = k
            ob[4][:] = ob[5]
        return command_to_sensed(mem, est, k, v_d, v_q, inj_a, inj_b, injecting)
    u_a = mem[9] if status == 0.0 else 0.0
    u_b = mem[10] if status == 0.0 else 0.0
    return command_to_sensed(mem, est, k, 0.0, 0.0, u_a, u_b, True)


@nb.njit(cache=True)
def observe_position(ob, k, i_d, i_q, w_m, theta_e):
    """``observe`` hook of the injection observer behind the position start-up: the
    start-up's status and voltage into ``mem``; the controller sees the fundamental current
    of the injection's state.

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est, state, state_0)`` (module docstring): ``c, s`` the one-element
        packed coefficient and state records of the position start-up
        (:mod:`pmsmlab.observers.position`: ``PositionCoefficients``, ``PositionState``, the
        injection observer's records in their ``inj``), ``s`` advanced in place; the memory
        ``mem`` (:data:`~pmsmlab.engine.observer_hooks.MEM`) and the estimates ``est``
        (n, 4); the compiled controller's state record as bytes (a ``uint8`` view) and its
        initial copy.
    k : int
        Period index (the row of ``est`` written).
    i_d, i_q : float
        The sensed current (A, in the sensed frame at ``theta_e``).
    w_m : float
        The sensed mechanical speed (rad/s).
    theta_e : float
        The sensed electrical angle (rad).

    Returns
    -------
    i_d, i_q, w_m, theta_e : float
        The sample the controller sees
        (:func:`~pmsmlab.engine.observer_hooks.to_controller`).
    """
    c, s, mem, est = ob[0], ob[1], ob[2], ob[3]
    i_a, i_b, u_a, u_b = sensed_currents(mem, i_d, i_q, theta_e)
    th, w, n_a, n_b, status = position.update(c[0], s[0], i_a, i_b, u_a, u_b)
    mem[8] = status
    mem[9] = n_a
    mem[10] = n_b
    inj = s[0].inj
    f_d, f_q = park(inj.i_f_a, inj.i_f_b, theta_e)
    return to_controller(mem, est, k, f_d, f_q, w_m, theta_e, th, w)


@nb.njit(cache=True)
def observed_position(ob, k, v_d, v_q):
    """``observed`` hook of the position start-up (its injection after the hand-over).

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est, state, state_0)`` (module docstring): ``c, s`` the one-element
        packed coefficient and state records of the position start-up
        (:mod:`pmsmlab.observers.position`: ``PositionCoefficients``, ``PositionState``, the
        injection observer's records in their ``inj``; the square wave
        ``s.inj.u_inj_a, u_inj_b`` read); the memory ``mem``
        (:data:`~pmsmlab.engine.observer_hooks.MEM`) and the estimates ``est`` (n, 4); the
        compiled controller's state record as bytes (a ``uint8`` view) and its initial copy.
    k : int
        Period index (the row of ``est`` written).
    v_d, v_q : float
        The controller's command (V, in the estimated frame).

    Returns
    -------
    v_d, v_q : float
        The command in the sensed frame (V) (:func:`start_command`).
    """
    inj = ob[1][0].inj
    return start_command(ob, k, v_d, v_q, inj.u_inj_a, inj.u_inj_b, True)


@nb.njit(cache=True, inline="always")
def if_step(ob, th, w, i_a, i_b):
    """The I-f start's step beside the observer: its voltage and status into ``mem``
    (``start_u_a, start_u_b``, ``start_status``), while the status is 0 (running).

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est, state, state_0, c_if, s_if)`` (module docstring): ``mem = ob[2]``
        (:data:`~pmsmlab.engine.observer_hooks.MEM`) and the I-f start's one-element packed
        coefficient and state records ``ob[6], ob[7]`` (:mod:`pmsmlab.observers.if_start`:
        ``IfCoefficients``, ``IfState``), the state advanced in place.
    th : float
        The observer's estimated electrical angle ``θ̂_e`` at this sample (rad).
    w : float
        The observer's estimated mechanical speed ``ω̂_m`` (rad/s).
    i_a, i_b : float
        The sensed current in αβ (A).
    """
    mem = ob[2]
    if mem[8] == 0.0:
        n_a, n_b, status = if_start.update(ob[6][0], ob[7][0], i_a, i_b, th, w)
        mem[8] = status
        mem[9] = n_a
        mem[10] = n_b


#: ``observe`` hooks of the model-based observers behind the I-f start
#: (:func:`~pmsmlab.engine.observer_hooks.observe_model` with :func:`if_step` beside):
#: ``ob = (c, s, mem, est, state, state_0, c_if, s_if)`` (module docstring).
observe_if_ortega = model_hook("observe_if_ortega", ortega.update, if_step)
observe_if_reduced_order = model_hook("observe_if_reduced_order", reduced_order.update, if_step)


@nb.njit(cache=True)
def observed_if(ob, k, v_d, v_q):
    """``observed`` hook of the I-f start (no injection).

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est, state, state_0, c_if, s_if)`` (:func:`observe_if_ortega`);
        ``mem``, ``est`` and the controller's state and its copy are used here.
    k : int
        Period index (the row of ``est`` written).
    v_d, v_q : float
        The controller's command (V, in the estimated frame).

    Returns
    -------
    v_d, v_q : float
        The command in the sensed frame (V) (:func:`start_command`).
    """
    return start_command(ob, k, v_d, v_q, 0.0, 0.0, False)


#: The start-ups' hooks by observer kind and start-up.
START_HOOKS = {
    ("injection", "position"): (observe_position, observed_position),
    ("ortega", "if"): (observe_if_ortega, observed_if),
    ("reduced-order", "if"): (observe_if_reduced_order, observed_if),
}


def start_stage(config, motor, inverter, mem, est, c, s) -> tuple:
    """A start-up's stage parts ``(kind, observe, observed, ob)``
    (:mod:`pmsmlab.observers.config`): at rest, the estimate from its guess (the position
    start-up's 0, the I-f start's alignment angle ``π/2`` with the frame at 0), nothing
    applied yet.

    Parameters
    ----------
    config : ObserverConfig
        The observer and its start-up.
    motor, inverter : Motor, InverterParams
        The observer's model and the inverter.
    mem, est : numpy.ndarray
        The stage's memory and estimate rows.
    c, s : numpy.ndarray
        The observer's coefficient and state records.
    """
    mem[0:2] = 0.0
    mem[RING:] = 0.0
    mem[8], mem[11] = 0.0, -1.0
    observe, observed = START_HOOKS[config.kind, config.start]
    if config.start == "position":
        st = config.start_settings or PositionSettings(injection=config.settings)
        c = position.coefficients(motor, inverter, st)
        ob: tuple = (c, position.initial_state(c, 0.0), mem, est)
    else:
        module = HOOKS[config.kind][2]
        assert module is not None  # the I-f start hands over to a model-based observer
        s = module.initial_state(c, 0.5 * math.pi, 0.0, 0.0, 0.0)
        c_if = if_start.coefficients(motor, inverter, config.start_settings or IfSettings())
        ob = (c, s, mem, est, c_if, if_start.initial_state(c_if, 0.0))
    return f"{config.kind}__{config.start}", observe, observed, ob
