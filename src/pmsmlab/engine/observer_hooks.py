"""The observer hooks of the engine's loop, one pair per observer kind, and what they share
(:mod:`pmsmlab.engine.observer_stage` describes them and builds their arguments).

``observe(ob, k, i_d, i_q, w_m, theta_e)`` runs the observer on the sensed sample and returns
the sample the controller sees; ``observed(ob, k, v_d, v_q)`` turns the controller's command
into the sensed frame and queues its αβ voltage for the observer.
"""

from __future__ import annotations

import math
import types

import numba as nb

from pmsmlab.observers import injection, ortega, reduced_order
from pmsmlab.plant.transforms import inverse_park, park

__all__ = [
    "HOOKS",
    "MEM",
    "RING",
    "command_to_sensed",
    "model_hook",
    "observe_model",
    "sensed_currents",
    "to_controller",
]

#: Slots of ``mem``: previous period's voltage (αβ), this sample's sensed angle and speed,
#: the estimate, the advance ``(N_delay + ½) n_p T_s``, the queue's length; the queue
#: (αβ voltages, oldest first) follows.
MEM = (
    "u_a",
    "u_b",
    "theta_s",
    "w_s",
    "theta_hat",
    "w_hat",
    "advance",
    "n_ring",
    "start_status",
    "start_u_a",
    "start_u_b",
    "handed_over_k",
)
RING = len(MEM)


@nb.njit(cache=True, inline="always")
def to_controller(mem, est, k, i_d, i_q, w_s, theta_s, th, w):
    """Store the estimate and return the sample in the estimated frame:
    ``î_dq = e^{−jδ} i_dq``, ``δ = θ̂_e − θ_s`` (:mod:`pmsmlab.engine.observer_stage`).

    Parameters
    ----------
    mem : numpy.ndarray
        The stage's memory (:data:`MEM`): ``theta_s, w_s, theta_hat, w_hat`` written.
    est : numpy.ndarray
        The per-period estimates (n, 4): ``θ̂_e, ω̂_m`` written into row ``k``.
    k : int
        Period index.
    i_d, i_q : float
        The current (A) in the sensed frame.
    w_s : float
        The sensed mechanical speed (rad/s).
    theta_s : float
        The sensed electrical angle (rad).
    th : float
        The estimated electrical angle ``θ̂_e`` (rad).
    w : float
        The estimated mechanical speed ``ω̂_m`` (rad/s).

    Returns
    -------
    i_d, i_q : float
        The current in the estimated frame (A).
    w_m, theta_e : float
        ``ω̂_m`` (rad/s) and ``θ̂_e`` (rad).
    """
    mem[2] = theta_s
    mem[3] = w_s
    mem[4] = th
    mem[5] = w
    est[k, 0] = th
    est[k, 1] = w
    d = th - theta_s
    cd = math.cos(d)
    sd = math.sin(d)
    return cd * i_d + sd * i_q, cd * i_q - sd * i_d, w, th


@nb.njit(cache=True, inline="always")
def sensed_currents(mem, i_d, i_q, theta_s):
    """The sensed current in αβ and the voltage applied over the previous period.

    Parameters
    ----------
    mem : numpy.ndarray
        The stage's memory (:data:`MEM`): ``u_a, u_b`` read.
    i_d, i_q : float
        The sensed current (A, in the sensed frame).
    theta_s : float
        The sensed electrical angle (rad).

    Returns
    -------
    i_a, i_b : float
        The current in αβ (A).
    u_a, u_b : float
        The αβ voltage applied over the previous period (V).
    """
    i_a, i_b = inverse_park(i_d, i_q, theta_s)
    return i_a, i_b, mem[0], mem[1]


def observe_model(ob, k, i_d, i_q, w_m, theta_e):
    """``observe`` hook of a model-based observer, the one source of
    :func:`model_hook`'s hooks (the names ``update`` and ``beside`` bound in its globals):
    the observer's ``update`` on the sensed αβ current and the previous period's voltage,
    ``beside`` (a start-up's step, or nothing) on its estimate, the sample in the estimated
    frame to the controller.

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est, ...)`` (:mod:`pmsmlab.engine.observer_stage`): ``c, s`` the
        one-element packed coefficient and state records of the observer (e.g.
        :mod:`pmsmlab.observers.ortega`: ``OrtegaCoefficients``, ``OrtegaState``), ``s``
        advanced in place; the memory ``mem`` (:data:`MEM`) and the estimates ``est``
        (n, 4); what follows is read by ``beside`` (a start-up's records,
        :mod:`pmsmlab.engine.observer_start`).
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
        The sample the controller sees (:func:`to_controller`).
    """
    c, s, mem, est = ob[0], ob[1], ob[2], ob[3]
    i_a, i_b, u_a, u_b = sensed_currents(mem, i_d, i_q, theta_e)
    th, w = update(c[0], s[0], i_a, i_b, u_a, u_b)  # noqa: F821
    beside(ob, th, w, i_a, i_b)  # noqa: F821
    return to_controller(mem, est, k, i_d, i_q, w_m, theta_e, th, w)


@nb.njit(cache=True, inline="always")
def nothing_beside(ob, th, w, i_a, i_b):
    """:func:`observe_model`'s ``beside`` when the observer runs alone: nothing.

    Parameters
    ----------
    ob : tuple
        Not read.
    th, w : float
        The estimate (rad, rad/s), not read.
    i_a, i_b : float
        The sensed αβ current (A), not read.
    """
    return None


def model_hook(name: str, update, beside=nothing_beside):
    """:func:`observe_model` with ``update`` and ``beside`` bound, compiled under its own
    name (as the engine's loop is: numba's cache keeps one entry per name, and its key does
    not see the globals).

    Parameters
    ----------
    name : str
        The hook's name (unique per pair ``update, beside``).
    update : numba dispatcher
        The observer's compiled ``update(c, s, i_a, i_b, u_a, u_b) -> (θ̂_e, ω̂_m)``
        (e.g. :func:`pmsmlab.observers.ortega.update`).
    beside : numba dispatcher
        ``beside(ob, θ̂_e, ω̂_m, i_a, i_b)`` run after it (default: nothing).
    """
    g = dict(globals()) | {"update": update, "beside": beside}
    fn = types.FunctionType(observe_model.__code__, g, name)
    fn.__qualname__ = name
    fn.__doc__ = observe_model.__doc__
    return nb.njit(cache=True)(fn)


#: ``observe`` hooks of the nonlinear flux and the reduced-order observers.
observe_ortega = model_hook("observe_ortega", ortega.update)
observe_reduced_order = model_hook("observe_reduced_order", reduced_order.update)


@nb.njit(cache=True)
def observe_injection(ob, k, i_d, i_q, w_m, theta_e):
    """``observe`` hook of the injection observer (module docstring); the controller sees
    the fundamental current ``i_f_a, i_f_b`` of the injection's state, not ``i_d, i_q``.

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est)`` (:mod:`pmsmlab.engine.observer_stage`): ``c, s`` the
        one-element packed coefficient and state records of the observer
        (:mod:`pmsmlab.observers.injection`: ``InjectionCoefficients``, ``InjectionState``),
        ``s`` advanced in place; the memory ``mem`` (:data:`MEM`) and the estimates ``est``
        (n, 4).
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
        The sample the controller sees (:func:`to_controller`).
    """
    c, s, mem, est = ob
    i_a, i_b, u_a, u_b = sensed_currents(mem, i_d, i_q, theta_e)
    th, w = injection.update(c[0], s[0], i_a, i_b, u_a, u_b)
    # the controller sees the fundamental current (the square wave's response averaged
    # out), in the sensed frame first
    f_d, f_q = park(s[0].i_f_a, s[0].i_f_b, theta_e)
    return to_controller(mem, est, k, f_d, f_q, w_m, theta_e, th, w)


@nb.njit(cache=True)
def observe_encoder(ob, k, i_d, i_q, w_m, theta_e):
    """``observe`` hook passing the sensed angle and speed through as the estimate.

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est)`` (:mod:`pmsmlab.engine.observer_stage`): ``c, s`` the
        placeholders ``np.zeros(1)`` of the kind ``encoder`` (not read); the memory ``mem``
        (:data:`MEM`) and the estimates ``est`` (n, 4).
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
        The sample the controller sees (:func:`to_controller`).
    """
    c, s, mem, est = ob
    return to_controller(mem, est, k, i_d, i_q, w_m, theta_e, theta_e, w_m)


@nb.njit(cache=True, inline="always")
def command_to_sensed(mem, est, k, v_d, v_q, inj_a, inj_b, injecting):
    """The command into the sensed frame; its αβ voltage (injection added) into the ring.

    The αβ voltage is the command turned at the estimated modulator angle ``θ̂_e + a ω̂_m``
    (``a`` the advance ``(N_delay + ½) n_p T_s``); the queue moves on by one and ``u_a, u_b``
    become its oldest entry, the voltage applied over the coming period.

    Parameters
    ----------
    mem : numpy.ndarray
        The stage's memory (:data:`MEM`): the sample, the estimate, the advance and the
        queue's length read; ``u_a, u_b`` and the queue written.
    est : numpy.ndarray
        The per-period estimates (n, 4): the command ``v_d, v_q`` written into row ``k``.
    k : int
        Period index.
    v_d, v_q : float
        The controller's command (V, in the estimated frame).
    inj_a, inj_b : float
        An injected αβ voltage (V), added to the queued voltage and, turned into the
        sensed frame, to the returned command.
    injecting : bool
        Add ``inj_a, inj_b`` (else they are not read).

    Returns
    -------
    v_d, v_q : float
        The command in the sensed frame (V); a non-finite command as given, nothing
        queued.
    """
    est[k, 2] = v_d
    est[k, 3] = v_q
    if not (math.isfinite(v_d) and math.isfinite(v_q)):
        return v_d, v_q
    a = mem[6]
    th_hat = mem[4] + a * mem[5]
    th_s = mem[2] + a * mem[3]
    u_a, u_b = inverse_park(v_d, v_q, th_hat)
    d = th_hat - th_s
    cd = math.cos(d)
    sd = math.sin(d)
    out_d = cd * v_d - sd * v_q
    out_q = sd * v_d + cd * v_q
    if injecting:
        u_a += inj_a
        u_b += inj_b
        s_t = math.sin(th_s)
        c_t = math.cos(th_s)
        j_d = inj_a * s_t - inj_b * c_t
        j_q = inj_a * c_t + inj_b * s_t
        out_d += j_d
        out_q += j_q
    n = int(mem[7])
    for j in range(RING, RING + 2 * (n - 1)):  # a FIFO: oldest first
        mem[j] = mem[j + 2]
    last = RING + 2 * (n - 1)
    mem[last] = u_a
    mem[last + 1] = u_b
    mem[0] = mem[RING]  # the voltage applied over the coming period
    mem[1] = mem[RING + 1]
    return out_d, out_q


@nb.njit(cache=True)
def observed_plain(ob, k, v_d, v_q):
    """``observed`` hook of an observer that injects nothing (module docstring).

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est)`` (:mod:`pmsmlab.engine.observer_stage`): ``c, s`` the
        one-element packed coefficient and state records of the kind's observer (the
        placeholders of ``encoder``; not read here); the memory ``mem`` (:data:`MEM`) and
        the estimates ``est`` (n, 4).
    k : int
        Period index (the row of ``est`` written).
    v_d, v_q : float
        The controller's command (V, in the estimated frame).

    Returns
    -------
    v_d, v_q : float
        The command in the sensed frame (V) (:func:`command_to_sensed`).
    """
    c, s, mem, est = ob
    return command_to_sensed(mem, est, k, v_d, v_q, 0.0, 0.0, False)


@nb.njit(cache=True)
def observed_injection(ob, k, v_d, v_q):
    """``observed`` hook of the injection observer: its square wave added.

    Parameters
    ----------
    ob : tuple
        ``(c, s, mem, est)`` (:mod:`pmsmlab.engine.observer_stage`): ``c, s`` the
        one-element packed coefficient and state records of the observer
        (:mod:`pmsmlab.observers.injection`: its square wave ``u_inj_a, u_inj_b`` read from
        ``s``); the memory ``mem`` (:data:`MEM`) and the estimates ``est`` (n, 4).
    k : int
        Period index (the row of ``est`` written).
    v_d, v_q : float
        The controller's command (V, in the estimated frame).

    Returns
    -------
    v_d, v_q : float
        The command in the sensed frame (V) (:func:`command_to_sensed`).
    """
    c, s, mem, est = ob
    return command_to_sensed(mem, est, k, v_d, v_q, s[0].u_inj_a, s[0].u_inj_b, True)


#: Each kind's ``observe`` and ``observed`` hooks and its module (None: ``encoder``).
HOOKS = {
    "ortega": (observe_ortega, observed_plain, ortega),
    "reduced-order": (observe_reduced_order, observed_plain, reduced_order),
    "injection": (observe_injection, observed_injection, injection),
    "encoder": (observe_encoder, observed_plain, None),
}
