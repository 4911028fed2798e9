"""The node work of the rotor-frame collocations (:mod:`pmsmlab.plant.exact_salient`,
:mod:`pmsmlab.plant.exact_two_mass`, :mod:`pmsmlab.plant.exact_dyno`) on the closed form of
:mod:`pmsmlab.plant.exact_dq`: the forcing ``F`` of the speed change (D4) at a node, the
correction ``ξ`` of (D5) at the nodes and the end, one pass of the node currents and the
end currents, the torque, the load at a node, and the steps of a call. Equation numbers are
those of :mod:`pmsmlab.plant.exact_dq`.
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.plant.collocation import A_GL, W1, W2, W3
from pmsmlab.plant.exact_dq import N_STEP_MAX, P_STEP, Z_STEP, mv
from pmsmlab.plant.load_eval import _user_load
from pmsmlab.plant.series import F2, F3, F4, F5, FASTMATH

#: ``(h ρ)²`` below which a call is one step (the bound with a ``1e-9`` slack, squared).
_ONE_STEP = (Z_STEP * (1.0 + 1e-9)) ** 2


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def forcing(mc, dw: float, i_d: float, i_q: float, dv: complex):
    """``F`` of (D4) (A/s) at one node: speed change ``dw = ω_M − ω_M0`` (rad/s), the
    currents (A) and ``dv = Δv_q − j Δv_d`` (V).

    Parameters
    ----------
    mc : tuple
        :func:`motor_constants`.
    dw, i_d, i_q : float
        Speed change (rad/s) and currents (A) at the node.
    dv : complex
        The voltage change of the speed change's phase (V).
    """
    dwr = mc[5] * dw
    F_d = dwr * mc[10] * i_q - dv.imag * mc[6]
    F_q = -dwr * mc[11] * i_d + (dv.real - mc[4] * dw) * mc[7]
    return F_d, F_q


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def torque(mc, i_d: float, i_q: float) -> float:
    """``T_e = 1.5 (k_e i_q + n_p (L_d − L_q) i_d i_q)`` (N m), the kernel's form.

    Parameters
    ----------
    mc : tuple
        :func:`motor_constants`.
    i_d, i_q : float
        Currents (A).
    """
    return 1.5 * mc[4] * i_q + 1.5 * mc[5] * (mc[1] - mc[2]) * i_d * i_q


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def n_steps(span: float, mc, w_r: float, f_est: float, iJ: float, extra2: float):
    """Steps of a call: ``h ρ ≤ Z_STEP`` with ``ρ² = max(a_d, a_q)² + ω_r² + extra2``
    and ``½ n_p f_est/J h² ≤ P_STEP``; returns ``(n, h)``.

    Parameters
    ----------
    span : float
        Interval (s).
    mc : tuple
        :func:`motor_constants`.
    w_r : float
        Electrical speed at the start (rad/s).
    f_est : float
        Estimated magnitude of the motor side's force (N m).
    iJ : float
        ``1/J`` of the motor side (1/(kg m²)).
    extra2 : float
        Another rate squared (1/s²), e.g. the shaft's.
    """
    a = max(mc[8], mc[9])
    rate2 = a * a + w_r * w_r + extra2
    rate2 = max(rate2, 0.5 * mc[5] * f_est * iJ * (Z_STEP * Z_STEP / P_STEP))
    if span * span * rate2 <= _ONE_STEP:  # one step: no square root, no division
        return 1, span
    steps = span * math.sqrt(rate2) * (1.0 / Z_STEP)
    n = max(1, int(math.ceil(steps - 1e-9))) if steps < N_STEP_MAX else N_STEP_MAX
    return n, span / n


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _acc(e, c: float, F_d: float, F_q: float, x0: float, x1: float):
    """``(x0, x1) + c e (F_d, F_q)``."""
    y0, y1 = mv(e, F_d, F_q)
    return x0 + c * y0, x1 + c * y1


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def correction_nodes(h: float, ex, F1, F2, F3):
    """``ξ_k`` of (D5) at the three nodes (A) from the forcings ``F_j = (F_d, F_q)``
    (A/s) and the exponentials ``ex`` of :func:`step_exponentials`.

    Parameters
    ----------
    h : float
        Step (s).
    ex : tuple
        :func:`step_exponentials`.
    F1, F2, F3 : tuple of float
        ``F`` of (D4) at the nodes.
    """
    _, _, _, _, Ep, Em, Ep2, Em2 = ex
    # row k: A_k1 e^{A0(u_k − u_1)} F_1 + A_k2 e^{A0(u_k − u_2)} F_2 + A_k3 e^{A0(u_k − u_3)} F_3
    a = h * A_GL[0, 0]
    x0, x1 = a * F1[0], a * F1[1]
    x0, x1 = _acc(Em, h * A_GL[0, 1], F2[0], F2[1], x0, x1)
    x0, x1 = _acc(Em2, h * A_GL[0, 2], F3[0], F3[1], x0, x1)
    a = h * A_GL[1, 1]
    y0, y1 = a * F2[0], a * F2[1]
    y0, y1 = _acc(Ep, h * A_GL[1, 0], F1[0], F1[1], y0, y1)
    y0, y1 = _acc(Em, h * A_GL[1, 2], F3[0], F3[1], y0, y1)
    a = h * A_GL[2, 2]
    z0, z1 = a * F3[0], a * F3[1]
    z0, z1 = _acc(Ep2, h * A_GL[2, 0], F1[0], F1[1], z0, z1)
    z0, z1 = _acc(Ep, h * A_GL[2, 1], F2[0], F2[1], z0, z1)
    return (x0, x1), (y0, y1), (z0, z1)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def correction_end(h: float, ex, F1, F2, F3):
    """``ξ(h)`` of (D5) (A).

    Parameters
    ----------
    h, ex, F1, F2, F3
        As for :func:`correction_nodes`.
    """
    E1, E2, E3 = ex[0], ex[1], ex[2]
    x0, x1 = _acc(E3, h * W1, F1[0], F1[1], 0.0, 0.0)
    x0, x1 = _acc(E2, h * W2, F2[0], F2[1], x0, x1)
    return _acc(E1, h * W3, F3[0], F3[1], x0, x1)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def rot_m1(p: float) -> complex:
    """``e^{−jp} − 1`` without cancellation: the Taylor series to ``p^5`` for
    ``|p| ≤ 1e-3`` rad (error below ``p^6/720 < 2e-21``), else ``−2 sin²(p/2) − j sin p``.

    Parameters
    ----------
    p : float
        Angle (rad).
    """
    if abs(p) <= 1e-3:
        p2 = p * p
        return complex(-p2 * (F2 - p2 * F4), -p * (1.0 - p2 * (F3 - p2 * F5)))
    s = math.sin(0.5 * p)
    return complex(-2.0 * s * s, -math.sin(p))


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def node_forcing(mc, dw: float, p_k: float, Vr: complex, i_d: float, i_q: float):
    """``F`` of (D4) (A/s) and the input power ``1.5 (v_d i_d + v_q i_q)`` (W) at one
    node.

    Parameters
    ----------
    mc : tuple
        :func:`motor_constants`.
    dw, p_k : float
        The stage's speed change (rad/s, motor side) and phase (rad).
    Vr : complex
        ``V e^{−jω_r0 u}`` at the node (V).
    i_d, i_q : float
        The stage's currents (A).
    """
    dv = Vr * rot_m1(p_k)
    F = forcing(mc, dw, i_d, i_q, dv)
    v = Vr + dv  # v_q − j v_d at the node's angle
    return F, 1.5 * (v.real * i_q - v.imag * i_d)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def node_currents(mc, h: float, ex, xf, Vr, dw1, dw2, dw3, p1, p2, p3, x1, x2, x3):
    """One fixed-point pass of the collocation's currents: ``F`` of (D4) at the nodes from
    their speed changes, phases and currents, ``ξ`` of (D5), and the new node currents
    ``x_k = x_f,k + ξ_k`` (A).

    Parameters
    ----------
    mc : tuple
        :func:`motor_constants`.
    h : float
        Step (s).
    ex : tuple
        :func:`step_exponentials`.
    xf : tuple
        The free response at the three nodes and the end (A).
    Vr : tuple of complex
        ``V e^{−jω_r0 u}`` at the nodes (V).
    dw1, dw2, dw3, p1, p2, p3 : float
        The nodes' speed changes (rad/s, motor side) and phases (rad).
    x1, x2, x3 : tuple of float
        The nodes' currents of the previous pass (A).
    """
    F1 = node_forcing(mc, dw1, p1, Vr[0], x1[0], x1[1])[0]
    F2 = node_forcing(mc, dw2, p2, Vr[1], x2[0], x2[1])[0]
    F3 = node_forcing(mc, dw3, p3, Vr[2], x3[0], x3[1])[0]
    xi1, xi2, xi3 = correction_nodes(h, ex, F1, F2, F3)
    return (
        (xf[0][0] + xi1[0], xf[0][1] + xi1[1]),
        (xf[1][0] + xi2[0], xf[1][1] + xi2[1]),
        (xf[2][0] + xi3[0], xf[2][1] + xi3[1]),
    )


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def end_currents(mc, h: float, ex, xf, Vr, dw1, dw2, dw3, p1, p2, p3, x1, x2, x3):
    """The step's end currents from the final nodes, and the nodes' quadratures:
    ``(i_d, i_q, Σ W_k q_k, Σ W_k |x_k|²)`` (A, A, W, A²), ``q_k`` the input power at node
    ``k``.

    Parameters
    ----------
    mc, h, ex, xf, Vr, dw1, dw2, dw3, p1, p2, p3, x1, x2, x3
        As for :func:`node_currents` (``x_k`` the final nodes' currents).
    """
    F1, q1 = node_forcing(mc, dw1, p1, Vr[0], x1[0], x1[1])
    F2, q2 = node_forcing(mc, dw2, p2, Vr[1], x2[0], x2[1])
    F3, q3 = node_forcing(mc, dw3, p3, Vr[2], x3[0], x3[1])
    xi = correction_end(h, ex, F1, F2, F3)
    sq = (
        W1 * (x1[0] * x1[0] + x1[1] * x1[1])
        + W2 * (x2[0] * x2[0] + x2[1] * x2[1])
        + W3 * (x3[0] * x3[0] + x3[1] * x3[1])
    )
    return xf[3][0] + xi[0], xf[3][1] + xi[1], W1 * q1 + W2 * q2 + W3 * q3, sq


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def row3(M, k: int, f1: float, f2: float, f3: float) -> float:
    """``Σ_j M[k, j] f_j`` for a 3×3 collocation matrix ``M``.

    Parameters
    ----------
    M : numpy.ndarray
        ``A_GL`` or ``AB_GL`` (:mod:`pmsmlab.plant.collocation`).
    k : int
        Row.
    f1, f2, f3 : float
        The node values.
    """
    return M[k, 0] * f1 + M[k, 1] * f2 + M[k, 2] * f3


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def time_load(t: float, T_step: float, ld) -> float:
    """The load's terms that depend on time only (N m): the step part and the sinusoid
    (no ``sin`` when its amplitude is 0), once per node and step.

    Parameters
    ----------
    t : float
        Time (s).
    T_step : float
        The step part (N m).
    ld : LoadRecord
        The load.
    """
    if ld.A != 0.0:
        return T_step + ld.A * math.sin(2.0 * math.pi * ld.f * t + ld.phi)
    return T_step


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def node_load(T_t: float, t: float, w: float, ld) -> float:
    """The load torque ``T_L(t, ω)`` (N m) from its time part ``T_t`` (:func:`time_load`):
    the speed terms and a Python-callable load (interpreted kernel) added, as
    :func:`pmsmlab.plant.load_eval.load_torque` evaluates it.

    Parameters
    ----------
    T_t : float
        :func:`time_load` at ``t`` (N m).
    t, w : float
        Time (s) and the speed of the side the load acts on (rad/s).
    ld : LoadRecord
        The load.
    """
    return T_t + ld.b_1 * w + ld.b_2 * w * abs(w) + _user_load(t, w)
