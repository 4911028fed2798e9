"""The steady state of the dq motor and its two limits: where the largest torque at a speed
lies (docs/model.md, "Limits and the operating envelope").

Steady state in the rotor frame, electrical speed ``ω_r = n_p ω_m``, ``Δ = L_d − L_q``,
``c = 1.5 n_p``::

    v_d = R i_d − ω_r L_q i_q,    v_q = R i_q + ω_r (L_d i_d + ψ_f),
    T_e = c i_q (ψ_f + Δ i_d)

with the limits ``|i_dq| <= I_max`` and ``|v_dq| <= U_max``. On the current circle
``i = I_max (cos γ, sin γ)`` the voltage ``|v|² − U_max²`` and ``dT_e/dγ``, and on the
voltage boundary ``v = U_max (cos φ, sin φ)``, ``i = Z⁻¹(v − [0, ω_r ψ_f])`` (R included),
``T_e(φ)`` and ``dT_e/dφ`` are degree-two trigonometric polynomials of the angle, whose
roots :func:`pmsmlab.control.trig2.trig2_roots` finds. :func:`envelope_point` is the largest
torque at a speed: an exhaustive check of the optimality conditions of the two-constraint
problem (MTPA on the circle, MTPV on the voltage boundary, FW where both meet). The
reference generator (:mod:`pmsmlab.control.current_reference`) and the envelope
(:mod:`pmsmlab.analysis.envelope`) both use it.

Every function on numbers is compiled by numba; the model is a :class:`DriveModel` record
built by :func:`drive_model`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb

from pmsmlab.control.trig2 import trig2_roots, trig2_value
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor

#: Region codes: the voltage limit inactive (MTPA, possibly at the current limit), both
#: limits active (field weakening, FW), the voltage limit alone at its torque maximum (MTPV).
REGION_MTPA, REGION_FW, REGION_MTPV = 0, 1, 2
#: Names of the region codes, as the envelope's tables write them.
REGION_NAMES = ("MTPA", "FW", "MTPV")
#: No operating point within both limits at this speed.
REGION_NONE = -1

#: Relative tolerance of "inside a limit" (a point on the boundary counts as inside).
INSIDE = 1e-9


class DriveModel(NamedTuple):
    """The steady-state model and limits the reference generator reads: ``R`` (Ω),
    ``L_d, L_q`` (H), ``psi_f`` (V s, electrical), ``n_p`` pole pairs (float), ``I_max``
    (A, peak ``|i_dq|``), ``U_max`` (V, peak ``|v_dq|``)."""

    R: float
    L_d: float
    L_q: float
    psi_f: float
    n_p: float
    I_max: float
    U_max: float


def drive_model(
    motor: Motor,
    inverter: InverterParams | None = None,
    I_max: float | None = None,
    U_max: float | None = None,
) -> DriveModel:
    """The :class:`DriveModel` of a motor and an inverter.

    Parameters
    ----------
    motor : Motor
        Either motor form; ``I_max`` from ``motor.I_max`` unless given.
    inverter : InverterParams, optional
        ``U_max = k_u V_dc/√3`` unless given (default: :class:`InverterParams`).
    I_max, U_max : float, optional
        Other limits (A, V), > 0.
    """
    inv = inverter or InverterParams()
    return DriveModel(
        R=float(motor.R),
        L_d=float(motor.L_d),
        L_q=float(motor.L_q),
        psi_f=float(motor.lambda_m),
        n_p=float(motor.n_p),
        I_max=float(motor.I_max if I_max is None else I_max),
        U_max=float(inv.U_max if U_max is None else U_max),
    )


@nb.njit(cache=True)
def steady_voltage(i_d: float, i_q: float, w_r: float, m: DriveModel) -> tuple[float, float]:
    """Steady-state dq voltage ``(v_d, v_q)`` (V) of the currents ``i_d, i_q`` (A) at the
    electrical speed ``w_r`` (rad/s).

    Parameters
    ----------
    i_d, i_q : float
        dq currents (A).
    w_r : float
        Electrical speed ``n_p ω_m`` (rad/s).
    m : DriveModel
        The model.
    """
    return m.R * i_d - w_r * m.L_q * i_q, m.R * i_q + w_r * (m.L_d * i_d + m.psi_f)


@nb.njit(cache=True)
def steady_torque(i_d: float, i_q: float, m: DriveModel) -> float:
    """Electromagnetic torque ``1.5 n_p i_q (ψ_f + (L_d − L_q) i_d)`` (N m).

    Parameters
    ----------
    i_d, i_q : float
        dq currents (A).
    m : DriveModel
        The model.
    """
    return 1.5 * m.n_p * i_q * (m.psi_f + (m.L_d - m.L_q) * i_d)


@nb.njit(cache=True)
def mtpa_at_current(I: float, sign: float, m: DriveModel) -> tuple[float, float]:
    """The MTPA point of current magnitude ``I`` (A): ``i_d = −2 ΔL I² / (ψ_f +
    sqrt(ψ_f² + 8 ΔL² I²))`` with ``ΔL = L_q − L_d`` (the root of ``dT_e/dγ = 0`` on the
    circle that :func:`pmsmlab.control.mtpa.mtpa_i_d` parametrizes by ``i_q``),
    ``i_q = sign sqrt(I² − i_d²)``.

    Parameters
    ----------
    I : float
        Current magnitude (A), >= 0.
    sign : float
        +1 for motoring torque (``i_q >= 0``), −1 for braking.
    m : DriveModel
        The model.
    """
    dL = m.L_q - m.L_d
    lam = m.psi_f
    i_d = -2.0 * dL * I * I / (lam + math.sqrt(lam * lam + 8.0 * dL * dL * I * I))
    return i_d, sign * math.sqrt(max(I * I - i_d * i_d, 0.0))


@nb.njit(cache=True)
def _boundary_currents(w_r, m):
    """``i(φ) = (d0 + d1 cos φ + d2 sin φ, q0 + q1 cos φ + q2 sin φ)`` on the voltage
    boundary ``v = U_max (cos φ, sin φ)``: the coefficients ``d0, d1, d2, q0, q1, q2``."""
    R, L_d, L_q, lam, U = m.R, m.L_d, m.L_q, m.psi_f, m.U_max
    det = R * R + w_r * w_r * L_d * L_q
    return (
        -w_r * w_r * L_q * lam / det,
        R * U / det,
        w_r * L_q * U / det,
        -R * w_r * lam / det,
        -w_r * L_d * U / det,
        R * U / det,
    )


@nb.njit(cache=True)
def voltage_boundary_point(phi: float, w_r: float, m: DriveModel) -> tuple[float, float]:
    """The currents (A) whose steady-state voltage at ``w_r`` (rad/s) is ``U_max (cos φ,
    sin φ)``.

    Parameters
    ----------
    phi : float
        Voltage angle in the rotor frame (rad).
    w_r : float
        Electrical speed (rad/s).
    m : DriveModel
        The model.
    """
    d0, d1, d2, q0, q1, q2 = _boundary_currents(w_r, m)
    c, s = math.cos(phi), math.sin(phi)
    return d0 + d1 * c + d2 * s, q0 + q1 * c + q2 * s


@nb.njit(cache=True)
def torque_on_boundary(w_r: float, m: DriveModel) -> tuple[float, float, float, float, float]:
    """Coefficients ``a0, a1, b1, a2, b2`` of ``T_e(φ)/c`` on the voltage boundary at
    ``w_r`` (rad/s), a degree-two trigonometric polynomial of the voltage angle ``φ``
    (N m/c = A V s).

    Parameters
    ----------
    w_r : float
        Electrical speed (rad/s).
    m : DriveModel
        The model.
    """
    d0, d1, d2, q0, q1, q2 = _boundary_currents(w_r, m)
    D = m.L_d - m.L_q
    p0, p1, p2 = m.psi_f + D * d0, D * d1, D * d2
    return (
        q0 * p0 + 0.5 * (q1 * p1 + q2 * p2),
        q0 * p1 + q1 * p0,
        q0 * p2 + q2 * p0,
        0.5 * (q1 * p1 - q2 * p2),
        0.5 * (q1 * p2 + q2 * p1),
    )


@nb.njit(cache=True)
def _voltage_on_circle(I, w_r, m):
    """Coefficients of ``|v(γ)|² − U_max²`` on the current circle ``I (cos γ, sin γ)``."""
    R, L_d, L_q, lam, U = m.R, m.L_d, m.L_q, m.psi_f, m.U_max
    w2 = w_r * w_r
    return (
        R * R * I * I + w2 * (0.5 * (L_d * L_d + L_q * L_q) * I * I + lam * lam) - U * U,
        2.0 * w2 * L_d * lam * I,
        2.0 * R * w_r * lam * I,
        0.5 * w2 * (L_d * L_d - L_q * L_q) * I * I,
        R * w_r * (L_d - L_q) * I * I,
    )


@nb.njit(cache=True)
def inside_limits(
    i_d: float, i_q: float, w_r: float, m: DriveModel, voltage: bool, current: bool
) -> bool:
    """Whether ``i_d, i_q`` (A) obey the voltage limit at ``w_r`` (rad/s) and/or the current
    limit, as asked, within :data:`INSIDE`.

    Parameters
    ----------
    i_d, i_q : float
        dq currents (A).
    w_r : float
        Electrical speed (rad/s).
    m : DriveModel
        The model.
    voltage, current : bool
        Which limits to check.
    """
    ok = True
    if current:
        ok = i_d * i_d + i_q * i_q <= (m.I_max * (1.0 + INSIDE)) ** 2
    if voltage and ok:
        v_d, v_q = steady_voltage(i_d, i_q, w_r, m)
        ok = v_d * v_d + v_q * v_q <= (m.U_max * (1.0 + INSIDE)) ** 2
    return ok


@nb.njit(cache=True)
def mtpv_point(w_r: float, sign: float, m: DriveModel) -> tuple[float, float]:
    """The largest torque of sign ``sign`` on the voltage boundary at ``w_r`` (rad/s),
    whatever the current (maximum torque per volt): the best stationary point of
    ``T_e(φ)``.

    Parameters
    ----------
    w_r : float
        Electrical speed (rad/s).
    sign : float
        +1 (largest motoring torque) or −1 (largest braking torque).
    m : DriveModel
        The model.

    Returns
    -------
    i_d, i_q : float
        Currents (A).
    """
    a0, a1, b1, a2, b2 = torque_on_boundary(w_r, m)
    n, roots = trig2_roots(0.0, b1, -a1, 2.0 * b2, -2.0 * a2)
    best, phi = -math.inf, 0.0
    for k in range(n):
        r = roots[k]
        g = sign * trig2_value(r, a0, a1, b1, a2, b2)
        if g > best:
            best, phi = g, r
    return voltage_boundary_point(phi, w_r, m)


@nb.njit(cache=True)
def envelope_point(w_r: float, sign: float, m: DriveModel) -> tuple[float, float, int]:
    """The largest torque of sign ``sign`` within ``|i| <= I_max`` and ``|v| <= U_max`` at
    the electrical speed ``w_r`` (rad/s), R included.

    The candidates are every point where the optimality conditions of the two-constraint
    problem can hold: the stationary points of ``T_e`` on the current circle that are
    inside the voltage limit (MTPA), those on the voltage boundary inside the current limit
    (MTPV) and the points where both limits are active (FW); the best is the optimum (the
    torque's only stationary point, ``i_q = 0``, ``i_d = −ψ_f/Δ``, is a saddle).

    Parameters
    ----------
    w_r : float
        Electrical speed (rad/s).
    sign : float
        +1 (motoring) or −1 (braking).
    m : DriveModel
        The model.

    Returns
    -------
    i_d, i_q : float
        Currents (A); NaN when no point satisfies both limits.
    region : int
        :data:`REGION_MTPA`, :data:`REGION_FW`, :data:`REGION_MTPV` or :data:`REGION_NONE`.
    """
    I = m.I_max
    D = m.L_d - m.L_q
    best, bd, bq, region = -math.inf, math.nan, math.nan, REGION_NONE
    # on the circle T_e/c = ψ I sin γ + ½ Δ I² sin 2γ: its stationary points; the best of
    # them (the MTPA point, the optimum over the disc) decides alone when it is inside
    top, top_d, top_q = -math.inf, 0.0, 0.0
    n, roots = trig2_roots(0.0, m.psi_f * I, 0.0, D * I * I, 0.0)
    for k in range(n):
        i_d, i_q = I * math.cos(roots[k]), I * math.sin(roots[k])
        t = sign * steady_torque(i_d, i_q, m)
        if t > top:
            top, top_d, top_q = t, i_d, i_q
        if t > best and inside_limits(i_d, i_q, w_r, m, True, False):
            best, bd, bq, region = t, i_d, i_q, REGION_MTPA
    if best == top:
        return top_d, top_q, REGION_MTPA
    # on the voltage boundary: the stationary points of T_e(φ); the best (the optimum over
    # the voltage limit) decides alone when it is inside the current limit
    i_d, i_q = mtpv_point(w_r, sign, m)
    if inside_limits(i_d, i_q, w_r, m, False, True):
        return i_d, i_q, REGION_MTPV
    a0, a1, b1, a2, b2 = torque_on_boundary(w_r, m)
    n, roots = trig2_roots(0.0, b1, -a1, 2.0 * b2, -2.0 * a2)
    for k in range(n):
        i_d, i_q = voltage_boundary_point(roots[k], w_r, m)
        t = sign * steady_torque(i_d, i_q, m)
        if t > best and inside_limits(i_d, i_q, w_r, m, False, True):
            best, bd, bq, region = t, i_d, i_q, REGION_MTPV
    # both limits active
    a0, a1, b1, a2, b2 = _voltage_on_circle(I, w_r, m)
    n, roots = trig2_roots(a0, a1, b1, a2, b2)
    for k in range(n):
        i_d, i_q = I * math.cos(roots[k]), I * math.sin(roots[k])
        t = sign * steady_torque(i_d, i_q, m)
        if t > best:
            best, bd, bq, region = t, i_d, i_q, REGION_FW
    return bd, bq, region
