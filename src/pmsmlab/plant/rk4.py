"""Classical RK4 across one interval of constant stationary-frame voltage (the default
``integrator = "rk4"``), rigid or two-mass shaft, on the state record in place.

The equations are the kernel's (:mod:`pmsmlab.plant.kernel`, docs/model.md "Plant",
"Interior PMSM" and "Two-mass mechanics"): the dq currents with saliency, the bilinear coupling kept
exactly, the rotor-frame voltage ``v_dq = park(v_αβ, θ_e(t))`` re-evaluated at every stage
(so the rotation during the interval is exact to the method's order), the energy
integrals of :mod:`pmsmlab.plant.state` riding along. Scalar locals: no allocation per
call. :func:`pmsmlab.plant.kernel.integrate_interval` chooses the sub-steps.
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.plant.load_eval import load_torque


@nb.njit(cache=True, forceinline=True)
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


@nb.njit(cache=True, forceinline=True)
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


@nb.njit(cache=True, forceinline=True)
def _rhs(t, i_d, i_q, w_m, s, c, v_alpha, v_beta, T_step, p):
    """Rigid shaft: derivatives of ``[i_d, i_q, ω_m, θ_e]`` and of the energy integrals
    ``E_in, E_R, E_B, E_L``."""
    me = p.mech
    di_d, di_q, w_r, T_e, p_in, p_R = _electrical(i_d, i_q, w_m, s, c, v_alpha, v_beta, p.motor)
    T_L = load_torque(t, w_m, T_step, p.load)
    dw_m = 0.0 if me.lock else (T_e - me.B_M * w_m - T_L) / me.J_M
    return di_d, di_q, dw_m, w_r, p_in, p_R, me.B_M * w_m * w_m, T_L * w_m


@nb.njit(cache=True, forceinline=True)
def _rigid_stage(t, h, a0, a1, a2, k, s0, c0, v_alpha, v_beta, T_step, p):
    """An RK4 stage of :func:`rk4_rigid`: :func:`_rhs` at ``t + h`` and the state advanced
    by ``h k`` from ``a0, a1, a2`` (θ_e by ``h k[3]`` from its sine ``s0`` and cosine
    ``c0``)."""
    sn, cs = _sin_cos_near(s0, c0, h * k[3])
    return _rhs(
        t + h, a0 + h * k[0], a1 + h * k[1], a2 + h * k[2], sn, cs, v_alpha, v_beta, T_step, p
    )


@nb.njit(cache=True)
def rk4_rigid(s, t, h, n, v_alpha, v_beta, T_step, p):
    """``n`` RK4 steps of size ``h`` (s) from time ``t`` at constant αβ voltage, rigid
    shaft, on the state record ``s`` in place (scalar locals: no allocation per call).

    Parameters
    ----------
    s
        State record (:data:`pmsmlab.plant.state.STATE_DTYPE` scalar), read and written in place.
    t
        Start time (s).
    h
        Step (s).
    n
        Number of steps.
    v_alpha, v_beta
        Constant αβ voltage (V).
    T_step
        The load's step part at the interval's start (N m).
    p
        The packed plant record (:mod:`pmsmlab.plant.records`).
    """
    a0, a1, a2, a3 = s["i_d"], s["i_q"], s["w_m"], s["theta_e"]
    e0, e1, e2, e3 = s["E_in"], s["E_R"], s["E_B"], s["E_L"]
    for _ in range(n):
        s0 = math.sin(a3)
        c0 = math.cos(a3)
        k1 = _rhs(t, a0, a1, a2, s0, c0, v_alpha, v_beta, T_step, p)
        hh = 0.5 * h
        k2 = _rigid_stage(t, hh, a0, a1, a2, k1, s0, c0, v_alpha, v_beta, T_step, p)
        k3 = _rigid_stage(t, hh, a0, a1, a2, k2, s0, c0, v_alpha, v_beta, T_step, p)
        k4 = _rigid_stage(t, h, a0, a1, a2, k3, s0, c0, v_alpha, v_beta, T_step, p)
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


@nb.njit(cache=True, forceinline=True)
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


@nb.njit(cache=True, forceinline=True)
def _two_mass_stage(t, h, a0, a1, a2, a4, a5, k, s0, c0, v_alpha, v_beta, T_step, p):
    """An RK4 stage of :func:`rk4_two_mass`, as :func:`_rigid_stage` with the load side's
    speed ``a4`` and the shaft's twist ``a5``."""
    sn, cs = _sin_cos_near(s0, c0, h * k[3])
    return _rhs_two_mass(
        t + h,
        a0 + h * k[0],
        a1 + h * k[1],
        a2 + h * k[2],
        a4 + h * k[4],
        a5 + h * k[5],
        sn,
        cs,
        v_alpha,
        v_beta,
        T_step,
        p,
    )


@nb.njit(cache=True)
def rk4_two_mass(s, t, h, n, v_alpha, v_beta, T_step, p):
    """As :func:`rk4_rigid`, two-mass shaft (eleven integrated quantities, scalar
    locals).

    Parameters
    ----------
    s
        State record (:data:`pmsmlab.plant.state.STATE_DTYPE` scalar), read and written in place.
    t
        Start time (s).
    h
        Step (s).
    n
        Number of steps.
    v_alpha, v_beta
        Constant αβ voltage (V).
    T_step
        The load's step part at the interval's start (N m).
    p
        The packed plant record (:mod:`pmsmlab.plant.records`).
    """
    a0, a1, a2, a3 = s["i_d"], s["i_q"], s["w_m"], s["theta_e"]
    a4, a5 = s["w_L"], s["theta_sh"]
    e0, e1, e2, e3, e4 = s["E_in"], s["E_R"], s["E_B"], s["E_L"], s["E_D"]
    for _ in range(n):
        s0 = math.sin(a3)
        c0 = math.cos(a3)
        k1 = _rhs_two_mass(t, a0, a1, a2, a4, a5, s0, c0, v_alpha, v_beta, T_step, p)
        hh = 0.5 * h
        k2 = _two_mass_stage(t, hh, a0, a1, a2, a4, a5, k1, s0, c0, v_alpha, v_beta, T_step, p)
        k3 = _two_mass_stage(t, hh, a0, a1, a2, a4, a5, k2, s0, c0, v_alpha, v_beta, T_step, p)
        k4 = _two_mass_stage(t, h, a0, a1, a2, a4, a5, k3, s0, c0, v_alpha, v_beta, T_step, p)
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
def sine_integral(a: float, b: float, d) -> float:
    """``∫_a^b A sin(2π f τ + φ) dτ`` of the dynamometer record ``d`` (rad), in the product
    form ``(2A/ω) sin(ω (a+b)/2 + φ) sin(ω (b−a)/2)`` (no cancellation), ``A sin φ (b−a)``
    at ``f = 0``.

    Parameters
    ----------
    a, b : float
        Limits (s).
    d : DynamometerRecord
        ``A`` (rad/s), ``f`` (Hz), ``phi`` (rad).
    """
    if d.A == 0.0:
        return 0.0
    if d.f == 0.0:
        return d.A * math.sin(d.phi) * (b - a)
    w = 2.0 * math.pi * d.f
    return 2.0 * d.A / w * math.sin(0.5 * w * (a + b) + d.phi) * math.sin(0.5 * w * (b - a))


@nb.njit(cache=True, forceinline=True)
def _rhs_dyno(i_d, i_q, w, acc, sn, cs, v_alpha, v_beta, p):
    """Speed-imposed shaft: derivatives of ``i_d, i_q`` and of ``E_in, E_R, E_B, E_L`` (the
    dynamometer absorbs ``(T_e − B_M ω − J_M dω/dt) ω``)."""
    me = p.mech
    di_d, di_q, _, T_e, p_in, p_R = _electrical(i_d, i_q, w, sn, cs, v_alpha, v_beta, p.motor)
    return di_d, di_q, p_in, p_R, me.B_M * w * w, (T_e - me.B_M * w - me.J_M * acc) * w


@nb.njit(cache=True)
def rk4_dyno(s, t, h, n, v_alpha, v_beta, p, w_j, s_j, t_j):
    """``n`` RK4 steps of size ``h`` (s) from ``t`` at constant αβ voltage with the shaft on
    the dynamometer: the speed ``ω(τ) = w_j + s_j (τ − t_j) + A sin(2π f τ + φ)`` (the
    segment's line and ``p.dyno``'s sine) and the angle ``θ_e = θ_e(t) + n_p ∫ω`` exact at
    every stage (the line's integral by the trapezoid, exact; the sine's in closed form);
    the currents and the energy integrals by RK4; the state record ``s`` in place.

    Parameters
    ----------
    s : record
        The state, advanced in place; its ``w_m`` is the profile at the end.
    t, h : float
        Start and step (s).
    n : int
        Steps.
    v_alpha, v_beta : float
        Stationary-frame voltage (V).
    p : PlantRecord
        Parameters (``p.dyno`` the sine).
    w_j, s_j, t_j : float
        The segment's start value (rad/s), slope (rad/s²) and start time (s).
    """
    d = p.dyno
    om = 2.0 * math.pi * d.f
    n_p = p.motor.n_p
    a0, a1, th = s["i_d"], s["i_q"], s["theta_e"]
    e0, e1, e2, e3 = s["E_in"], s["E_R"], s["E_B"], s["E_L"]
    hh = 0.5 * h
    l1 = w_j + s_j * (t - t_j)
    for _ in range(n):
        tm, te = t + hh, t + h
        l2, l3 = w_j + s_j * (tm - t_j), w_j + s_j * (te - t_j)
        w1 = l1 + d.A * math.sin(om * t + d.phi)
        w2 = l2 + d.A * math.sin(om * tm + d.phi)
        w3 = l3 + d.A * math.sin(om * te + d.phi)
        acc1 = s_j + d.A * om * math.cos(om * t + d.phi)
        acc2 = s_j + d.A * om * math.cos(om * tm + d.phi)
        acc3 = s_j + d.A * om * math.cos(om * te + d.phi)
        th2 = th + n_p * (0.5 * hh * (l1 + l2) + sine_integral(t, tm, d))
        th3 = th + n_p * (0.5 * h * (l1 + l3) + sine_integral(t, te, d))
        s1, c1 = math.sin(th), math.cos(th)
        s2, c2 = math.sin(th2), math.cos(th2)
        s3, c3 = math.sin(th3), math.cos(th3)
        k1 = _rhs_dyno(a0, a1, w1, acc1, s1, c1, v_alpha, v_beta, p)
        k2 = _rhs_dyno(a0 + hh * k1[0], a1 + hh * k1[1], w2, acc2, s2, c2, v_alpha, v_beta, p)
        k3 = _rhs_dyno(a0 + hh * k2[0], a1 + hh * k2[1], w2, acc2, s2, c2, v_alpha, v_beta, p)
        k4 = _rhs_dyno(a0 + h * k3[0], a1 + h * k3[1], w3, acc3, s3, c3, v_alpha, v_beta, p)
        h6 = h / 6.0
        a0 += h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        a1 += h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        e0 += h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        e1 += h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        e2 += h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        e3 += h6 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
        th, t, l1 = th3, te, l3
        s["w_m"] = w3
    s["i_d"], s["i_q"], s["theta_e"] = a0, a1, th
    s["w_L"] = s["w_m"]
    s["E_in"], s["E_R"], s["E_B"], s["E_L"] = e0, e1, e2, e3
