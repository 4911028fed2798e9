"""The exact integrator on the dynamometer (``integrator = "exact"`` with a speed-imposed
shaft, :mod:`pmsmlab.plant.dynamometer`): any motor, one interval of constant
stationary-frame voltage within one segment of the speed profile, by the rotor-frame
closed form of :mod:`pmsmlab.plant.exact_dq` at the step's start speed and the speed
change's effect on the currents (D4)-(D5) on the three Gauss nodes.

Collocation (docs/methods.md, "The exact integrator on the dynamometer"). The speed is
the profile, ``ω(τ) = w_j + s_j (τ − t_j) + A sin(2π f τ + φ)``, known at every instant:
on a step ``[t, t + h]`` from ``ω_0 = ω(t)`` the speed change and its phase are, exactly,

    δω(u) = s_j u + A (sin(2π f (t + u) + φ) − sin(2π f t + φ)),
    p(u) = n_p (½ s_j u² + ∫_t^{t+u} A sin(2π f τ + φ) dτ − A sin(2π f t + φ) u)   (Y1)

(the sine's parts from ``e^{j(2π f t + φ)}`` once per step and ``1 − cos x``,
``sin x − x`` of ``x = 2π f u`` by their series, no cancellation: one trigonometric pair
per step for the nodes and the end).
With ``δω_k, p_k`` of (Y1) at the nodes ``u_k = c_k h`` the currents are (D5)::

    ξ_k = h Σ_j A_kj e^{A_0 (u_k − u_j)} F_j,   x_k = x_f(u_k) + ξ_k,
    x(h) = x_f(h) + h Σ_j w_j e^{A_0 (h − u_j)} F_j,   θ_e(h) = θ_0 + ω_r0 h + p(h)   (Y2)

(``F_j`` of (D4) at ``x_j, δω_j, p_j``): the only unknowns are the node currents, found
by :data:`pmsmlab.plant.exact_dq.N_PASS` fixed-point passes from ``ξ = 0``, each
contracting by ``~ h n_p max|δω| (L_q/L_d + L_d/L_q)/2`` (the speed change is the
profile's, not solved for). At a constant speed ``F = 0`` and (D2) is the whole solution
(no pass). The node currents ``x_k`` are the collocation's stage values, of stage order
3 in the speed change's correction ``ξ``; the end state is of order 6.
The energy integrals by the Gauss quadrature on the nodes: ``ΔE_in = 1.5 h Σ w_k (v_d i_d
+ v_q i_q)_k``, ``ΔE_R = 1.5 R h Σ w_k |x_k|²``, ``ΔE_B = B_M h Σ w_k ω_k²`` and what the
dynamometer absorbs, ``ΔE_L = h Σ w_k (T_e,k − B_M ω_k − J_M ω̇_k) ω_k``.

Steps: each call is split into equal steps with ``h ρ ≤ Z_STEP``, ``ρ² = max(a_d, a_q)²
+ ω_r0² + (2π f)²`` (the sine resolved as the currents are) and ``½ n_p |ω̇|_max h² ≤
P_STEP`` (:func:`pmsmlab.plant.exact_nodes.n_steps` with ``|s_j| + |A| 2π f`` as the
acceleration's bound).

Checked in ``tests/plant/test_exact_dyno.py`` (against ``solve_ivp``, against RK4 at a
small step, the power balance).
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.plant.collocation import C1, C2, C3, W1, W2, W3
from pmsmlab.plant.exact import load_state, store_state
from pmsmlab.plant.exact_dq import N_PASS, motor_constants, step_start
from pmsmlab.plant.exact_nodes import (
    end_currents,
    n_steps,
    node_currents,
    torque,
)
from pmsmlab.plant.series import (
    F2,
    F3,
    F4,
    F5,
    F6,
    F7,
    F8,
    F9,
    F10,
    F11,
    F12,
    FASTMATH,
    unit,
    unit_small,
)

#: Taylor coefficients ``1/k!`` of :func:`one_minus_cos_sin` beyond those of
#: :mod:`pmsmlab.plant.series`.
_T13, _T14, _T15 = (1.0 / math.factorial(k) for k in (13, 14, 15))


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def one_minus_cos_sin(x: float):
    """``(1 − cos x, sin x − x)`` without cancellation: the series to ``x^14`` and
    ``x^15`` for ``|x| ≤ 0.5`` (error below ``x^16/16!``, 6e-18 of the first term), the
    library beyond.

    Parameters
    ----------
    x : float
        Angle (rad).
    """
    if abs(x) > 0.5:
        s = math.sin(0.5 * x)
        return 2.0 * s * s, math.sin(x) - x
    y = x * x
    c = y * (F2 - y * (F4 - y * (F6 - y * (F8 - y * (F10 - y * (F12 - y * _T14))))))
    s = -x * y * (F3 - y * (F5 - y * (F7 - y * (F9 - y * (F11 - y * (_T13 - y * _T15))))))
    return c, s


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _sine_change(E: complex, A: float, om: float, u: float):
    """The sine's part of (Y1) at ``u`` (s) from the step's start, ``E = e^{jψ_0}``,
    ``ψ_0 = 2π f t + φ``, ``x = 2π f u``: the speed change ``A (sin(ψ_0 + x) − sin ψ_0)
    = A (cos ψ_0 sin x − sin ψ_0 (1 − cos x))`` (rad/s), the acceleration ``A 2π f cos(ψ_0
    + x)`` (rad/s²) and the phase's part ``∫_0^u A (sin(ψ_0 + 2π f r) − sin ψ_0) dr =
    (A/2π f) (cos ψ_0 (1 − cos x) + sin ψ_0 (sin x − x))`` (rad s⁻¹ s: times ``n_p``
    the phase), one trigonometric pair per step (``E``) for all nodes."""
    x = om * u
    c, s = one_minus_cos_sin(x)
    sx = x + s
    dw = A * (E.real * sx - E.imag * c)
    acc = A * om * (E.real * (1.0 - c) - E.imag * sx)
    ph = (A / om) * (E.real * c + E.imag * s)
    return dw, acc, ph


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _node(u: float, w0: float, s_j: float, E: complex, d, om: float, n_p: float):
    """Speed (rad/s), acceleration (rad/s²) and phase ``p(u)`` of (Y1) (rad) at ``u`` (s)
    from the step's start at the speed ``w0``, the segment's slope ``s_j``."""
    w = w0 + s_j * u
    acc = s_j
    ph = 0.5 * s_j * u * u
    if d.A != 0.0 and om != 0.0:  # a sine of f = 0 is a constant: no change
        dw, da, dp = _sine_change(E, d.A, om, u)
        w += dw
        acc += da
        ph += dp
    return w, acc, n_p * ph


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def dyno_step(st, e0, t, h, v, p, mc, w_j, s_j, t_j):
    """One step of (Y1)-(Y2) from the state ``st = (i_d, i_q, ω_m, θ_e, E_in, E_R, E_B,
    E_L)`` over ``[t, t + h]`` with ``e0 = e^{jθ_e}``; returns the new state (its speed
    the profile's at ``t + h``) and ``e^{jθ_e}`` of the end.

    Parameters
    ----------
    st : tuple of float
        The state at ``t`` (A, A, rad/s, rad, J, J, J, J); its speed is not read (the
        profile's is).
    e0 : complex
        ``e^{jθ_e}`` at ``t``.
    t, h : float
        Start and step (s).
    v : complex
        ``v_α + j v_β`` (V).
    p : PlantRecord
        Parameters (``p.dyno`` the sine).
    mc : tuple
        :func:`pmsmlab.plant.exact_dq.motor_constants` of ``p.motor``.
    w_j, s_j, t_j : float
        The segment's start value (rad/s), slope (rad/s²) and start time (s).
    """
    m, me, d = p.motor, p.mech, p.dyno
    i_d0, i_q0, _w, th, e_in, e_R, e_B, e_L = st
    n_p, B_M, J = m.n_p, me.B_M, me.J_M
    om = 2.0 * math.pi * d.f
    E = unit(om * t + d.phi)
    w0 = w_j + s_j * (t - t_j) + d.A * E.imag
    w_r = n_p * w0
    ex, xf, Vr, re = step_start(mc, w_r, h, e0, v, i_d0, i_q0)
    w1, a1, p1 = _node(C1 * h, w0, s_j, E, d, om, n_p)
    w2, a2, p2 = _node(C2 * h, w0, s_j, E, d, om, n_p)
    w3, a3, p3 = _node(C3 * h, w0, s_j, E, d, om, n_p)
    x1, x2, x3 = xf[0], xf[1], xf[2]
    for _ in range(N_PASS if s_j != 0.0 or d.A != 0.0 else 0):  # constant speed: F = 0
        x1, x2, x3 = node_currents(
            mc, h, ex, xf, Vr, w1 - w0, w2 - w0, w3 - w0, p1, p2, p3, x1, x2, x3
        )
    i_d, i_q, q, sq = end_currents(
        mc, h, ex, xf, Vr, w1 - w0, w2 - w0, w3 - w0, p1, p2, p3, x1, x2, x3
    )
    w_end, _, p_end = _node(h, w0, s_j, E, d, om, n_p)
    e_in += h * q
    e_R += 1.5 * m.R * h * sq
    e_B += B_M * h * (W1 * w1 * w1 + W2 * w2 * w2 + W3 * w3 * w3)
    T1 = torque(mc, x1[0], x1[1]) - B_M * w1 - J * a1  # what the dynamometer holds
    T2 = torque(mc, x2[0], x2[1]) - B_M * w2 - J * a2
    T3 = torque(mc, x3[0], x3[1]) - B_M * w3 - J * a3
    e_L += h * (W1 * T1 * w1 + W2 * T2 * w2 + W3 * T3 * w3)
    e0 = e0 * (re * unit_small(p_end))
    return (i_d, i_q, w_end, th + w_r * h + p_end, e_in, e_R, e_B, e_L), e0


@nb.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def dyno_interval(s, t, span, v_alpha, v_beta, p, w_j, s_j, t_j):
    """Advance the state record ``s`` in place over ``[t, t + span]`` (s), within one
    segment of the profile, at the constant stationary-frame voltage ``v_alpha, v_beta``
    (V), by (Y1)-(Y2) on equal steps; its ``w_m`` and ``w_L`` end at the profile's speed.

    Parameters
    ----------
    s : record
        ``x[0]`` of a state array (:mod:`pmsmlab.plant.state`).
    t, span : float
        Start time and length (s).
    v_alpha, v_beta : float
        Voltage held (V).
    p : PlantRecord
        Parameters (``p.dyno`` on).
    w_j, s_j, t_j : float
        The segment's start value (rad/s), slope (rad/s²) and start time (s).
    """
    m, d = p.motor, p.dyno
    st = load_state(s)
    mc = motor_constants(m)
    om = 2.0 * math.pi * d.f
    w0 = w_j + s_j * (t - t_j) + d.A * math.sin(om * t + d.phi)
    acc_max = abs(s_j) + abs(d.A) * om
    n, h = n_steps(span, mc, m.n_p * w0, acc_max, 1.0, om * om)
    e0 = unit(st[3])
    v = complex(v_alpha, v_beta)
    for _ in range(n):
        st, e0 = dyno_step(st, e0, t, h, v, p, mc, w_j, s_j, t_j)
        t += h
    store_state(s, st)
