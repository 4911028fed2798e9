"""The compiled plant: the SPMSM dq model integrated across one control period.

Equations (model.md, "Plant"), state ``x = [i_d, i_q, ω_m, θ_e]``::

    L_e di_d/dt = v_d − R i_d + ω_r L_e i_q
    L_e di_q/dt = v_q − R i_q − ω_r L_e i_d − k_e ω_m
    J   dω_m/dt = 1.5 k_e i_q − B_m ω_m − T_L(t, ω_m)
        dθ_e/dt = ω_r = n_p ω_m

The bilinear coupling is kept exactly. Inside each switching interval the inverter holds
a constant stationary-frame voltage; the rotor-frame voltage ``v_dq = park(v_αβ, θ_e(t))``
is re-evaluated at every stage, so the rotation during the interval is exact. Each interval
is integrated by classical RK4 on a uniform grid of ``ceil(Δt/h_max)`` sub-steps, split at
the load's step times. Four energy integrals ride along (same RK4, J)::

    E_in = ∫ 1.5 (v_d i_d + v_q i_q),   E_R = ∫ 1.5 R (i_d² + i_q²),
    E_B  = ∫ B_m ω_m²,                  E_L = ∫ T_L ω_m

so the power balance of model.md can be checked on any run.

Arrays passed in (all float64; see :func:`pack_params`):

- ``x``: ``[i_d, i_q, w_m, theta_e, E_in, E_R, E_B, E_L, pend_alpha, pend_beta]``, updated in
  place (the last two hold the αβ voltage waiting to be applied when there is a delay).
- ``p``: ``[T_s, V_dc, switched, delay, h_max, i_trip, R, L_e, J, B_m, k_e, n_p, lock,
  T_0, A, f, phi, b_1, b_2]`` — settings, motor, load.
- ``steps``: shape (2, m): load step times (s) and values (N m), ending with a +inf sentinel.
"""

from __future__ import annotations

import math
import sys
import types

import numba as nb
import numpy as np

from pmsmlab.plant import deadtime, svm, transforms
from pmsmlab.plant.svm import leg_duties, limit_to_hexagon, switching_intervals
from pmsmlab.plant.transforms import inverse_clarke, inverse_park

#: Status bits returned by :func:`period_step`.
OVERMODULATION = 4
NOT_FINITE = 8
TRIPPED = 16
BAD_COMMAND = 32  # the controller returned a non-finite voltage; nothing integrated


@nb.njit(cache=True)
def _user_load(t: float, w_m: float) -> float:
    """Placeholder for a Python callable load; the interpreted kernel swaps it in."""
    return 0.0


P_T_S, P_V_DC, P_SWITCHED, P_DELAY, P_H_MAX, P_I_TRIP = 0, 1, 2, 3, 4, 5
P_R, P_L_E, P_J, P_B_M, P_K_E, P_N_P, P_LOCK = 6, 7, 8, 9, 10, 11, 12
P_LOAD = 13  # T_0, A, f, phi, b_1, b_2
P_T_D, P_V_0 = 19, 20
N_PARAMS = 21
N_STATE = 10


def pack_params(T_s, V_dc, switched, delay, h_max, i_trip, motor_row, load_row, t_d=0.0,
                V_0=0.0) -> np.ndarray:
    """The parameter vector ``p`` of the kernel (see the module docstring)."""
    p = np.empty(N_PARAMS)
    p[:6] = T_s, V_dc, float(switched), float(delay), h_max, i_trip
    p[P_R:P_LOAD] = motor_row
    p[P_LOAD:P_T_D] = load_row
    p[P_T_D] = t_d
    p[P_V_0] = V_0
    return p


@nb.njit(cache=True)
def step_part(t: float, p: np.ndarray, steps: np.ndarray) -> float:
    """Piecewise-constant part of the load at time ``t`` (s): the last step with t_i <= t."""
    T = p[P_LOAD]
    for i in range(steps.shape[1]):
        if t >= steps[0, i]:
            T = steps[1, i]
        else:
            break
    return T


@nb.njit(cache=True)
def load_torque(t: float, w_m: float, T_step: float, p: np.ndarray) -> float:
    """Full load torque (N m) at time ``t`` (s), speed ``w_m`` (rad/s), given its step part
    ``T_step`` (N m)."""
    return (T_step + p[P_LOAD + 1] * math.sin(2.0 * math.pi * p[P_LOAD + 2] * t + p[P_LOAD + 3])
            + p[P_LOAD + 4] * w_m + p[P_LOAD + 5] * w_m * abs(w_m) + _user_load(t, w_m))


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
    cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0
                                                                     * (1.0 - d2 / 90.0))))
    return s0 * cd + c0 * sd, c0 * cd - s0 * sd


@nb.njit(cache=True, inline="always")
def _rhs(t, i_d, i_q, w_m, s, c, v_alpha, v_beta, T_step, p):
    """Right-hand side of the dq model and the energy integrands; ``s, c`` = sin, cos θ_e."""
    R, L_e, J, B_m, k_e = p[P_R], p[P_L_E], p[P_J], p[P_B_M], p[P_K_E]
    v_d = v_alpha * s - v_beta * c  # park(), eq. (4), with the trig precomputed
    v_q = v_alpha * c + v_beta * s
    w_r = p[P_N_P] * w_m
    T_L = load_torque(t, w_m, T_step, p)
    di_d = (v_d - R * i_d + w_r * L_e * i_q) / L_e
    di_q = (v_q - R * i_q - w_r * L_e * i_d - k_e * w_m) / L_e
    dw_m = 0.0 if p[P_LOCK] != 0.0 else (1.5 * k_e * i_q - B_m * w_m - T_L) / J
    p_in = 1.5 * (v_d * i_d + v_q * i_q)
    p_R = 1.5 * R * (i_d * i_d + i_q * i_q)
    return di_d, di_q, dw_m, w_r, p_in, p_R, B_m * w_m * w_m, T_L * w_m


@nb.njit(cache=True)
def _rk4(x, t, h, n, v_alpha, v_beta, T_step, p):
    """``n`` RK4 steps of size ``h`` (s) from time ``t`` at constant αβ voltage, in place."""
    for _ in range(n):
        a0, a1, a2, a3 = x[0], x[1], x[2], x[3]
        s0 = math.sin(a3)
        c0 = math.cos(a3)
        k1 = _rhs(t, a0, a1, a2, s0, c0, v_alpha, v_beta, T_step, p)
        hh = 0.5 * h
        s, c = _sin_cos_near(s0, c0, hh * k1[3])
        k2 = _rhs(t + hh, a0 + hh * k1[0], a1 + hh * k1[1], a2 + hh * k1[2], s, c,
                  v_alpha, v_beta, T_step, p)
        s, c = _sin_cos_near(s0, c0, hh * k2[3])
        k3 = _rhs(t + hh, a0 + hh * k2[0], a1 + hh * k2[1], a2 + hh * k2[2], s, c,
                  v_alpha, v_beta, T_step, p)
        s, c = _sin_cos_near(s0, c0, h * k3[3])
        k4 = _rhs(t + h, a0 + h * k3[0], a1 + h * k3[1], a2 + h * k3[2], s, c,
                  v_alpha, v_beta, T_step, p)
        h6 = h / 6.0
        for j in range(8):
            x[j] += h6 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        t += h


@nb.njit(cache=True)
def integrate_interval(x, t0, dt, v_alpha, v_beta, p, steps):
    """Integrate the plant over ``[t0, t0+dt]`` (s) at constant αβ voltage (V), in place,
    splitting at load step times inside the interval."""
    h_max = p[P_H_MAX]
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
        _rk4(x, t, span / n, n, v_alpha, v_beta, T_step, p)
        t = t_next


@nb.njit(cache=True)
def modulator_angle(theta_e: float, w_r: float, T_s: float, delay: bool) -> float:
    """Angle (rad) at which the dq command is turned into αβ: the middle of the period in
    which it is applied — ``θ_e + ω_r T_s/2``, or ``θ_e + 1.5 ω_r T_s`` with a delay."""
    return theta_e + (1.5 if delay else 0.5) * w_r * T_s


@nb.njit(cache=True)
def _log_phase_currents(fine, row, t, x):
    i_al, i_be = inverse_park(x[0], x[1], x[3])
    i_a, i_b, i_c = inverse_clarke(i_al, i_be)
    fine[row, 0] = t
    fine[row, 1] = i_a
    fine[row, 2] = i_b
    fine[row, 3] = i_c


@nb.njit(cache=True)
def _phase_currents(x):
    i_al, i_be = inverse_park(x[0], x[1], x[3])
    return inverse_clarke(i_al, i_be)


@nb.njit(cache=True)
def _switched_nonideal(x, t0, v_alpha, v_beta, T_s, V_dc, t_d, V_0, p, steps, fine, row):
    """One switched period with dead time and device drops (:mod:`pmsmlab.plant.deadtime`):
    up to 13 intervals, the current's sign read at each commanded edge from the state
    integrated up to it. Returns True if the command was limited to the hexagon."""
    duty = np.empty(3)
    limited = leg_duties(v_alpha, v_beta, V_dc, duty)
    ev_t = np.empty(6)
    ev_leg = np.empty(6, dtype=np.int64)
    ev_kind = np.empty(6, dtype=np.int64)
    n_ev = deadtime.commanded_edges(duty, T_s, ev_t, ev_leg, ev_kind)
    s = np.empty(3)
    pend_t = np.empty(3)
    pend_s = np.empty(3)
    deadtime.initial_legs(duty, s, pend_t)
    t = 0.0
    ie = 0
    r = 13 * row
    while t < T_s:
        i_abc = _phase_currents(x)
        ie = deadtime.process_events(t, ie, n_ev, ev_t, ev_leg, ev_kind, s, pend_t, pend_s,
                                     i_abc, t_d, T_s)
        t_next = deadtime.next_time(ie, n_ev, ev_t, pend_t, T_s)
        if t_next > t:
            va, vb = deadtime.leg_voltage(s, i_abc, V_dc, V_0)
            _log_phase_currents(fine, r, t0 + t, x)
            r += 1
            integrate_interval(x, t0 + t, t_next - t, va, vb, p, steps)
        t = t_next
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
    x, p, steps : numpy.ndarray
        State (advanced in place to ``t_{k+1}``), parameters, load steps (module docstring).
    fine : numpy.ndarray
        Output rows ``[t, i_a, i_b, i_c]`` at the start of each switching interval (7 rows
        per period, switched) or of the period (1 row, average), from row ``7 row`` / ``row``.
    log : numpy.ndarray
        Output row ``log[row] = [i_d, i_q, w_m, theta_e, E_in, E_R, E_B, E_L, v_d, v_q]`` at
        the sample.
    row : int
        Row of this period in ``log``.

    Returns
    -------
    i_d, i_q, w_m : float
        The next sample (A, A, rad/s).
    status : int
        OR of ``OVERMODULATION``, ``NOT_FINITE``, ``TRIPPED``, or ``BAD_COMMAND``.
    """
    T_s, V_dc = p[P_T_S], p[P_V_DC]
    delay = p[P_DELAY] != 0.0
    for j in range(8):
        log[row, j] = x[j]
    log[row, 8] = v_d
    log[row, 9] = v_q
    if not (math.isfinite(v_d) and math.isfinite(v_q)):
        return x[0], x[1], x[2], BAD_COMMAND
    t0 = k * T_s
    theta_mod = modulator_angle(x[3], p[P_N_P] * x[2], T_s, delay)
    v_alpha, v_beta = inverse_park(v_d, v_q, theta_mod)
    if delay:
        v_alpha, x[8] = x[8], v_alpha
        v_beta, x[9] = x[9], v_beta
    status = 0
    nonideal = p[P_T_D] > 0.0 or p[P_V_0] > 0.0
    if p[P_SWITCHED] != 0.0 and nonideal:
        if _switched_nonideal(x, t0, v_alpha, v_beta, T_s, V_dc, p[P_T_D], p[P_V_0], p, steps,
                              fine, row):
            status |= OVERMODULATION
    elif p[P_SWITCHED] != 0.0:
        dt = np.empty(7)
        v_ab = np.empty((7, 2))
        if switching_intervals(v_alpha, v_beta, V_dc, T_s, dt, v_ab):
            status |= OVERMODULATION
        t = t0
        for i in range(7):
            _log_phase_currents(fine, 7 * row + i, t, x)
            if dt[i] > 0.0:
                integrate_interval(x, t, dt[i], v_ab[i, 0], v_ab[i, 1], p, steps)
            t += dt[i]
    else:
        v_alpha, v_beta, limited = limit_to_hexagon(v_alpha, v_beta, V_dc)
        if limited:
            status |= OVERMODULATION
        if nonideal:
            e_al, e_be = deadtime.average_error(_phase_currents(x), p[P_T_D], T_s, V_dc,
                                                p[P_V_0])
            v_alpha += e_al
            v_beta += e_be
        _log_phase_currents(fine, row, t0, x)
        integrate_interval(x, t0, T_s, v_alpha, v_beta, p, steps)
    for j in range(4):
        if not math.isfinite(x[j]):
            status |= NOT_FINITE
    if math.sqrt(x[0] * x[0] + x[1] * x[1]) > p[P_I_TRIP]:
        status |= TRIPPED
    return x[0], x[1], x[2], status


def interpreted(user_load) -> types.SimpleNamespace:
    """The same kernel, run by the Python interpreter, with ``user_load(t, w_m)`` (N m)
    added to the load torque — for loads that are arbitrary Python callables.

    Every compiled function of this module (and of the transforms and the modulator) is
    rebuilt from its Python source with ``_user_load`` bound to the callable.
    """
    g: dict = {}
    modules = (transforms, svm, deadtime, sys.modules[__name__])
    for mod in modules:
        g.update({k: v for k, v in vars(mod).items() if not k.startswith("__")})
    for mod in modules:
        for name, obj in vars(mod).items():
            if isinstance(obj, nb.core.registry.CPUDispatcher):
                g[name] = types.FunctionType(obj.py_func.__code__, g, name)
    g["_user_load"] = lambda t, w_m: float(user_load(t, w_m))
    return types.SimpleNamespace(period_step=g["period_step"], load_torque=g["load_torque"],
                                 step_part=g["step_part"])
