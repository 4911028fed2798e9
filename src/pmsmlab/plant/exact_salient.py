"""The exact integrator of a salient motor (``L_d ≠ L_q``) on a rigid shaft, for one
interval of constant stationary-frame voltage (``integrator = "exact"``): the
rotor-frame closed form of :mod:`pmsmlab.plant.exact_dq` at the step's start speed, the
shaft by the three-stage Gauss–Legendre collocation and the speed change's effect on the
currents (D4)-(D5) carried in the same collocation.

Collocation (docs/methods.md, "The exact interval integrator"). The shaft
``J dω_M/dt = f = T_e − B_M ω_M − T_L(t, ω_M)`` with ``T_e = 1.5 (k_e i_q + n_p (L_d −
L_q) i_d i_q)``; on the nodes ``u_k = c_k h``::

    ω_k = ω_0 + (h/J) Σ_j A_kj f_j,     p_k = (n_p h²/J) Σ_j Ā_kj f_j,
    ξ_k = h Σ_j A_kj e^{A_0 (u_k − u_j)} F_j,   x_k = x_f(u_k) + ξ_k,
    ω(h) = ω_0 + (h/J) Σ_j w_j f_j,     p(h) = (n_p h²/J) Σ_j w_j (1 − c_j) f_j,
    x(h) = x_f(h) + h Σ_j w_j e^{A_0 (h − u_j)} F_j,   θ_e(h) = θ_0 + ω_r0 h + p(h)   (S1)

(``A, Ā, w, c`` of :mod:`pmsmlab.plant.collocation`; ``f_j`` and ``F_j`` (D4) at the
stage values ``x_j, ω_j, p_j``). The stages are solved by fixed-point passes from the
frozen speed (``ω_k = ω_0``, ``p_k = 0``, ``ξ_k = 0``): :data:`pmsmlab.plant.exact_dq.N_PASS`
passes, each evaluating ``f`` and ``F`` in full (no linearization: the same code runs a
Python-callable load). The energy integrals of :mod:`pmsmlab.plant.state` by the Gauss
quadrature on the nodes: ``ΔE_in = 1.5 h Σ w_k (v_d i_d + v_q i_q)_k`` (the voltage at
the node's angle ``θ_0 + ω_r0 u_k + p_k``), ``ΔE_R = 1.5 R h Σ w_k |x_k|²``,
``ΔE_B = B_M h Σ w_k ω_k²``, ``ΔE_L = h Σ w_k T_L,k ω_k``.

Steps: each call is split into equal steps with ``h ρ(A_0) ≤ Z_STEP`` and the start's
speed-change phase ``½ n_p |f_0|/J h² ≤ P_STEP`` (:func:`pmsmlab.plant.exact_dq.n_steps`).
A locked rotor (``lock``) keeps ``ω_M``: then ``F = 0`` and (D2) is the whole solution.

Checked in ``tests/plant/test_exact_dq.py`` (one interval against ``solve_ivp``),
``tests/plant/test_ipmsm.py`` (runs against an independent flux model, the power balance) and
``tests/plant/test_exact_integrator.py`` (against RK4 at a small step).
"""

from __future__ import annotations

import numba as nb

from pmsmlab.plant.collocation import A_GL, AB_GL, C1, C2, C3, W1, W2, W3
from pmsmlab.plant.exact import load_state, store_state
from pmsmlab.plant.exact_dq import N_PASS, motor_constants, step_start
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


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def salient_step(st, e0, t, h, v, T_step, p, mc):
    """One step of (S1) from the state ``st = (i_d, i_q, ω_m, θ_e, E_in, E_R, E_B, E_L)``
    over ``[t, t + h]`` with ``e0 = e^{jθ_e}``; returns the new state and ``e^{jθ_e}`` of
    the end.

    Parameters
    ----------
    st : tuple of float
        The state at ``t`` (A, A, rad/s, rad, J, J, J, J).
    e0 : complex
        ``e^{jθ_e}`` at ``t``.
    t, h : float
        Start and step (s).
    v : complex
        ``v_α + j v_β`` (V).
    T_step : float
        The load's step part (N m).
    p : PlantRecord
        Parameters.
    mc : tuple
        :func:`pmsmlab.plant.exact_dq.motor_constants` of ``p.motor``.
    """
    m, me, ld = p.motor, p.mech, p.load
    i_d0, i_q0, w0, th, e_in, e_R, e_B, e_L = st
    n_p, B_M = m.n_p, me.B_M
    w_r = n_p * w0
    ex, xf, Vr, re = step_start(mc, w_r, h, e0, v, i_d0, i_q0)
    hJ = 0.0 if me.lock else h / me.J_M
    ph = n_p * h * hJ
    t1, t2, t3 = t + C1 * h, t + C2 * h, t + C3 * h
    T1, T2, T3 = time_load(t1, T_step, ld), time_load(t2, T_step, ld), time_load(t3, T_step, ld)
    # pass 0: the frozen speed (ξ = 0)
    w1 = w2 = w3 = w0
    p1 = p2 = p3 = 0.0
    x1, x2, x3 = xf[0], xf[1], xf[2]
    TL1 = node_load(T1, t1, w0, ld)
    TL2 = node_load(T2, t2, w0, ld)
    TL3 = node_load(T3, t3, w0, ld)
    f1 = torque(mc, x1[0], x1[1]) - B_M * w0 - TL1
    f2 = torque(mc, x2[0], x2[1]) - B_M * w0 - TL2
    f3 = torque(mc, x3[0], x3[1]) - B_M * w0 - TL3
    for _ in range(0 if me.lock else N_PASS):
        w1 = w0 + hJ * row3(A_GL, 0, f1, f2, f3)
        w2 = w0 + hJ * row3(A_GL, 1, f1, f2, f3)
        w3 = w0 + hJ * row3(A_GL, 2, f1, f2, f3)
        p1 = ph * row3(AB_GL, 0, f1, f2, f3)
        p2 = ph * row3(AB_GL, 1, f1, f2, f3)
        p3 = ph * row3(AB_GL, 2, f1, f2, f3)
        x1, x2, x3 = node_currents(
            mc, h, ex, xf, Vr, w1 - w0, w2 - w0, w3 - w0, p1, p2, p3, x1, x2, x3
        )
        TL1 = node_load(T1, t1, w1, ld)
        TL2 = node_load(T2, t2, w2, ld)
        TL3 = node_load(T3, t3, w3, ld)
        f1 = torque(mc, x1[0], x1[1]) - B_M * w1 - TL1
        f2 = torque(mc, x2[0], x2[1]) - B_M * w2 - TL2
        f3 = torque(mc, x3[0], x3[1]) - B_M * w3 - TL3
    # the end currents and the input power at the final stages
    i_d, i_q, q, sq = end_currents(
        mc, h, ex, xf, Vr, w1 - w0, w2 - w0, w3 - w0, p1, p2, p3, x1, x2, x3
    )
    w_end = w0 + hJ * (W1 * f1 + W2 * f2 + W3 * f3)
    p_end = ph * (W1 * (1.0 - C1) * f1 + W2 * (1.0 - C2) * f2 + W3 * (1.0 - C3) * f3)
    e_in += h * q
    e_R += 1.5 * m.R * h * sq
    e_B += B_M * h * (W1 * w1 * w1 + W2 * w2 * w2 + W3 * w3 * w3)
    e_L += h * (W1 * TL1 * w1 + W2 * TL2 * w2 + W3 * TL3 * w3)
    e0 = e0 * (re * unit_small(p_end))
    return (i_d, i_q, w_end, th + w_r * h + p_end, e_in, e_R, e_B, e_L), e0


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def salient_interval(s, t, span, v_alpha, v_beta, T_step, p):
    """Advance the state record ``s`` in place over ``[t, t + span]`` (s) at the constant
    stationary-frame voltage ``v_alpha, v_beta`` (V) and step load ``T_step`` (N m): any
    motor on a rigid shaft, by (S1) on equal steps.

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
        Parameters (a rigid shaft: ``p.mech.two_mass`` false).
    """
    m, me, ld = p.motor, p.mech, p.load
    st = load_state(s)
    mc = motor_constants(m)
    w = st[2]
    f_est = 0.0
    if not me.lock:
        f_est = abs(
            torque(mc, st[0], st[1]) - me.B_M * w - T_step - ld.b_1 * w - ld.b_2 * w * abs(w)
        ) + abs(ld.A)
    n, h = n_steps(span, mc, m.n_p * w, f_est, 1.0 / me.J_M, 0.0)
    e0 = unit(st[3])
    v = complex(v_alpha, v_beta)
    for _ in range(n):
        st, e0 = salient_step(st, e0, t, h, v, T_step, p, mc)
        t += h
    store_state(s, st)
