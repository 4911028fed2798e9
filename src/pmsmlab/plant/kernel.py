"""The compiled plant: the dq motor and its mechanics integrated across one control period.

Equations (model.md, "Plant"; beyond.md, "Motor" and "Mechanics"), parameters in the
records of :mod:`pmsmlab.plant.records`, state in :mod:`pmsmlab.plant.state`::

    L_d di_d/dt = v_d − R i_d + ω_r L_q i_q
    L_q di_q/dt = v_q − R i_q − ω_r L_d i_d − k_e ω_M            (k_e ω_M = ω_r λ_m)
    T_e = 1.5 (k_e i_q + n_p (L_d − L_q) i_d i_q)
        dθ_e/dt = ω_r = n_p ω_M

rigid (the paper): ``J_M dω_M/dt = T_e − B_M ω_M − T_L(t, ω_M)``; two-mass::

    J_M dω_M/dt = T_e − T_sh − B_M ω_M,   J_L dω_L/dt = T_sh − T_L(t, ω_L) − B_L ω_L,
    T_sh = K_sh θ_sh + D_sh (ω_M − ω_L),  dθ_sh/dt = ω_M − ω_L

With ``L_d = L_q = L_e`` and a rigid shaft these are the paper's equations, evaluated with
the same floating-point operations as before the records (bit for bit). The bilinear
coupling is kept exactly. Inside each switching interval the inverter holds a constant
stationary-frame voltage; the rotor-frame voltage ``v_dq = park(v_αβ, θ_e(t))`` is
re-evaluated at every stage, so the rotation during the interval is exact. Each interval is
integrated by classical RK4 on a uniform grid of ``ceil(Δt/h_max)`` sub-steps, split at the
load's step times; with ``integrator = "exact"`` (``p.solver.exact``), a surface motor on a
rigid shaft is integrated by :func:`pmsmlab.plant.exact.exact_rigid` instead (closed-form
currents, Gauss collocation of the shaft; a salient motor or a two-mass shaft stays on
RK4), and the ideal switched period by :func:`pmsmlab.plant.exact.exact_period` in one
call. The energy integrals of :mod:`pmsmlab.plant.state` ride along (with either
integrator), so the power balance of model.md can be checked on any run.

The inverter (beyond.md, "Inverter"): with dead time or device drops
(:mod:`pmsmlab.plant.deadtime`) a switched period is integrated across up to 13 intervals,
each phase current's sign read at its leg's commanded edges from the state integrated up to
there; the average model subtracts the period-mean error with the signs at the sample. The
devices' on-resistance is in the motor record's ``R``. A computation delay of ``N``
periods holds the ``N`` voltages computed but not yet applied: the next in
``pend_alpha, pend_beta``, the later ones in ``queue_*_j`` (:mod:`pmsmlab.plant.state`).

Arguments of :func:`period_step`:

- ``x``: the state record array (shape (1,), :data:`pmsmlab.plant.state.STATE_DTYPE`),
  advanced in place; fields are read and written by name (``x[0]["i_d"]``), which compiles
  and also runs interpreted;
- ``p``: the :class:`pmsmlab.plant.records.PlantRecord` packed by
  :func:`pmsmlab.plant.records.pack` (compiled), or ``(record,)`` (interpreted): the kernel
  reads ``p[0].motor.R`` etc. either way;
- ``steps``: shape (2, m): load step times (s) and values (N m), ending with a +inf sentinel.
"""

from __future__ import annotations

import math
import sys
import types

import numba as nb
import numpy as np

from pmsmlab.plant import deadtime, delay, exact, svm, transforms
from pmsmlab.plant.delay import _delay_line
from pmsmlab.plant.exact import exact_period, exact_rigid
from pmsmlab.plant.svm import leg_duties, limit_to_hexagon, svm_period
from pmsmlab.plant.transforms import inverse_clarke, inverse_park

#: Status bits returned by :func:`period_step`.
OVERMODULATION = 4
NOT_FINITE = 8
TRIPPED = 16
BAD_COMMAND = 32  # the controller returned a non-finite voltage; nothing integrated


@nb.njit(cache=True)
def _user_load(t: float, w: float) -> float:
    """Placeholder for a Python callable load; the interpreted kernel swaps it in."""
    return 0.0


@nb.njit(cache=True)
def step_part(t: float, p, steps: np.ndarray) -> float:
    """Piecewise-constant part of the load at time ``t`` (s): the last step with t_i <= t.

    Parameters
    ----------
    t : float
        Time (s).
    p : PlantRecord
        Parameters (``p.load.T_0`` before the first step).
    steps : numpy.ndarray
        Shape (2, m): step times (s) and values (N m), +inf sentinel last.
    """
    T = p.load.T_0
    for i in range(steps.shape[1]):
        if t >= steps[0, i]:
            T = steps[1, i]
        else:
            break
    return T


@nb.njit(cache=True, inline="always")
def load_torque(t: float, w: float, T_step: float, ld) -> float:
    """Full load torque (N m) at time ``t`` (s) and the speed ``w`` (rad/s) of the side it
    acts on, given its step part ``T_step`` (N m) and the load record ``ld``.

    Parameters
    ----------
    t : float
        Time (s).
    w : float
        Speed of the side the load acts on (rad/s): the motor (rigid) or the load side.
    T_step : float
        Piecewise-constant part (N m), from :func:`step_part`.
    ld : LoadRecord
        Sinusoid and speed terms.
    """
    return (
        T_step
        + ld.A * math.sin(2.0 * math.pi * ld.f * t + ld.phi)
        + ld.b_1 * w
        + ld.b_2 * w * abs(w)
        + _user_load(t, w)
    )


@nb.njit(cache=True, inline="always")
def _sin_cos_near(s0: float, c0: float, d: float) -> tuple[float, float]:
    """``sin, cos`` of ``θ0 + d`` from those of ``θ0``, for a small offset ``d`` (rad).

    Taylor series of sin d and cos d to order 9/10: error below ``|d|^11/11!`` (< 1e-16
    for |d| < 0.1 rad, i.e. ω_r up to 2000 rad/s at the 50 µs sub-step); larger offsets
    fall back to the library functions.
    """
    if abs(d) > 0.1:
        return s0 * math.cos(d) + c0 * math.sin(d), c0 * math.cos(d) - s0 * math.sin(d)
    d2 = d * d
    sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0))))
    cd = 1.0 - d2 / 2.0 * (
        1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0 * (1.0 - d2 / 90.0)))
    )
    return s0 * cd + c0 * sd, c0 * cd - s0 * sd


@nb.njit(cache=True, inline="always")
def _electrical(i_d, i_q, w_m, s, c, v_alpha, v_beta, m):
    """Current derivatives (A/s), ``ω_r``, torque ``T_e`` (N m), input and copper power (W)
    of the dq motor ``m`` (a MotorRecord); ``s, c`` = sin, cos θ_e."""
    R, L_d, L_q, k_e = m.R, m.L_d, m.L_q, m.k_e
    v_d = v_alpha * s - v_beta * c  # park(), eq. (4), with the trig precomputed
    v_q = v_alpha * c + v_beta * s
    w_r = m.n_p * w_m
    di_d = (v_d - R * i_d + w_r * L_q * i_q) / L_d
    di_q = (v_q - R * i_q - w_r * L_d * i_d - k_e * w_m) / L_q
    T_e = 1.5 * k_e * i_q + 1.5 * m.n_p * (L_d - L_q) * i_d * i_q
    p_in = 1.5 * (v_d * i_d + v_q * i_q)
    p_R = 1.5 * R * (i_d * i_d + i_q * i_q)
    return di_d, di_q, w_r, T_e, p_in, p_R


@nb.njit(cache=True, inline="always")
def _rhs(t, i_d, i_q, w_m, s, c, v_alpha, v_beta, T_step, p):
    """Rigid shaft: derivatives of ``[i_d, i_q, ω_m, θ_e]`` and of the energy integrals
    ``E_in, E_R, E_B, E_L``."""
    me = p.mech
    di_d, di_q, w_r, T_e, p_in, p_R = _electrical(i_d, i_q, w_m, s, c, v_alpha, v_beta, p.motor)
    T_L = load_torque(t, w_m, T_step, p.load)
    dw_m = 0.0 if me.lock else (T_e - me.B_M * w_m - T_L) / me.J_M
    return di_d, di_q, dw_m, w_r, p_in, p_R, me.B_M * w_m * w_m, T_L * w_m


@nb.njit(cache=True)
def _rk4_rigid(s, t, h, n, v_alpha, v_beta, T_step, p):
    """``n`` RK4 steps of size ``h`` (s) from time ``t`` at constant αβ voltage, rigid
    shaft, on the state record ``s`` in place (scalar locals: no allocation per call)."""
    a0, a1, a2, a3 = s["i_d"], s["i_q"], s["w_m"], s["theta_e"]
    e0, e1, e2, e3 = s["E_in"], s["E_R"], s["E_B"], s["E_L"]
    for _ in range(n):
        s0 = math.sin(a3)
        c0 = math.cos(a3)
        k1 = _rhs(t, a0, a1, a2, s0, c0, v_alpha, v_beta, T_step, p)
        hh = 0.5 * h
        sn, cs = _sin_cos_near(s0, c0, hh * k1[3])
        k2 = _rhs(
            t + hh,
            a0 + hh * k1[0],
            a1 + hh * k1[1],
            a2 + hh * k1[2],
            sn,
            cs,
            v_alpha,
            v_beta,
            T_step,
            p,
        )
        sn, cs = _sin_cos_near(s0, c0, hh * k2[3])
        k3 = _rhs(
            t + hh,
            a0 + hh * k2[0],
            a1 + hh * k2[1],
            a2 + hh * k2[2],
            sn,
            cs,
            v_alpha,
            v_beta,
            T_step,
            p,
        )
        sn, cs = _sin_cos_near(s0, c0, h * k3[3])
        k4 = _rhs(
            t + h,
            a0 + h * k3[0],
            a1 + h * k3[1],
            a2 + h * k3[2],
            sn,
            cs,
            v_alpha,
            v_beta,
            T_step,
            p,
        )
        h6 = h / 6.0
        a0 += h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        a1 += h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        a2 += h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        a3 += h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        e0 += h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        e1 += h6 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        e2 += h6 * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
        e3 += h6 * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])
        t += h
    s["i_d"], s["i_q"], s["w_m"], s["theta_e"] = a0, a1, a2, a3
    s["E_in"], s["E_R"], s["E_B"], s["E_L"] = e0, e1, e2, e3
    s["w_L"] = a2


@nb.njit(cache=True, inline="always")
def _rhs_two_mass(t, i_d, i_q, w_m, w_L, tw, sn, cs, v_alpha, v_beta, T_step, p):
    """Two-mass shaft: derivatives of ``[i_d, i_q, ω_M, θ_e, ω_L, θ_sh]`` and of the
    energy integrals ``E_in, E_R, E_B, E_L, E_D``."""
    me = p.mech
    di_d, di_q, w_r, T_e, p_in, p_R = _electrical(i_d, i_q, w_m, sn, cs, v_alpha, v_beta, p.motor)
    T_L = load_torque(t, w_L, T_step, p.load)
    slip = w_m - w_L
    T_sh = me.K_sh * tw + me.D_sh * slip
    dw_m = 0.0 if me.lock else (T_e - T_sh - me.B_M * w_m) / me.J_M
    dw_L = (T_sh - T_L - me.B_L * w_L) / me.J_L
    return (
        di_d,
        di_q,
        dw_m,
        w_r,
        dw_L,
        slip,
        p_in,
        p_R,
        me.B_M * w_m * w_m + me.B_L * w_L * w_L,
        T_L * w_L,
        me.D_sh * slip * slip,
    )


@nb.njit(cache=True)
def _rk4_two_mass(s, t, h, n, v_alpha, v_beta, T_step, p):
    """As :func:`_rk4_rigid`, two-mass shaft (eleven integrated quantities, scalar
    locals)."""
    a0, a1, a2, a3 = s["i_d"], s["i_q"], s["w_m"], s["theta_e"]
    a4, a5 = s["w_L"], s["theta_sh"]
    e0, e1, e2, e3, e4 = s["E_in"], s["E_R"], s["E_B"], s["E_L"], s["E_D"]
    for _ in range(n):
        s0 = math.sin(a3)
        c0 = math.cos(a3)
        k1 = _rhs_two_mass(t, a0, a1, a2, a4, a5, s0, c0, v_alpha, v_beta, T_step, p)
        hh = 0.5 * h
        sn, cs = _sin_cos_near(s0, c0, hh * k1[3])
        k2 = _rhs_two_mass(
            t + hh,
            a0 + hh * k1[0],
            a1 + hh * k1[1],
            a2 + hh * k1[2],
            a4 + hh * k1[4],
            a5 + hh * k1[5],
            sn,
            cs,
            v_alpha,
            v_beta,
            T_step,
            p,
        )
        sn, cs = _sin_cos_near(s0, c0, hh * k2[3])
        k3 = _rhs_two_mass(
            t + hh,
            a0 + hh * k2[0],
            a1 + hh * k2[1],
            a2 + hh * k2[2],
            a4 + hh * k2[4],
            a5 + hh * k2[5],
            sn,
            cs,
            v_alpha,
            v_beta,
            T_step,
            p,
        )
        sn, cs = _sin_cos_near(s0, c0, h * k3[3])
        k4 = _rhs_two_mass(
            t + h,
            a0 + h * k3[0],
            a1 + h * k3[1],
            a2 + h * k3[2],
            a4 + h * k3[4],
            a5 + h * k3[5],
            sn,
            cs,
            v_alpha,
            v_beta,
            T_step,
            p,
        )
        h6 = h / 6.0
        a0 += h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        a1 += h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        a2 += h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        a3 += h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        a4 += h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        a5 += h6 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        e0 += h6 * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6])
        e1 += h6 * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])
        e2 += h6 * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8])
        e3 += h6 * (k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9])
        e4 += h6 * (k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10])
        t += h
    s["i_d"], s["i_q"], s["w_m"], s["theta_e"] = a0, a1, a2, a3
    s["w_L"], s["theta_sh"] = a4, a5
    s["E_in"], s["E_R"], s["E_B"], s["E_L"], s["E_D"] = e0, e1, e2, e3, e4


@nb.njit(cache=True)
def integrate_interval(x, t0, dt, v_alpha, v_beta, p, steps):
    """Integrate the plant over ``[t0, t0+dt]`` (s) at constant αβ voltage (V), in place,
    splitting at load step times inside the interval.

    Parameters
    ----------
    x : numpy.ndarray
        State record array, advanced in place.
    t0, dt : float
        Interval start and length (s).
    v_alpha, v_beta : float
        Stationary-frame voltage held over the interval (V).
    p : PlantRecord
        Parameters (unpacked: ``pack(record)[0]`` compiled, the record interpreted).
    steps : numpy.ndarray
        Load steps.
    """
    s = x[0]
    h_max = p.solver.h_max
    t = t0
    t_end = t0 + dt
    while t_end - t > 1e-15:
        t_next = t_end
        for i in range(steps.shape[1]):
            if t < steps[0, i] < t_end:
                t_next = steps[0, i]
                break
        span = t_next - t
        n = max(1, int(math.ceil(span / h_max - 1e-9)))
        T_step = step_part(0.5 * (t + t_next), p, steps)
        if p.mech.two_mass:
            _rk4_two_mass(s, t, span / n, n, v_alpha, v_beta, T_step, p)
        elif p.solver.exact and p.motor.L_d == p.motor.L_q:  # plant/exact.py; else RK4
            exact_rigid(s, t, span, v_alpha, v_beta, T_step, p)
        else:
            _rk4_rigid(s, t, span / n, n, v_alpha, v_beta, T_step, p)
        t = t_next


@nb.njit(cache=True)
def modulator_angle(theta_e: float, w_r: float, T_s: float, n_delay: int) -> float:
    """Angle (rad) at which the dq command is turned into αβ: the middle of the period in
    which it is applied, ``θ_e + (N_delay + 1/2) ω_r T_s`` (beyond.md, "Computation
    delay").

    Parameters
    ----------
    theta_e : float
        Electrical angle at the sample (rad).
    w_r : float
        Electrical speed (rad/s).
    T_s : float
        Period (s).
    n_delay : int
        Computation delay in whole periods.
    """
    return theta_e + (n_delay + 0.5) * w_r * T_s


@nb.njit(cache=True)
def _log_phase_currents(fine, row, t, s):
    i_al, i_be = inverse_park(s["i_d"], s["i_q"], s["theta_e"])
    i_a, i_b, i_c = inverse_clarke(i_al, i_be)
    fine[row, 0] = t
    fine[row, 1] = i_a
    fine[row, 2] = i_b
    fine[row, 3] = i_c


@nb.njit(cache=True)
def _phase_currents(s):
    """Phase currents ``i_a, i_b, i_c`` (A) of the state record ``s``."""
    i_al, i_be = inverse_park(s["i_d"], s["i_q"], s["theta_e"])
    return inverse_clarke(i_al, i_be)


@nb.njit(cache=True)
def _with_average_error(s, v_alpha, v_beta, inv):
    """The average model's αβ voltage (V) less the period-mean dead-time and threshold error,
    with the phase currents' signs at the sample (:func:`deadtime.average_error`)."""
    e_al, e_be = deadtime.average_error(_phase_currents(s), inv.t_d, inv.T_s, inv.V_dc, inv.V_0)
    return v_alpha + e_al, v_beta + e_be


@nb.njit(cache=True)
def _switched_nonideal(x, t0, v_alpha, v_beta, p, steps, fine, row):
    """One switched period with dead time and device drops (:mod:`pmsmlab.plant.deadtime`):
    up to 13 intervals, each phase current's sign read at its leg's commanded edges from the
    state integrated up to there; ``fine`` gets one row per interval from ``13 row``.
    Returns True if the command was limited to the hexagon."""
    inv = p.inverter
    T_s, V_dc = inv.T_s, inv.V_dc
    s_x = x[0]
    duty = np.empty(3)
    limited = leg_duties(v_alpha, v_beta, V_dc, duty)
    ev_t = np.empty(6)
    ev_leg = np.empty(6, dtype=np.int64)
    ev_kind = np.empty(6, dtype=np.int64)
    n_ev = deadtime.commanded_edges(duty, T_s, ev_t, ev_leg, ev_kind)
    legs = np.empty(3)
    pend_t = np.empty(3)
    pend_s = np.empty(3)
    deadtime.initial_legs(duty, legs, pend_t)
    t = 0.0
    ie = 0
    r = 13 * row
    while t < T_s:
        i_abc = _phase_currents(s_x)
        ie = deadtime.process_events(
            t, ie, n_ev, ev_t, ev_leg, ev_kind, legs, pend_t, pend_s, i_abc, inv.t_d, T_s
        )
        t_next = deadtime.next_time(ie, n_ev, ev_t, pend_t, T_s)
        if t_next > t:
            va, vb = deadtime.leg_voltage(legs, i_abc, V_dc, inv.V_0)
            _log_phase_currents(fine, r, t0 + t, s_x)
            r += 1
            integrate_interval(x, t0 + t, t_next - t, va, vb, p, steps)
        t = t_next
    return limited


@nb.njit(cache=True, inline="always")
def _switched_ideal(x, t0, v_alpha, v_beta, p, steps, fine, row):
    """One switched period of the ideal bridge: the seven SVM intervals, each integrated by
    :func:`integrate_interval` after its phase-current row; with ``integrator = "exact"`` on
    a surface motor and a rigid shaft the whole period by
    :func:`pmsmlab.plant.exact.exact_period`. Returns True if the command was limited to
    the hexagon. Inlined into :func:`period_step` (a call costs ~5 % of the run)."""
    limited, edges, v_a, v_b = svm_period(v_alpha, v_beta, p.inverter.V_dc, p.inverter.T_s)
    if p.solver.exact and p.motor.L_d == p.motor.L_q and not p.mech.two_mass:
        exact_period(x, t0, edges, v_a, v_b, p, steps, fine, row)
    else:
        s = x[0]
        t = t0
        for i in range(7):
            dt = edges[i + 1] - edges[i]
            _log_phase_currents(fine, 7 * row + i, t, s)
            if dt > 0.0:
                integrate_interval(x, t, dt, v_a[i], v_b[i], p, steps)
            t += dt
    return limited


@nb.njit(cache=True)
def period_step(k, v_d, v_q, x, p, steps, fine, log, row):
    """Advance the plant by one control period from sample ``k``.

    Parameters
    ----------
    k : int
        Sample index; ``t_k = k T_s``.
    v_d, v_q : float
        Controller output at sample k (V).
    x : numpy.ndarray
        State record array (module docstring), advanced in place to ``t_{k+1}``.
    p : numpy.ndarray or tuple
        Parameters: ``records.pack(record)``, or ``(record,)`` when interpreted.
    steps : numpy.ndarray
        Load steps (module docstring).
    fine : numpy.ndarray
        Output rows ``[t, i_a, i_b, i_c]`` at the start of each switching interval (7 rows
        per period, switched) or of the period (1 row, average), from row ``7 row`` / ``row``.
    log : numpy.ndarray
        State records, one per sample: ``log[row]`` gets the state at the sample with the
        command ``v_d, v_q``.
    row : int
        Row of this period in ``log``.

    Returns
    -------
    i_d, i_q, w_m : float
        The next sample (A, A, rad/s).
    status : int
        OR of ``OVERMODULATION``, ``NOT_FINITE``, ``TRIPPED``, or ``BAD_COMMAND``.
    """
    s = x[0]
    p = p[0]
    inv = p.inverter
    T_s = inv.T_s
    s["v_d"] = v_d
    s["v_q"] = v_q
    log[row] = s
    if not (math.isfinite(v_d) and math.isfinite(v_q)):
        return s["i_d"], s["i_q"], s["w_m"], BAD_COMMAND
    t0 = k * T_s
    theta_mod = modulator_angle(s["theta_e"], p.motor.n_p * s["w_m"], T_s, inv.n_delay)
    v_alpha, v_beta = inverse_park(v_d, v_q, theta_mod)
    if inv.n_delay > 0:
        v_alpha, v_beta = _delay_line(s, v_alpha, v_beta, inv.n_delay)
    status = 0
    if inv.switched and inv.nonideal:
        if _switched_nonideal(x, t0, v_alpha, v_beta, p, steps, fine, row):
            status |= OVERMODULATION
    elif inv.switched:  # the paper's bridge, inline (a call here costs ~5 % of the run)
        if _switched_ideal(x, t0, v_alpha, v_beta, p, steps, fine, row):
            status |= OVERMODULATION
    else:
        v_alpha, v_beta, limited = limit_to_hexagon(v_alpha, v_beta, inv.V_dc)
        if limited:
            status |= OVERMODULATION
        if inv.nonideal:
            v_alpha, v_beta = _with_average_error(s, v_alpha, v_beta, inv)
        _log_phase_currents(fine, row, t0, s)
        integrate_interval(x, t0, T_s, v_alpha, v_beta, p, steps)
    if not (
        math.isfinite(s["i_d"])
        and math.isfinite(s["i_q"])
        and math.isfinite(s["w_m"])
        and math.isfinite(s["theta_e"])
        and math.isfinite(s["w_L"])
        and math.isfinite(s["theta_sh"])
    ):
        status |= NOT_FINITE
    if math.sqrt(s["i_d"] * s["i_d"] + s["i_q"] * s["i_q"]) > p.solver.i_trip:
        status |= TRIPPED
    return s["i_d"], s["i_q"], s["w_m"], status


def specialized(x, p, steps, fine, log):
    """:func:`period_step` compiled for the types of these arguments, as a callable that
    skips numba's per-call dispatch.

    The dispatcher types every argument on every call (for a record array about 80 ns, for
    a nested tuple 4 µs, against 2 µs for the period's integration), so the engine resolves
    the overload once per run and calls its entry point. Call it with arguments of exactly
    these types (the engine's ``k, row`` are ints, ``v_d, v_q`` floats, ``p`` packed).

    Parameters
    ----------
    x, p, steps, fine, log
        As for :func:`period_step`.
    """
    arrays = (x, p, steps, fine, log)
    key = tuple((a.dtype, a.ndim, a.flags.c_contiguous) for a in arrays)
    entry = _ENTRIES.get(key)
    if entry is None:  # nb.typeof of a record array takes ~0.2 ms: once per layout
        sig = tuple(nb.typeof(a) for a in (0, 0.0, 0.0, *arrays, 0))
        if sig not in period_step.overloads:
            period_step.compile(sig)
        entry = _ENTRIES[key] = period_step.overloads[sig].entry_point
    return entry


#: Entry points of :func:`period_step` by the arrays' (dtype, ndim, C-contiguous).
_ENTRIES: dict = {}


def interpreted(user_load) -> types.SimpleNamespace:
    """The same kernel, run by the Python interpreter, with ``user_load(t, w_m)`` (N m)
    added to the load torque — for loads that are arbitrary Python callables.

    Every compiled function of this module (and of the transforms, the modulator, the
    dead-time model and the delay line) is rebuilt from its Python source with
    ``_user_load`` bound to the callable.

    Parameters
    ----------
    user_load : callable
        ``user_load(t, w_m) -> T_L`` (N m) added to the load.
    """
    g: dict = {}
    modules = (transforms, svm, deadtime, delay, exact, sys.modules[__name__])
    for mod in modules:
        g.update({k: v for k, v in vars(mod).items() if not k.startswith("__")})
    for mod in modules:
        for name, obj in vars(mod).items():
            if isinstance(obj, nb.core.registry.CPUDispatcher):
                g[name] = types.FunctionType(obj.py_func.__code__, g, name)
    g["_user_load"] = lambda t, w_m: float(user_load(t, w_m))
    return types.SimpleNamespace(
        period_step=g["period_step"], load_torque=g["load_torque"], step_part=g["step_part"]
    )
