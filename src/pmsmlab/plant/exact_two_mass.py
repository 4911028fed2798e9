"""The exact integrator of any motor on a two-mass shaft, for one interval of constant
stationary-frame voltage (``integrator = "exact"``): the rotor-frame closed form of
:mod:`pmsmlab.plant.exact_dq` at the step's start speed, the shaft's three states by the
three-stage Gauss–Legendre collocation and the speed change's effect on the currents
(D4)-(D5) in the same collocation.

Collocation (docs/model.md, "Two-mass mechanics"; docs/methods.md, "The exact interval
integrator"). The shaft, as :func:`pmsmlab.plant.rk4.rk4_two_mass` integrates it::

    J_M dω_M/dt = f_M = T_e − T_sh − B_M ω_M,   J_L dω_L/dt = f_L = T_sh − T_L(t, ω_L) − B_L ω_L,
    T_sh = K_sh θ_sh + D_sh (ω_M − ω_L),        dθ_sh/dt = ω_M − ω_L

and on the nodes ``u_k = c_k h``, with ``g = f_M/J_M − f_L/J_L``::

    ω_M,k = ω_M0 + (h/J_M) Σ_j A_kj f_M,j,   ω_L,k = ω_L0 + (h/J_L) Σ_j A_kj f_L,j,
    θ_sh,k = θ_sh0 + c_k h (ω_M0 − ω_L0) + h² Σ_j Ā_kj g_j,
    p_k = (n_p h²/J_M) Σ_j Ā_kj f_M,j,   ξ_k, x_k as (S1) of :mod:`pmsmlab.plant.exact_salient`,
    θ_sh(h) = θ_sh0 + h (ω_M0 − ω_L0) + h² Σ_j w_j (1 − c_j) g_j                     (M1)

and the end speeds, phase and currents as (S1). The stages by
:data:`pmsmlab.plant.exact_dq.N_PASS` fixed-point passes from the frozen speeds, each in
full; the shaft adds ``~(h ω_res)²/4`` to each pass's contraction, so the steps also keep
``h √(ω_res² + (D_sh (1/J_M + 1/J_L))²) ≤`` :data:`Z_SHAFT` (``ω_res² = K_sh (1/J_M +
1/J_L)``). Energies as (S1)'s quadrature with ``ΔE_B = h Σ w_k (B_M ω_M,k² + B_L
ω_L,k²)``, ``ΔE_L = h Σ w_k T_L,k ω_L,k``, ``ΔE_D = D_sh h Σ w_k (ω_M,k − ω_L,k)²``. A
locked rotor holds ``ω_M`` (``p = 0``); the load side stays free.

Checked in ``tests/plant/test_exact_dq.py`` (one interval against ``solve_ivp``),
``tests/plant/test_two_mass.py`` (a run against ``solve_ivp``, the power balance) and
``tests/plant/test_exact_integrator.py`` (against RK4 at a small step).
"""

from __future__ import annotations

import numba as nb

from pmsmlab.plant.collocation import A_GL, AB_GL, C1, C2, C3, W1, W2, W3
from pmsmlab.plant.exact_dq import N_PASS, Z_STEP, motor_constants, step_start
from pmsmlab.plant.exact_nodes import (
    end_currents,
    n_steps,
    node_currents,
    node_load,
    row3,
    time_load,
    torque,
)
from pmsmlab.plant.series import FASTMATH, unit, unit_small

#: Largest ``h √(ω_res² + (D_sh (1/J_M + 1/J_L))²)`` of one step (dimensionless).
Z_SHAFT = 0.05


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _forces(T_e, wM, wL, tw, t_k, T_t, me, ld):
    """``f_M, f_L`` (N m) and ``T_L`` (N m) at one node (``T_t`` the load's time part)."""
    T_sh = me.K_sh * tw + me.D_sh * (wM - wL)
    T_L = node_load(T_t, t_k, wL, ld)
    return T_e - T_sh - me.B_M * wM, T_sh - T_L - me.B_L * wL, T_L


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def two_mass_step(st, e0, t, h, v, T_step, p, mc):
    """One step of (M1) from ``st = (i_d, i_q, ω_M, θ_e, ω_L, θ_sh, E_in, E_R, E_B, E_L,
    E_D)`` over ``[t, t + h]`` with ``e0 = e^{jθ_e}``; returns the new state and
    ``e^{jθ_e}`` of the end.

    Parameters
    ----------
    st : tuple of float
        The state at ``t`` (A, A, rad/s, rad, rad/s, rad, J, J, J, J, J).
    e0 : complex
        ``e^{jθ_e}`` at ``t``.
    t, h : float
        Start and step (s).
    v : complex
        ``v_α + j v_β`` (V).
    T_step : float
        The load's step part (N m).
    p : PlantRecord
        Parameters (a two-mass shaft).
    mc : tuple
        :func:`pmsmlab.plant.exact_dq.motor_constants` of ``p.motor``.
    """
    m, me, ld = p.motor, p.mech, p.load
    i_d0, i_q0, wM0, th, wL0, tw0, e_in, e_R, e_B, e_L, e_D = st
    n_p = m.n_p
    w_r = n_p * wM0
    ex, xf, Vr, re = step_start(mc, w_r, h, e0, v, i_d0, i_q0)
    iJM = 0.0 if me.lock else 1.0 / me.J_M
    iJL = 1.0 / me.J_L
    hh = h * h
    ph = n_p * hh * iJM
    slip0 = wM0 - wL0
    t1, t2, t3 = t + C1 * h, t + C2 * h, t + C3 * h
    T1, T2, T3 = time_load(t1, T_step, ld), time_load(t2, T_step, ld), time_load(t3, T_step, ld)
    # pass 0: the frozen speeds (ξ = 0)
    wM1 = wM2 = wM3 = wM0
    wL1 = wL2 = wL3 = wL0
    tw1, tw2, tw3 = tw0 + C1 * h * slip0, tw0 + C2 * h * slip0, tw0 + C3 * h * slip0
    p1 = p2 = p3 = 0.0
    x1, x2, x3 = xf[0], xf[1], xf[2]
    fM1, fL1, TL1 = _forces(torque(mc, x1[0], x1[1]), wM1, wL1, tw1, t1, T1, me, ld)
    fM2, fL2, TL2 = _forces(torque(mc, x2[0], x2[1]), wM2, wL2, tw2, t2, T2, me, ld)
    fM3, fL3, TL3 = _forces(torque(mc, x3[0], x3[1]), wM3, wL3, tw3, t3, T3, me, ld)
    for _ in range(N_PASS):
        g1, g2, g3 = fM1 * iJM - fL1 * iJL, fM2 * iJM - fL2 * iJL, fM3 * iJM - fL3 * iJL
        wM1 = wM0 + h * iJM * row3(A_GL, 0, fM1, fM2, fM3)
        wM2 = wM0 + h * iJM * row3(A_GL, 1, fM1, fM2, fM3)
        wM3 = wM0 + h * iJM * row3(A_GL, 2, fM1, fM2, fM3)
        wL1 = wL0 + h * iJL * row3(A_GL, 0, fL1, fL2, fL3)
        wL2 = wL0 + h * iJL * row3(A_GL, 1, fL1, fL2, fL3)
        wL3 = wL0 + h * iJL * row3(A_GL, 2, fL1, fL2, fL3)
        tw1 = tw0 + C1 * h * slip0 + hh * row3(AB_GL, 0, g1, g2, g3)
        tw2 = tw0 + C2 * h * slip0 + hh * row3(AB_GL, 1, g1, g2, g3)
        tw3 = tw0 + C3 * h * slip0 + hh * row3(AB_GL, 2, g1, g2, g3)
        p1 = ph * row3(AB_GL, 0, fM1, fM2, fM3)
        p2 = ph * row3(AB_GL, 1, fM1, fM2, fM3)
        p3 = ph * row3(AB_GL, 2, fM1, fM2, fM3)
        x1, x2, x3 = node_currents(
            mc, h, ex, xf, Vr, wM1 - wM0, wM2 - wM0, wM3 - wM0, p1, p2, p3, x1, x2, x3
        )
        fM1, fL1, TL1 = _forces(torque(mc, x1[0], x1[1]), wM1, wL1, tw1, t1, T1, me, ld)
        fM2, fL2, TL2 = _forces(torque(mc, x2[0], x2[1]), wM2, wL2, tw2, t2, T2, me, ld)
        fM3, fL3, TL3 = _forces(torque(mc, x3[0], x3[1]), wM3, wL3, tw3, t3, T3, me, ld)
    # the end currents and the input power at the final stages
    i_d, i_q, q, sq = end_currents(
        mc, h, ex, xf, Vr, wM1 - wM0, wM2 - wM0, wM3 - wM0, p1, p2, p3, x1, x2, x3
    )
    g1, g2, g3 = fM1 * iJM - fL1 * iJL, fM2 * iJM - fL2 * iJL, fM3 * iJM - fL3 * iJL
    wM = wM0 + h * iJM * (W1 * fM1 + W2 * fM2 + W3 * fM3)
    wL = wL0 + h * iJL * (W1 * fL1 + W2 * fL2 + W3 * fL3)
    b1, b2, b3 = W1 * (1.0 - C1), W2 * (1.0 - C2), W3 * (1.0 - C3)
    tw = tw0 + h * slip0 + hh * (b1 * g1 + b2 * g2 + b3 * g3)
    p_end = ph * (b1 * fM1 + b2 * fM2 + b3 * fM3)
    e_in += h * q
    e_R += 1.5 * m.R * h * sq
    e_B += h * (
        W1 * (me.B_M * wM1 * wM1 + me.B_L * wL1 * wL1)
        + W2 * (me.B_M * wM2 * wM2 + me.B_L * wL2 * wL2)
        + W3 * (me.B_M * wM3 * wM3 + me.B_L * wL3 * wL3)
    )
    e_L += h * (W1 * TL1 * wL1 + W2 * TL2 * wL2 + W3 * TL3 * wL3)
    s1, s2, s3 = wM1 - wL1, wM2 - wL2, wM3 - wL3
    e_D += me.D_sh * h * (W1 * s1 * s1 + W2 * s2 * s2 + W3 * s3 * s3)
    e0 = e0 * (re * unit_small(p_end))
    return (i_d, i_q, wM, th + w_r * h + p_end, wL, tw, e_in, e_R, e_B, e_L, e_D), e0


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def two_mass_interval(s, t, span, v_alpha, v_beta, T_step, p):
    """Advance the state record ``s`` in place over ``[t, t + span]`` (s) at the constant
    stationary-frame voltage ``v_alpha, v_beta`` (V) and step load ``T_step`` (N m): any
    motor on a two-mass shaft, by (M1) on equal steps.

    Parameters
    ----------
    s : record
        ``x[0]`` of a state array (:mod:`pmsmlab.plant.state`).
    t, span : float
        Start time and length (s).
    v_alpha, v_beta : float
        Voltage held (V).
    T_step : float
        Step part of the load over the interval (N m).
    p : PlantRecord
        Parameters (``p.mech.two_mass``).
    """
    m, me = p.motor, p.mech
    st = (s["i_d"], s["i_q"], s["w_m"], s["theta_e"], s["w_L"], s["theta_sh"],
          s["E_in"], s["E_R"], s["E_B"], s["E_L"], s["E_D"])  # fmt: skip
    mc = motor_constants(m)
    w = st[2]
    f_est = 0.0
    if not me.lock:
        T_sh = me.K_sh * st[5] + me.D_sh * (w - st[4])
        f_est = abs(torque(mc, st[0], st[1]) - T_sh - me.B_M * w)
    iJ = 1.0 / me.J_M + 1.0 / me.J_L
    shaft2 = me.K_sh * iJ + (me.D_sh * iJ) ** 2
    n, h = n_steps(span, mc, m.n_p * w, f_est, 1.0 / me.J_M, shaft2 * (Z_STEP / Z_SHAFT) ** 2)
    e0 = unit(st[3])
    v = complex(v_alpha, v_beta)
    for _ in range(n):
        st, e0 = two_mass_step(st, e0, t, h, v, T_step, p, mc)
        t += h
    s["i_d"], s["i_q"], s["w_m"], s["theta_e"] = st[0], st[1], st[2], st[3]
    s["w_L"], s["theta_sh"] = st[4], st[5]
    s["E_in"], s["E_R"], s["E_B"], s["E_L"], s["E_D"] = st[6], st[7], st[8], st[9], st[10]
