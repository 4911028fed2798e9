"""Inverter non-idealities: dead time and device drops (docs/model.md, "Inverter non-idealities").

**Dead time.** Symmetric SVM commands leg ``x`` high during
``[½(1 − d_x) T_s, ½(1 + d_x) T_s]`` (duty ``d_x``, :func:`pmsmlab.plant.svm.leg_duties`).
The driver inserts ``t_d`` before every turn-on; while both switches are off the diode that
carries the current clamps the phase: low (``−V_dc/2``) if ``i_x > 0``, high if ``i_x < 0``.
So, with the current's sign read at the commanded edge,

- the low→high edge is delayed by ``t_d`` when ``i_x > 0`` (unchanged when ``i_x < 0``),
- the high→low edge is delayed by ``t_d`` when ``i_x < 0`` (unchanged when ``i_x > 0``),

and per period the pole voltage loses ``sign(i_x) t_d f_sw V_dc`` on average
(:func:`average_error`). A period holds up to 6 commanded and 6 actual edges, so up to 13
intervals of constant voltage; the plant is integrated across each exactly, and the sign
at each commanded edge is that of the integrated current at that instant.

*Approximations* (documented in docs/model.md): the sign read at the commanded edge is
held for the whole dead interval, i.e. a current that reaches zero inside it is not
clamped at zero (its effect is bounded by ``t_d`` per zero crossing); a current exactly
zero at the edge (e.g. at rest) splits the difference, the edge moves by ``t_d/2``; a
legs with ``d_x <= 0`` or ``d_x >= 1`` does not switch in the period (no dead time); a
delayed high→low edge that would fall after the period end is cut at ``T_s``; a pulse
shorter than ``t_d`` with the current positive at its turn-on vanishes.

**Device drops.** Each conducting device (switch or diode, the same model) drops
``V_0 + r_on |i_x|`` against the current: ``v_x −= sign(i_x) (V_0 + r_on |i_x|)``. The
resistive part is exactly ``r_on i_x``, i.e. a resistance ``r_on`` in series with each
phase (the kernel adds it to ``R``); the threshold part uses the sign at the start of each
interval (the intervals are split at every edge, not at the zero crossings of the
current).

All functions are numba-compiled and pure except for their output arrays.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from pmsmlab.plant.transforms import clarke

#: Event kinds in the schedule of one period.
RISE, FALL = 1, -1


@nb.njit(cache=True)
def commanded_edges(
    duty: np.ndarray, T_s: float, ev_t: np.ndarray, ev_leg: np.ndarray, ev_kind: np.ndarray
) -> int:
    """The commanded edges of one symmetric period, in time order.

    Parameters
    ----------
    duty : numpy.ndarray
        Shape (3,): duty of legs a, b, c (0..1).
    T_s : float
        Period (s).
    ev_t, ev_leg, ev_kind : numpy.ndarray
        Output, shape (6,): edge times (s, from the period start), leg index, ``RISE`` or
        ``FALL``. Legs with ``d <= 0`` or ``d >= 1`` have no edges.

    Returns
    -------
    int
        Number of edges written (0, 2, 4 or 6).
    """
    n = 0
    for x in range(3):
        d = duty[x]
        if 0.0 < d < 1.0:
            ev_t[n] = 0.5 * (1.0 - d) * T_s
            ev_leg[n] = x
            ev_kind[n] = RISE
            ev_t[n + 1] = 0.5 * (1.0 + d) * T_s
            ev_leg[n + 1] = x
            ev_kind[n + 1] = FALL
            n += 2
    # insertion sort by time (rises before falls at equal times)
    for i in range(1, n):
        t, leg, kind = ev_t[i], ev_leg[i], ev_kind[i]
        j = i - 1
        while j >= 0 and (ev_t[j] > t or (ev_t[j] == t and ev_kind[j] < kind)):
            ev_t[j + 1], ev_leg[j + 1], ev_kind[j + 1] = ev_t[j], ev_leg[j], ev_kind[j]
            j -= 1
        ev_t[j + 1], ev_leg[j + 1], ev_kind[j + 1] = t, leg, kind
    return n


@nb.njit(cache=True)
def actual_edge(t_cmd: float, kind: int, i_x: float, t_d: float) -> float:
    """The instant (s) the phase voltage actually switches for a commanded edge.

    Parameters
    ----------
    t_cmd : float
        Commanded edge (s).
    kind : int
        ``RISE`` (low→high) or ``FALL`` (high→low).
    i_x : float
        Phase current at ``t_cmd`` (A), positive out of the inverter into the motor.
    t_d : float
        Dead time (s).
    """
    if i_x == 0.0:
        return t_cmd + 0.5 * t_d
    delayed = (i_x > 0.0) == (kind == RISE)
    return t_cmd + t_d if delayed else t_cmd


@nb.njit(cache=True)
def initial_legs(duty: np.ndarray, s: np.ndarray, pend_t: np.ndarray) -> None:
    """Leg states at the period start (``s``: 1 high, 0 low; high only for ``d >= 1``) and
    no pending switch (``pend_t = inf``).

    Parameters
    ----------
    duty : numpy.ndarray
        Shape (3,): leg duties.
    s, pend_t : numpy.ndarray
        Output, shape (3,).
    """
    for x in range(3):
        s[x] = 1.0 if duty[x] >= 1.0 else 0.0
        pend_t[x] = math.inf


@nb.njit(cache=True)
def process_events(
    t: float,
    ie: int,
    n_ev: int,
    ev_t: np.ndarray,
    ev_leg: np.ndarray,
    ev_kind: np.ndarray,
    s: np.ndarray,
    pend_t: np.ndarray,
    pend_s: np.ndarray,
    i_abc: tuple,
    t_d: float,
    T_s: float,
) -> int:
    """Apply everything due at time ``t``: pending switches, then commanded edges (reading
    the phase currents ``i_abc`` at ``t``). Returns the index of the next commanded edge.

    Parameters
    ----------
    t : float
        Present time in the period (s).
    ie, n_ev : int
        Next commanded edge and number of edges in ``ev_*`` (:func:`commanded_edges`).
    ev_t, ev_leg, ev_kind : numpy.ndarray
        The schedule.
    s : numpy.ndarray
        Leg states (1 high, 0 low), updated.
    pend_t, pend_s : numpy.ndarray
        Per leg, the time of a pending switch (inf: none) and the state it switches to.
    i_abc : tuple of float
        Phase currents at ``t`` (A).
    t_d, T_s : float
        Dead time and period (s).
    """
    for x in range(3):
        if pend_t[x] <= t:
            s[x] = pend_s[x]
            pend_t[x] = math.inf
    while ie < n_ev and ev_t[ie] <= t:
        x, kind = ev_leg[ie], ev_kind[ie]
        ie += 1
        if kind == FALL and pend_t[x] < math.inf:
            pend_t[x] = math.inf  # the turn-on never happened: the pulse vanishes
            continue
        target = 1.0 if kind == RISE else 0.0
        if s[x] == target:
            continue
        t_act = min(actual_edge(t, kind, i_abc[x], t_d), T_s)
        if t_act <= t:
            s[x] = target
        else:
            pend_t[x] = t_act
            pend_s[x] = target
    return ie


@nb.njit(cache=True)
def next_time(ie: int, n_ev: int, ev_t: np.ndarray, pend_t: np.ndarray, T_s: float) -> float:
    """The next instant (s) at which a commanded edge or an actual switch is due (``T_s``
    if none).

    Parameters
    ----------
    ie, n_ev : int
        Next commanded edge and number of edges.
    ev_t, pend_t : numpy.ndarray
        Commanded edge times and pending switch times (s).
    T_s : float
        Period (s).
    """
    t = T_s
    if ie < n_ev:
        t = min(t, ev_t[ie])
    for x in range(3):
        t = min(t, pend_t[x])
    return t


@nb.njit(cache=True)
def leg_voltage(s: np.ndarray, i_abc: tuple, V_dc: float, V_0: float) -> tuple[float, float]:
    """Stationary-frame voltage (V) of the bridge with legs ``s`` on a star-connected
    balanced load, each leg's threshold drop ``sign(i_x) V_0`` subtracted.

    Parameters
    ----------
    s : numpy.ndarray
        Leg states (1 high, 0 low).
    i_abc : tuple of float
        Phase currents (A); only their signs enter.
    V_dc, V_0 : float
        DC-link voltage and device threshold drop (V).
    """
    v = np.empty(3)
    for x in range(3):
        sign = 1.0 if i_abc[x] > 0.0 else (-1.0 if i_abc[x] < 0.0 else 0.0)
        v[x] = V_dc * s[x] - sign * V_0
    return clarke(v[0], v[1], v[2])


@nb.njit(cache=True)
def average_error(
    i_abc: tuple, t_d: float, T_s: float, V_dc: float, V_0: float
) -> tuple[float, float]:
    """Stationary-frame voltage error (V) of dead time and threshold drop averaged over a
    period, the phase currents' signs held: ``−sign(i_x) (t_d V_dc / T_s + V_0)`` per
    phase (the average-modulation model uses it).

    Parameters
    ----------
    i_abc : tuple of float
        Phase currents (A).
    t_d, T_s : float
        Dead time and period (s).
    V_dc, V_0 : float
        DC-link voltage and threshold drop (V).
    """
    e = np.empty(3)
    for x in range(3):
        sign = 1.0 if i_abc[x] > 0.0 else (-1.0 if i_abc[x] < 0.0 else 0.0)
        e[x] = -sign * (t_d * V_dc / T_s + V_0)
    return clarke(e[0], e[1], e[2])
