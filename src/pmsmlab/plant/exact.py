"""A cheaper exact integrator for one interval of constant stationary-frame voltage:
closed-form currents at a frozen speed, a Gauss collocation of the shaft, and a
first-order correction of the currents for the speed change (``integrator = "exact"``).

Scope: the surface motor (``L_d = L_q = L_e``) on a rigid shaft, the paper's plant. A
salient motor (``L_d ≠ L_q``) or a two-mass shaft takes the rotor-frame closed form of
:mod:`pmsmlab.plant.exact_dq` instead (:func:`pmsmlab.plant.kernel.integrate_interval`
picks by the record's flags).

Derivation (docs/model.md, "Plant"; the kernel's equations with ``L_d = L_q = L``). In the
stationary frame with the complex current ``z = i_α + j i_β = (i_q − j i_d) e^{jθ_e}`` the
magnet flux is ``−j λ_m e^{jθ_e}`` (``λ_m = k_e/n_p``, the convention of
``tests/reference.py``) and the total flux ``λ = L z − j λ_m e^{jθ_e}`` obeys::

    dλ/dt = v − R z = v − a λ − j a λ_m e^{jθ_e(t)},        a = R/L            (E1)

with ``v = v_α + j v_β`` constant over the interval. In the frame of the interval's start
angle θ_0 (``Λ = λ e^{−jθ_0}``, ``V = v e^{−jθ_0}``, ``Λ_0 = L i_q − j (L i_d + λ_m)``)
and with ``θ_e(θ_0 + u) = θ_0 + ω_r u + p(u)``, ``ω_r = n_p ω_m(0)`` the speed at the
start and ``p`` the phase of the speed change, (E1) is solved exactly for ``p = 0``
(frozen speed)::

    Λ_f(u) = U + e^{−a u} K + D e^{j ω_r u},   U = V/a,  D = −j a λ_m/(a + j ω_r),
                                               K = Λ_0 − U − D                      (E2)

and the speed change enters as ``Λ = Λ_f + C`` with::

    C(u) = −j a λ_m ∫_0^u e^{−a(u−r)} e^{j ω_r r} (e^{j p(r)} − 1) dr              (E3)

The shaft ``J dω_m/dt = f = T_e − B_M ω_m − T_L(t, ω_m)`` with
``T_e = 1.5 k_e i_q = 1.5 (k_e/L) Re(Λ e^{−j(ω_r u + p)})`` is integrated by the
three-stage Gauss–Legendre collocation (order 6) on the nodes ``u_k = c_k h``::

    ω_k = ω_0 + (h/J) Σ_j A_kj f_j,     p_k = (n_p h²/J) Σ_j Ā_kj f_j,
    ω(h) = ω_0 + (h/J) Σ_j w_j f_j,     p(h) = (n_p h²/J) Σ_j w_j (1 − c_j) f_j      (E4)

(``A_kj = ∫_0^{c_k} ℓ_j``, ``Ā_kj = ∫_0^{c_k} (c_k − y) ℓ_j(y) dy``, ``ℓ_j`` the Lagrange
basis of the nodes, ``w_j`` the Gauss weights). The stage values need the currents at the
nodes, hence ``C(u_k)``: to first order in ``p`` (``e^{jp} − 1 ≈ j p``, ``p`` the
collocation polynomial of (E4)) and with the kernel ``e^{−(a + jω_r)(u_k − r)}`` expanded
to third order::

    C(u_k) ≈ a λ_m e^{j ω_r u_k} (n_p h³/J) Σ_{m=0}^{3} ((−(a + jω_r) h)^m / m!)
             Σ_j f_j K_kjm,    K_kjm = ∫_0^{c_k} (c_k − y)^m Q_j(y) dy,
             Q_j(y) = ∫_0^y (y − x) ℓ_j(x) dx                                       (E5)

The stages are found by two fixed-point passes from the frozen speed (``f⁽⁰⁾`` at
``p = 0``, ``ω = ω_0``); each contracts the error by about ``ρ = (∂T_e/∂θ) n_p h²/(2J) +
h (B_M + b_1 + 2 b_2|ω|)/J`` (< 1e-3 on the paper's motor at 0.5 ms). Pass 1 evaluates the
forces ``f⁽¹⁾`` at the stages of ``f⁽⁰⁾`` in full. Pass 2 is linear in the change
``d = f⁽¹⁾ − f⁽⁰⁾``: the stages move by ``δω_k = (h/J) Σ_j A_kj d_j``, ``δp_k = (n_p h²/J)
Σ_j Ā_kj d_j``, ``δc_k = Σ_j κ_kj d_j`` (below) and the forces by the derivatives at
pass 1, ``f⁽²⁾_k = f⁽¹⁾_k + g_e (Im y_k − p_k Re y_k) δp_k + g_e (Re δc_k + p_k Im δc_k)
− (B_M + b_1 + 2 b_2|ω_k|) δω_k`` (``y_k = X_k + c_k``): what the full second pass gives
up to the second-order terms ``~ g_e |y| δp² ≈ 1e-16 N m``, with no force evaluation and
a shorter chain of dependent operations. (E5) is applied as a matrix of the forces,
``c_k = Σ_j κ_kj f_j``, ``κ_kj = (a λ_m n_p h³/J) Σ_m K_kjm (−bh)^m/m!`` formed once per
step. A Python-callable load (interpreted kernel, :data:`_USER_LOAD`) has no slope to
linearize: there pass 2 evaluates the forces in full. The end state uses the
full phase: ``C(h)`` by the Gauss quadrature of (E3) with ``e^{j p_k} − 1`` exact, the
current ``Λ(h) e^{−j(ω_r h + p(h))}``, ``θ_e(h) = θ_0 + ω_r h + p(h)``.

Energy integrals (:mod:`pmsmlab.plant.state`): ``∫ z du = (V h − (Λ(h) − Λ_0))/R`` exactly
from (E1), so ``ΔE_in = 1.5 Re(V̄ ∫z)/R``; ``ΔE_R = 1.5 R h Σ w_k |z_k|²``,
``ΔE_B = B_M h Σ w_k ω_k²``, ``ΔE_L = h Σ w_k T_L,k ω_k`` by the same quadrature.

Step control: each interval is split into ``n`` equal steps such that
``h |a + jω_r| ≤`` :data:`Z_STEP` (the quadrature's error is ~5e-7 (h|a + jω_r|)^6 of
the integral) and the phase of the speed change estimated from the start,
``½ n_p |f_0|/J h²``, stays below :data:`P_STEP` rad (the neglected ``p²`` terms of (E5)),
at most :data:`N_STEP_MAX` steps. ``h_max`` is not used (it is RK4's).

Load: the step part is constant per call (the kernel splits at the steps); the sinusoid
is evaluated at the nodes (once per step), ``b_1 ω``, ``b_2 ω|ω|`` and a Python-callable
load (interpreted kernel) at the stage speeds of every pass.

The ideal switched period in one call (:mod:`pmsmlab.plant.exact_period`, from the
kernel's ``period_step``): ``e^{jθ_e}`` once per period, carried across the seven
intervals as the product of the steps' end rotations ``e^{j(ω_r h + p(h))}``, and the
phase-current rows from it. Work shared across the period: the motor's constants
(:func:`interval_constants`) once; the step load once when no load step falls inside the period
(with a margin of 1e-9 T_s; otherwise each interval is split at the steps as
``integrate_interval`` does); the node exponentials ``e^{−a c_k h}`` (:func:`exp_nodes`)
once per distinct interval length, since the symmetric SVM period's intervals ``i`` and
``6 − i`` have the same length (up to the rounding of the edges, ~1e-19 s, a relative
1e-16 of the exponentials). Both paths run the same step (:func:`collocation_step`). The module is
compiled with fused multiply-adds and numba's NumPy error model (:data:`_FASTMATH`); the
RK4 code keeps the defaults. A real factor of a complex number is applied by
:func:`pmsmlab.plant.series.rc` (numba would promote it to a complex number and multiply
in full: the same bits, twice the work).

Checked in ``tests/plant/test_exact_integrator.py``, ``tests/plant/test_exactness.py`` and
``tests/plant/test_exact_period.py`` (docs/methods.md, "The exact interval integrator").
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.plant.collocation import A_GL, AB_GL, C1, C2, C3, KF_GL, S15, W1, W2, W3
from pmsmlab.plant.load_eval import _user_load
from pmsmlab.plant.series import (
    FASTMATH,
    exp_near,
    exp_pair,
    rc,
    unit,
    unit_near,
    unit_small,
    unit_small_m1,
)

#: Largest ``h |a + jω_r|`` of one step (dimensionless).
Z_STEP = 0.4
#: Largest phase of the speed change over one step, estimated at its start (rad).
P_STEP = 1e-3
#: True only in the interpreted kernel with a Python-callable load
#: (:func:`pmsmlab.plant.kernel.interpreted` binds it): that load's speed slope is unknown,
#: so the second pass is evaluated in full there.
_USER_LOAD = False
#: Most steps of one call (reached only by a state far beyond the trip current).
N_STEP_MAX = 1000
#: Fast-math flags of this module's functions (:data:`pmsmlab.plant.series.FASTMATH`).
_FASTMATH = FASTMATH


#: ``(h |a + jω_r|)²`` below which a call is one step (the step rule's bound with its
#: ``1e-9`` slack, squared).
_ONE_STEP = (Z_STEP * (1.0 + 1e-9)) ** 2


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def _time_load(t: float, T_step: float, ld) -> float:
    """The load's terms that depend on time only (N m): the step part and the sinusoid."""
    if ld.A != 0.0:
        return T_step + ld.A * math.sin(2.0 * math.pi * ld.f * t + ld.phi)
    return T_step


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def _force(X, p_k, c, w_k, t_k, T_t, B_M, ld, g_e):
    """Shaft force ``f = T_e − B_M ω − T_L`` and load ``T_L`` (N m) at one node.

    ``X = Λ_f(u_k) e^{−jω_r u_k}`` (frozen flux in the frozen rotor frame, V s), ``p_k``
    the phase of the speed change (rad), ``c = C(u_k) e^{−jω_r u_k}`` (V s), ``w_k`` the
    stage speed (rad/s), ``t_k`` the time (s), ``T_t`` the time-only load (N m),
    ``g_e = 1.5 k_e/L``: ``T_e = g_e Re((X + c) e^{−j p_k})``, to second order in ``p_k``
    (error ``|p_k|³/6`` of ``|X|``: < 2e-10 at :data:`P_STEP`)."""
    y = X + c
    T_e = g_e * (y.real + p_k * (y.imag - 0.5 * p_k * y.real))
    T_L = T_t + ld.b_1 * w_k + ld.b_2 * w_k * abs(w_k) + _user_load(t_k, w_k)
    return T_e - B_M * w_k - T_L, T_L


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def _flux_sq(y, p_k, lam):
    """``L² |i|² = |y e^{−j p_k} + j λ_m|²`` (V² s²) for the flux ``y`` in the frozen rotor
    frame, to second order in ``p_k`` (error ``|p_k|³/3`` of ``λ_m |y|``)."""
    im = y.imag - p_k * (y.real + 0.5 * p_k * y.imag)
    return y.real * y.real + y.imag * y.imag + lam * (lam + 2.0 * im)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def _force0(X, w, t_k, T_t, B_M, ld, g_e):
    """:func:`_force` at the frozen speed (``p_k = 0``, ``c = 0``: no operations on zeros,
    which the compiler keeps)."""
    T_L = T_t + ld.b_1 * w + ld.b_2 * w * abs(w) + _user_load(t_k, w)
    return g_e * X.real - B_M * w - T_L, T_L


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def _force_dp(X, p_k, c, w_k, t_k, T_t, B_M, ld, g_e):
    """:func:`_force` and ``∂T_e/∂p_k = g_e (Im y − p_k Re y)`` (N m/rad), ``y = X + c``."""
    y = X + c
    T_e = g_e * (y.real + p_k * (y.imag - 0.5 * p_k * y.real))
    T_L = T_t + ld.b_1 * w_k + ld.b_2 * w_k * abs(w_k) + _user_load(t_k, w_k)
    return T_e - B_M * w_k - T_L, T_L, g_e * (y.imag - p_k * y.real)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def _kappa_kj(cC, cq1, cq2, cq3, k, j):
    """``κ_kj`` of :func:`_kappa`."""
    return complex(
        cC * KF_GL[k, j, 0]
        + KF_GL[k, j, 1] * cq1.real
        + KF_GL[k, j, 2] * cq2.real
        + KF_GL[k, j, 3] * cq3.real,
        KF_GL[k, j, 1] * cq1.imag + KF_GL[k, j, 2] * cq2.imag + KF_GL[k, j, 3] * cq3.imag,
    )


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def _kappa(cC, cq1, cq2, cq3, k):
    """Row ``k`` of (E5)'s matrix ``κ_kj = cC Σ_m K_kjm (−bh)^m/m!`` (V s/(N m)), from
    ``cq_m = cC (−bh)^m``."""
    return (
        _kappa_kj(cC, cq1, cq2, cq3, k, 0),
        _kappa_kj(cC, cq1, cq2, cq3, k, 1),
        _kappa_kj(cC, cq1, cq2, cq3, k, 2),
    )


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def _cdot(k1, k2, k3, f1, f2, f3):
    """``κ_k1 f_1 + κ_k2 f_2 + κ_k3 f_3`` for complex ``κ`` and real ``f``."""
    return complex(
        k1.real * f1 + k2.real * f2 + k3.real * f3, k1.imag * f1 + k2.imag * f2 + k3.imag * f3
    )


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def exact_rigid(s, t, span, v_alpha, v_beta, T_step, p):
    """Advance the state record ``s`` in place over ``[t, t + span]`` (s) at the constant
    stationary-frame voltage ``v_alpha, v_beta`` (V) and step load ``T_step`` (N m):
    surface motor, rigid shaft, equations (E1)-(E5) of the module docstring.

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
        Parameters (``L_d`` is taken as ``L_e``: the caller checks ``L_d = L_q``).
    """
    exact_span(s, t, span, v_alpha, v_beta, T_step, p, unit(s["theta_e"]))


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def interval_constants(p):
    """The motor's and shaft's constants of (E1)-(E5), once per call (or per period):
    ``R, L, n_p, k_e, B_M, 1/L, 1/J, λ_m, a, g_e, 1/a, 1/R, lock``.

    Parameters
    ----------
    p
        The packed plant record (:mod:`pmsmlab.plant.records`).
    """
    m, me = p.motor, p.mech
    R, L, n_p, k_e = m.R, m.L_d, m.n_p, m.k_e
    iL = 1.0 / L
    a = R * iL
    return (R, L, n_p, k_e, me.B_M, iL, 1.0 / me.J_M, k_e / n_p, a, 1.5 * k_e * iL,
            1.0 / a, 1.0 / R, me.lock)  # fmt: skip


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def exp_nodes(a, h):
    """``e^{−a c_k h}`` at the three nodes and ``e^{−a h}``. The outer nodes are symmetric
    about the middle, ``c_{1,3} = 1/2 ∓ S15``: one series for the middle and one for the
    offset give all three (no division).

    Parameters
    ----------
    a, h
        The currents' decay rate ``R/L`` (1/s) and the step (s).
    """
    E2 = exp_near(0.5 * a * h)
    Em, Ep = exp_pair(a * S15 * h)
    return E2 * Ep, E2, E2 * Em, E2 * E2


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def n_substeps(span, i_q, w, T_step, k, ld):
    """Steps of a call: ``|a + jω_r| h ≤ Z_STEP`` and ``½ (n_p |f|/J) h² ≤ P_STEP``, ``f``
    estimated at the start; returns ``(n, h)``.

    Parameters
    ----------
    span, i_q, w, T_step, k, ld
        Interval (s); q current (A) and speed (rad/s) at its start; the load's step part
        (N m); :func:`interval_constants`; the load record.
    """
    n_p, k_e, B_M, iJ, a, lock = k[2], k[3], k[4], k[6], k[8], k[12]
    w_r = n_p * w
    rate2 = a * a + w_r * w_r
    if not lock:
        f_0 = abs(1.5 * k_e * i_q - B_M * w - T_step - ld.b_1 * w - ld.b_2 * w * abs(w))
        rate2 = max(rate2, 0.5 * n_p * (f_0 + abs(ld.A)) * iJ * (Z_STEP * Z_STEP / P_STEP))
    if span * span * rate2 <= _ONE_STEP:  # one step: no square root, no division
        return 1, span
    steps = span * math.sqrt(rate2) * (1.0 / Z_STEP)
    # a non-finite or absurd state (it trips after the period) must not stall the loop
    n = max(1, int(math.ceil(steps - 1e-9))) if steps < N_STEP_MAX else N_STEP_MAX
    return n, span / n


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def collocation_step(st, e0, t, h, v, T_step, k, ld, E1, E2, E3, Ee):
    """One step of (E1)-(E5) from the state ``st = (i_d, i_q, ω_m, θ_e, E_in, E_R, E_B,
    E_L)`` over ``[t, t + h]``, with ``e0 = e^{jθ_e}`` and the node exponentials of
    :func:`exp_nodes`; returns the new state and ``e^{jθ_e}`` of the end.

    Parameters
    ----------
    st, e0, t, h, v, T_step, k, ld, E1, E2, E3, Ee
        The state and ``e^{jθ_e}`` at ``t`` (s); the step (s); ``v_α + j v_β`` (V); as for
        :func:`n_substeps`; the node exponentials of :func:`exp_nodes`.
    """
    R, L, n_p, B_M, iL, iJ, lam, a, g_e, ia, iR = (
        k[0],
        k[1],
        k[2],
        k[4],
        k[5],
        k[6],
        k[7],
        k[8],
        k[9],
        k[10],
        k[11],
    )  # noqa: E501
    lock = k[12]
    i_d, i_q, w, th, e_in, e_R, e_B, e_L = st
    hJ = h * iJ
    ph = n_p * h * hJ
    cC = a * lam * ph * h
    w_r = n_p * w
    V = v * e0.conjugate()
    Lam0 = complex(L * i_q, -(L * i_d + lam))
    b = complex(a, w_r)
    U = rc(ia, V)
    D = rc(-a * lam * (1.0 / (a * a + w_r * w_r)), complex(w_r, a))  # −jaλ_m/(a + jω_r)
    K = Lam0 - U - D
    R2 = unit_near(0.5 * w_r * h)
    Rs = unit_near(w_r * S15 * h)
    R1 = R2 * Rs.conjugate()
    R3 = R2 * Rs
    Re = R2 * R2
    # frozen flux at the nodes in the frozen rotor frame: U e^{−jω_r u} + e^{−bu} K + D
    X1 = (U + rc(E1, K)) * R1.conjugate() + D
    X2 = (U + rc(E2, K)) * R2.conjugate() + D
    X3 = (U + rc(E3, K)) * R3.conjugate() + D
    t1, t2, t3 = t + C1 * h, t + C2 * h, t + C3 * h
    T1 = _time_load(t1, T_step, ld)
    T2 = _time_load(t2, T_step, ld)
    T3 = _time_load(t3, T_step, ld)
    # pass 0: frozen speed
    w1 = w2 = w3 = w
    p1 = p2 = p3 = 0.0
    c1 = c2 = c3 = 0.0 + 0.0j
    f1, TL1 = _force0(X1, w, t1, T1, B_M, ld, g_e)
    f2, TL2 = _force0(X2, w, t2, T2, B_M, ld, g_e)
    f3, TL3 = _force0(X3, w, t3, T3, B_M, ld, g_e)
    if not lock:
        bh = rc(h, b)  # powers of −bh for (E5)
        q1 = -bh
        q2 = q1 * q1
        q3 = q2 * q1
        # (E5) as a matrix of the forces: c_k = Σ_j κ_kj f_j, κ_kj = cC Σ_m K_kjm (−bh)^m/m!
        cq1, cq2, cq3 = rc(cC, q1), rc(cC, q2), rc(cC, q3)
        k11, k12, k13 = _kappa(cC, cq1, cq2, cq3, 0)
        k21, k22, k23 = _kappa(cC, cq1, cq2, cq3, 1)
        k31, k32, k33 = _kappa(cC, cq1, cq2, cq3, 2)
        # pass 1: the stages of the frozen-speed forces
        w1 = w + hJ * (A_GL[0, 0] * f1 + A_GL[0, 1] * f2 + A_GL[0, 2] * f3)
        w2 = w + hJ * (A_GL[1, 0] * f1 + A_GL[1, 1] * f2 + A_GL[1, 2] * f3)
        w3 = w + hJ * (A_GL[2, 0] * f1 + A_GL[2, 1] * f2 + A_GL[2, 2] * f3)
        p1 = ph * (AB_GL[0, 0] * f1 + AB_GL[0, 1] * f2 + AB_GL[0, 2] * f3)
        p2 = ph * (AB_GL[1, 0] * f1 + AB_GL[1, 1] * f2 + AB_GL[1, 2] * f3)
        p3 = ph * (AB_GL[2, 0] * f1 + AB_GL[2, 1] * f2 + AB_GL[2, 2] * f3)
        c1 = _cdot(k11, k12, k13, f1, f2, f3)  # C(u_k) e^{−jω_r u_k}
        c2 = _cdot(k21, k22, k23, f1, f2, f3)
        c3 = _cdot(k31, k32, k33, f1, f2, f3)
        g1, TL1, G1 = _force_dp(X1, p1, c1, w1, t1, T1, B_M, ld, g_e)
        g2, TL2, G2 = _force_dp(X2, p2, c2, w2, t2, T2, B_M, ld, g_e)
        g3, TL3, G3 = _force_dp(X3, p3, c3, w3, t3, T3, B_M, ld, g_e)
        # pass 2, linearized at pass 1: the change d of the forces moves the stages by
        # (h/J) A d, (n_p h²/J) Ā d and κ d, and the forces by ∂f/∂p δp + ∂f/∂c δc + ∂f/∂ω δω
        d1, d2, d3 = g1 - f1, g2 - f2, g3 - f3
        dw1 = hJ * (A_GL[0, 0] * d1 + A_GL[0, 1] * d2 + A_GL[0, 2] * d3)
        dw2 = hJ * (A_GL[1, 0] * d1 + A_GL[1, 1] * d2 + A_GL[1, 2] * d3)
        dw3 = hJ * (A_GL[2, 0] * d1 + A_GL[2, 1] * d2 + A_GL[2, 2] * d3)
        dp1 = ph * (AB_GL[0, 0] * d1 + AB_GL[0, 1] * d2 + AB_GL[0, 2] * d3)
        dp2 = ph * (AB_GL[1, 0] * d1 + AB_GL[1, 1] * d2 + AB_GL[1, 2] * d3)
        dp3 = ph * (AB_GL[2, 0] * d1 + AB_GL[2, 1] * d2 + AB_GL[2, 2] * d3)
        dc1 = _cdot(k11, k12, k13, d1, d2, d3)
        dc2 = _cdot(k21, k22, k23, d1, d2, d3)
        dc3 = _cdot(k31, k32, k33, d1, d2, d3)
        s1 = ld.b_1 + 2.0 * ld.b_2 * abs(w1)  # ∂T_L/∂ω at the stage speeds
        s2 = ld.b_1 + 2.0 * ld.b_2 * abs(w2)
        s3 = ld.b_1 + 2.0 * ld.b_2 * abs(w3)
        f1 = g1 + G1 * dp1 + g_e * (dc1.real + p1 * dc1.imag) - (B_M + s1) * dw1
        f2 = g2 + G2 * dp2 + g_e * (dc2.real + p2 * dc2.imag) - (B_M + s2) * dw2
        f3 = g3 + G3 * dp3 + g_e * (dc3.real + p3 * dc3.imag) - (B_M + s3) * dw3
        w1, w2, w3 = w1 + dw1, w2 + dw2, w3 + dw3
        p1, p2, p3 = p1 + dp1, p2 + dp2, p3 + dp3
        c1, c2, c3 = c1 + dc1, c2 + dc2, c3 + dc3
        TL1, TL2, TL3 = TL1 + s1 * dw1, TL2 + s2 * dw2, TL3 + s3 * dw3
        if _USER_LOAD:  # a Python load's speed slope is unknown: pass 2 in full
            f1, TL1 = _force(X1, p1, c1, w1, t1, T1, B_M, ld, g_e)
            f2, TL2 = _force(X2, p2, c2, w2, t2, T2, B_M, ld, g_e)
            f3, TL3 = _force(X3, p3, c3, w3, t3, T3, B_M, ld, g_e)
        w_end = w + hJ * (W1 * f1 + W2 * f2 + W3 * f3)
        p_end = ph * (W1 * (1.0 - C1) * f1 + W2 * (1.0 - C2) * f2 + W3 * (1.0 - C3) * f3)
        # (E3) at the end by the Gauss quadrature, e^{jp} − 1 exact
        Cq = (
            rc(W1 * E3, R1) * unit_small_m1(p1)
            + rc(W2 * E2, R2) * unit_small_m1(p2)
            + rc(W3 * E1, R3) * unit_small_m1(p3)
        )
        y = -a * lam * h  # j y Cq
        Lam_end = U + rc(Ee, K) + D * Re + complex(-y * Cq.imag, y * Cq.real)
    else:
        w_end = w
        p_end = 0.0
        Lam_end = U + rc(Ee, K) + D * Re
    rot = Re * unit_small(p_end)
    x = Lam_end * rot.conjugate()
    e0 = e0 * rot
    # energies: ∫z = (V h − ΔΛ)/R exactly by (E1); |i|² at the nodes from the flux in
    # the rotor frame (L i_q − j (L i_d + λ_m)), the rest by the Gauss quadrature
    Z = rc(iR, rc(h, V) - (Lam_end - Lam0))
    e_in += 1.5 * (V.real * Z.real + V.imag * Z.imag)
    sq1 = _flux_sq(X1 + c1, p1, lam)
    sq2 = _flux_sq(X2 + c2, p2, lam)
    sq3 = _flux_sq(X3 + c3, p3, lam)
    e_R += 1.5 * R * h * (iL * iL) * (W1 * sq1 + W2 * sq2 + W3 * sq3)
    e_B += B_M * h * (W1 * w1 * w1 + W2 * w2 * w2 + W3 * w3 * w3)
    e_L += h * (W1 * TL1 * w1 + W2 * TL2 * w2 + W3 * TL3 * w3)
    i_q = x.real * iL
    i_d = -(x.imag + lam) * iL
    th += w_r * h + p_end
    w = w_end
    return (i_d, i_q, w, th, e_in, e_R, e_B, e_L), e0


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def _span_k(s, t, span, v, T_step, k, ld, e0):
    """:func:`exact_span` with the constants ``k`` of :func:`interval_constants` given."""
    st = load_state(s)
    n, h = n_substeps(span, st[1], st[2], T_step, k, ld)
    E1, E2, E3, Ee = exp_nodes(k[8], h)
    for _ in range(n):
        st, e0 = collocation_step(st, e0, t, h, v, T_step, k, ld, E1, E2, E3, Ee)
        t += h
    store_state(s, st)
    return e0


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def load_state(s):
    """The state ``(i_d, i_q, ω_m, θ_e, E_in, E_R, E_B, E_L)`` of the record ``s``.

    Parameters
    ----------
    s
        State record (:data:`pmsmlab.plant.state.STATE_DTYPE`).
    """
    return (s["i_d"], s["i_q"], s["w_m"], s["theta_e"], s["E_in"], s["E_R"], s["E_B"], s["E_L"])


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=_FASTMATH)
def store_state(s, st):
    """Write the state ``st`` of :func:`collocation_step` into the record ``s``.

    Parameters
    ----------
    s, st
        State record; the state of :func:`collocation_step`.
    """
    s["i_d"], s["i_q"], s["w_m"], s["theta_e"] = st[0], st[1], st[2], st[3]
    s["E_in"], s["E_R"], s["E_B"], s["E_L"] = st[4], st[5], st[6], st[7]
    s["w_L"] = st[2]


@nb.njit(cache=True, error_model="numpy", fastmath=_FASTMATH)
def exact_span(s, t, span, v_alpha, v_beta, T_step, p, e0):
    """The body of :func:`exact_rigid` with ``e0 = e^{jθ_e}`` of the start given (the
    caller may carry it from a previous interval); returns ``e^{jθ_e}`` of the end,
    carried as the product of the steps' rotations.

    Parameters
    ----------
    s, t, span, v_alpha, v_beta, T_step, p, e0
        As for :func:`exact_rigid`; ``e^{jθ_e}`` at the start.
    """
    return _span_k(s, t, span, complex(v_alpha, v_beta), T_step, interval_constants(p), p.load, e0)
