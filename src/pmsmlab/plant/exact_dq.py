"""The rotor-frame closed form of the exact integrator, for any motor (``L_d ≠ L_q``
allowed) and any shaft: the dq currents at a frozen speed over an interval of constant
stationary-frame voltage, the 2×2 matrix exponential it needs, and the forcing of the
speed change that the collocations of :mod:`pmsmlab.plant.exact_salient` (rigid shaft)
and :mod:`pmsmlab.plant.exact_two_mass` (two-mass shaft) integrate.

Derivation (docs/model.md, "Plant", "Interior PMSM"; docs/methods.md, "The exact
interval integrator"). With ``x = (i_d, i_q)``, ``a_d = R/L_d``, ``a_q = R/L_q`` and the
electrical speed ``ω_r = n_p ω_M``, the kernel's current equations are::

    dx/dt = A(ω_r) x + b(θ_e, ω_r),
    A(ω_r) = [[−a_d, ω_r L_q/L_d], [−ω_r L_d/L_q, −a_q]],
    b = (v_d/L_d, (v_q − ω_r λ_m)/L_q),   v_q − j v_d = (v_α + j v_β) e^{−jθ_e}     (D1)

(``park``: ``v_d = v_α sin θ_e − v_β cos θ_e``, ``v_q = v_α cos θ_e + v_β sin θ_e``).
Over a step ``[0, h]`` from the angle ``θ_0`` and the speed ``ω_r0``, write
``θ_e = θ_0 + ω_r0 u + p(u)`` (``p`` the phase of the speed change) and
``V = (v_α + j v_β) e^{−jθ_0}``. At the frozen speed (``p = 0``, ``A_0 = A(ω_r0)``) the
voltage is the rotating phasor ``v_q − j v_d = V e^{−jω_r0 u}``, so (D1) is linear with
constant ``A_0`` and its solution is exactly::

    x_f(u) = Re(P e^{−jω_r0 u}) + x_c + e^{A_0 u} (x_0 − Re P − x_c),
    (−jω_r0 I − A_0) P = (jV/L_d, V/L_q),
    x_c = −A_0^{−1} (0, −ω_r0 λ_m/L_q)
        = −(ω_r0² λ_m/L_d, a_d ω_r0 λ_m/L_q)/(a_d a_q + ω_r0²)                       (D2)

(``P`` the particular solution of the rotating voltage, ``x_c`` of the magnet term;
``det(−jω I − A_0) = a_d a_q − jω (a_d + a_q) ≠ 0`` for ``R > 0``). The matrix
exponential, with ``μ = −(a_d + a_q)/2``, ``N = A_0 − μ I``, ``N² = δ I``,
``δ = ((a_q − a_d)/2)² − ω_r0²``::

    e^{A_0 τ} = e^{μτ} (C I + S N),  C = cosh(√δ τ),  S = sinh(√δ τ)/√δ            (D3)

(``C``, ``S`` as even series in ``δτ²``, real for either sign of ``δ``: cos/sin when
``δ < 0``). The speed change enters as ``x = x_f + ξ`` with, exactly from (D1),::

    dξ/du = A_0 ξ + F(u),   F = (A(ω_r) − A_0) x + b(θ_e, ω_r) − b_f(u),
    F_d = (n_p δω L_q i_q + Δv_d)/L_d,
    F_q = (−n_p δω L_d i_d − k_e δω + Δv_q)/L_q,
    Δv_q − j Δv_d = V e^{−jω_r0 u} (e^{−jp} − 1)                                    (D4)

(``δω = ω_M − ω_M0``; ``F`` is evaluated in full, not linearized). With the
integrating factor ``y = e^{−A_0 u} ξ`` (``dy/du = e^{−A_0 u} F``, ``y(0) = 0``) the
collocation of the shaft's stages carries ``y`` too: on the Gauss nodes ``u_k = c_k h``::

    ξ_k = h Σ_j A_kj e^{A_0 (u_k − u_j)} F_j,   ξ(h) = h Σ_j w_j e^{A_0 (h − u_j)} F_j   (D5)

the three-stage Gauss–Legendre collocation (order 6) of the smooth ``y``, whose
derivative is first order in the speed change, so its error is that order's fraction of
an error already ~(h ρ(A_0))^6 small. The exponentials of (D5) are those of ``±S15 h``,
``±2 S15 h`` and ``c_k h`` (``c_{1,3} = 1/2 ∓ S15``): three of (D3) per step and products.

Checked in ``tests/plant/test_exact_dq.py`` (against ``scipy.linalg.expm``, the exponential of
the augmented linear system and ``solve_ivp``).
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.plant.collocation import S15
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
    exp_near,
    exp_pair,
    rc,
    unit_near,
)

#: Largest ``h ρ`` of one step, ``ρ² = max(a_d, a_q)² + ω_r²`` (dimensionless; as
#: :data:`pmsmlab.plant.exact.Z_STEP`).
Z_STEP = 0.4
#: Largest phase of the speed change over one step, estimated at its start (rad).
P_STEP = 1e-3
#: Fixed-point passes of the collocation's stages after the frozen-speed pass, each in
#: the order speeds and phase, forcing, correction, currents, forces (so one pass goes
#: once round the loop ``f → ω, p → F → ξ → x → f``; each contracts the error by
#: ``ρ ≈ (∂T_e/∂θ) n_p h²/(2J) + h (B + ∂T_L/∂ω)/J + (∂T_e/∂i)(h/J)(∂F/∂ω) h/2``,
#: < 1e-3 on the drives of the tests; on a two-mass shaft also ``~(h ω_res)²/4``).
N_PASS = 3
#: Most steps of one call (reached only by a state far beyond the trip current).
N_STEP_MAX = 1000


#: ``1/13!`` (the last term of :func:`_cs`'s ``S`` series).
_F13 = 1.0 / math.factorial(13)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _cs(q: float) -> tuple[float, float]:
    """``C = cosh √q`` and ``S = sinh(√q)/√q`` for real ``q`` of either sign (cos/sin of
    ``√−q`` when ``q < 0``): the even series to ``q^6`` for ``|q| ≤ 0.1`` (error below
    ``0.1^7/14! < 2e-18``, ``0.1^7/15! < 1e-19``; a step's ``|q| ≤ (h ρ/2)² ≤ 0.04``), the
    library beyond."""
    if q > 0.1:
        r = math.sqrt(q)
        return math.cosh(r), math.sinh(r) / r
    if q < -0.1:
        r = math.sqrt(-q)
        return math.cos(r), math.sin(r) / r
    c = 1.0 + q * (F2 + q * (F4 + q * (F6 + q * (F8 + q * (F10 + q * F12)))))
    s = 1.0 + q * (F3 + q * (F5 + q * (F7 + q * (F9 + q * (F11 + q * _F13)))))
    return c, s


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def expm2(a00: float, a01: float, a10: float, a11: float, tau: float):
    """``e^{Aτ}`` of the real 2×2 matrix ``A = [[a00, a01], [a10, a11]]`` by (D3), as
    the tuple ``(e00, e01, e10, e11)``.

    Parameters
    ----------
    a00, a01, a10, a11 : float
        The matrix (1/s).
    tau : float
        Time (s), of either sign.
    """
    mu = 0.5 * (a00 + a11)
    d = 0.5 * (a00 - a11)
    C, S = _cs((d * d + a01 * a10) * tau * tau)
    S *= tau
    g = math.exp(mu * tau)
    return g * (C + S * d), g * S * a01, g * S * a10, g * (C - S * d)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _expm_fwd(A0, tau: float):
    """``e^{A_0 τ}`` for ``τ ≥ 0``: :func:`expm2` with ``e^{μτ}`` by its series
    (:func:`pmsmlab.plant.series.exp_near`, ``μ < 0``)."""
    a00, a01, a10, a11 = A0
    mu = 0.5 * (a00 + a11)
    d = 0.5 * (a00 - a11)
    C, S = _cs((d * d + a01 * a10) * tau * tau)
    S *= tau
    g = exp_near(-mu * tau)
    return g * (C + S * d), g * S * a01, g * S * a10, g * (C - S * d)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _expm_pm(A0, tau: float):
    """``e^{±A_0 τ}`` (:func:`expm2` at ``τ`` and ``−τ``: ``C`` even, ``S τ`` odd, one
    series and one pair of exponentials for both), ``τ ≥ 0``."""
    a00, a01, a10, a11 = A0
    mu = 0.5 * (a00 + a11)
    d = 0.5 * (a00 - a11)
    C, S = _cs((d * d + a01 * a10) * tau * tau)
    S *= tau
    gm, gp = exp_pair(-mu * tau)  # e^{μτ}, e^{−μτ} (μ < 0)
    Cd, Sd = C + S * d, C - S * d
    Em = (gp * Sd, -gp * S * a01, -gp * S * a10, gp * Cd)
    return (gm * Cd, gm * S * a01, gm * S * a10, gm * Sd), Em


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def mm(a, b):
    """The product of two 2×2 matrices ``(m00, m01, m10, m11)``.

    Parameters
    ----------
    a, b : tuple of float
        The factors.
    """
    return (
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    )


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def mv(a, x0: float, x1: float):
    """``a (x0, x1)`` for a 2×2 matrix ``a``.

    Parameters
    ----------
    a : tuple of float
        The matrix.
    x0, x1 : float
        The vector.
    """
    return a[0] * x0 + a[1] * x1, a[2] * x0 + a[3] * x1


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def motor_constants(m):
    """The motor's constants of (D1)-(D4), once per call: ``(R, L_d, L_q, λ_m, k_e, n_p,
    1/L_d, 1/L_q, a_d, a_q, L_q/L_d, L_d/L_q)`` (so no step divides by them).

    Parameters
    ----------
    m : MotorRecord
        ``R, L_d, L_q, lambda_m, k_e, n_p`` (:mod:`pmsmlab.plant.records`).
    """
    iLd, iLq = 1.0 / m.L_d, 1.0 / m.L_q
    return (m.R, m.L_d, m.L_q, m.lambda_m, m.k_e, m.n_p, iLd, iLq, m.R * iLd, m.R * iLq,
            m.L_q * iLd, m.L_d * iLq)  # fmt: skip


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def frozen(mc, w_r: float, V: complex):
    """The constants of (D2) at the electrical speed ``w_r`` (rad/s) and the rotor-frame
    voltage phasor ``V = v_q − j v_d`` at the start (V): the matrix ``A_0`` (1/s), the
    particular solution's phasors ``P_d, P_q`` (A) and the magnet term ``x_c`` (A).

    Parameters
    ----------
    mc : tuple
        :func:`motor_constants`.
    w_r : float
        Electrical speed at the step's start (rad/s).
    V : complex
        ``(v_α + j v_β) e^{−jθ_0}`` (V).
    """
    lam, iLd, iLq, ad, aq, rq, rd = mc[3], mc[6], mc[7], mc[8], mc[9], mc[10], mc[11]
    A0 = (-ad, w_r * rq, -w_r * rd, -aq)
    Bd = complex(-V.imag * iLd, V.real * iLd)  # j V / L_d
    Bq = rc(iLq, V)
    # 1/det, det = a_d a_q − jω (a_d + a_q); |det|² = (a_d² + ω²)(a_q² + ω²)
    dr, di = ad * aq, -w_r * (ad + aq)
    n2 = 1.0 / (dr * dr + di * di)
    inv = complex(dr * n2, -di * n2)
    P_d = (complex(aq, -w_r) * Bd + rc(w_r * rq, Bq)) * inv
    P_q = (complex(ad, -w_r) * Bq - rc(w_r * rd, Bd)) * inv
    g = w_r * lam / (ad * aq + w_r * w_r)
    return A0, P_d, P_q, -g * w_r * iLd, -g * ad * iLq


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def step_exponentials(A0, h: float):
    """The exponentials of (D5) for the step ``h`` (s): ``e^{A_0 c_k h}`` (k = 1, 2, 3),
    ``e^{A_0 h}``, ``e^{±A_0 S15 h}`` and ``e^{±2 A_0 S15 h}``.

    Parameters
    ----------
    A0 : tuple of float
        ``A_0`` of :func:`frozen` (1/s).
    h : float
        Step (s).
    """
    Eh = _expm_fwd(A0, 0.5 * h)
    Ep, Em = _expm_pm(A0, S15 * h)
    return mm(Eh, Em), Eh, mm(Eh, Ep), mm(Eh, Eh), Ep, Em, mm(Ep, Ep), mm(Em, Em)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def phasor_part(P_d: complex, P_q: complex, r: complex):
    """``Re(P e^{−jω_r0 u})`` (A) for ``r = e^{jω_r0 u}``.

    Parameters
    ----------
    P_d, P_q : complex
        The particular solution's phasors (A).
    r : complex
        ``e^{jω_r0 u}``.
    """
    return (P_d.real * r.real + P_d.imag * r.imag, P_q.real * r.real + P_q.imag * r.imag)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def frozen_nodes(A0, P_d, P_q, xc_d, xc_q, i_d0, i_q0, ex, r1, r2, r3, re):
    """``x_f`` of (D2) at the three nodes and the end (A), the nodes' ``e^{jω_r0 u}`` given.

    Parameters
    ----------
    A0, P_d, P_q, xc_d, xc_q
        :func:`frozen`.
    i_d0, i_q0 : float
        Currents at the step's start (A).
    ex : tuple
        :func:`step_exponentials`.
    r1, r2, r3, re : complex
        ``e^{jω_r0 u}`` at the nodes and the end.
    """
    k0 = i_d0 - P_d.real - xc_d
    k1 = i_q0 - P_q.real - xc_q
    return (
        _xf(P_d, P_q, xc_d, xc_q, k0, k1, r1, ex[0]),
        _xf(P_d, P_q, xc_d, xc_q, k0, k1, r2, ex[1]),
        _xf(P_d, P_q, xc_d, xc_q, k0, k1, r3, ex[2]),
        _xf(P_d, P_q, xc_d, xc_q, k0, k1, re, ex[3]),
    )


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def _xf(P_d, P_q, xc_d, xc_q, k0, k1, r, e):
    """``x_f`` of (D2) at one time: ``Re(P/r) + x_c + e (k0, k1)``."""
    pd, pq = phasor_part(P_d, P_q, r)
    hd, hq = mv(e, k0, k1)
    return pd + xc_d + hd, pq + xc_q + hq


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def step_start(mc, w_r: float, h: float, e0: complex, v: complex, i_d0: float, i_q0: float):
    """What a step needs from its start: the exponentials of :func:`step_exponentials`,
    ``x_f`` of (D2) at the nodes and the end, ``V e^{−jω_r0 u}`` at the nodes, and
    ``e^{jω_r0 h}``.

    Parameters
    ----------
    mc : tuple
        :func:`motor_constants`.
    w_r, h : float
        Electrical speed at the start (rad/s) and step (s).
    e0, v : complex
        ``e^{jθ_0}`` and ``v_α + j v_β`` (V).
    i_d0, i_q0 : float
        Currents at the start (A).
    """
    V = v * e0.conjugate()
    A0, P_d, P_q, xc_d, xc_q = frozen(mc, w_r, V)
    ex = step_exponentials(A0, h)
    R2 = unit_near(0.5 * w_r * h)
    Rs = unit_near(w_r * S15 * h)
    r1 = R2 * Rs.conjugate()
    r3 = R2 * Rs
    re = R2 * R2
    xf = frozen_nodes(A0, P_d, P_q, xc_d, xc_q, i_d0, i_q0, ex, r1, R2, r3, re)
    return ex, xf, (V * r1.conjugate(), V * R2.conjugate(), V * r3.conjugate()), re
