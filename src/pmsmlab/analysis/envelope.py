"""The physical operating envelope of a drive: the largest torque at each speed within the
current and voltage limits, R included (docs/model.md, "Limits and the operating envelope").

Per speed, :func:`torque_envelope` gives the largest torque ``T_max(ω_m)`` with
``|i_dq| <= I_max`` (the motor's ``I_max``) and ``|v_dq| <= U_max = k_u V_dc/√3`` (the
inverter's) under the steady-state dq equations, its currents and voltages and its region
(MTPA: the voltage limit inactive; FW: both limits active; MTPV: the voltage limit alone),
by :func:`pmsmlab.control.current_reference.envelope_point`, the solver the reference
generator uses. The corner speed (where the MTPA point at ``I_max`` reaches ``U_max``) is a
quadratic's root with R; the maximum speed (where the largest torque falls to zero) is found
by bisection with R, and is infinite when ``ψ_f/L_d < I_max`` (the MTPV case).
:func:`lossless_speeds` gives both in closed form for ``R = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from pmsmlab.control.operating_limits import (
    REGION_NAMES,
    REGION_NONE,
    DriveModel,
    drive_model,
    envelope_point,
    mtpa_at_current,
    steady_torque,
    steady_voltage,
)
from pmsmlab.errors import ParameterError
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor

#: Bisection steps of :func:`max_speed` (the bracket shrinks to 2^-60 of itself).
BISECTION_STEPS = 60


@dataclass(frozen=True)
class Envelope:
    """The envelope at the speeds asked for, one entry per speed.

    Attributes
    ----------
    speed_rad_s : numpy.ndarray
        Mechanical speed ``ω_m`` (rad/s).
    torque_max_nm : numpy.ndarray
        Largest torque (N m) within both limits; NaN above the maximum speed.
    region : tuple of str
        ``"MTPA"``, ``"FW"``, ``"MTPV"``, or ``"none"`` (no point within both limits).
    i_d_A, i_q_A, v_d_V, v_q_V : numpy.ndarray
        The optimum's currents (A) and steady-state voltages (V).
    corner_speed_rad_s, max_speed_rad_s : float
        Corner and maximum mechanical speed (rad/s), R included (:func:`corner_speed`,
        :func:`max_speed`); the maximum is ``inf`` for a motor with an MTPV region.
    I_max, U_max : float
        The limits (A, V).
    torque_mtpa_nm : float
        ``T_MTPA(I_max)``, the torque below the corner speed (N m).
    """

    speed_rad_s: np.ndarray
    torque_max_nm: np.ndarray
    region: tuple[str, ...]
    i_d_A: np.ndarray
    i_q_A: np.ndarray
    v_d_V: np.ndarray
    v_q_V: np.ndarray
    corner_speed_rad_s: float
    max_speed_rad_s: float
    I_max: float
    U_max: float
    torque_mtpa_nm: float

    def columns(self) -> dict[str, Any]:
        """The table by column, in the envelope CSV's order and names."""
        return {
            "speed_rad_s": self.speed_rad_s,
            "torque_max_nm": self.torque_max_nm,
            "region": self.region,
            "i_d_A": self.i_d_A,
            "i_q_A": self.i_q_A,
            "v_d_V": self.v_d_V,
            "v_q_V": self.v_q_V,
        }

    def summary(self) -> dict[str, float]:
        """The scalars (JSON-able; an infinite maximum speed as ``inf``)."""
        return {
            "corner_speed_rad_s": self.corner_speed_rad_s,
            "max_speed_rad_s": self.max_speed_rad_s,
            "torque_mtpa_nm": self.torque_mtpa_nm,
            "I_max_A": self.I_max,
            "U_max_V": self.U_max,
        }


@nb.njit(cache=True)
def _table(w_r, sign, m, out):
    for k in range(w_r.shape[0]):
        i_d, i_q, region = envelope_point(w_r[k], sign, m)
        v_d, v_q = steady_voltage(i_d, i_q, w_r[k], m)
        out[k, 0] = steady_torque(i_d, i_q, m)
        out[k, 1] = i_d
        out[k, 2] = i_q
        out[k, 3] = v_d
        out[k, 4] = v_q
        out[k, 5] = region


def envelope_table(model: DriveModel, w_m: np.ndarray, sign: float = 1.0) -> np.ndarray:
    """The envelope of a model at the mechanical speeds ``w_m`` (rad/s) as an array of shape
    (n, 6): ``T_max`` (N m), ``i_d, i_q`` (A), ``v_d, v_q`` (V), region code (one compiled
    loop).

    Parameters
    ----------
    model : DriveModel
        The model and limits.
    w_m : numpy.ndarray
        Mechanical speeds (rad/s).
    sign : float
        +1: the largest motoring torque; −1: the largest braking torque (its magnitude is
        ``−T``).
    """
    w_r = np.ascontiguousarray(np.asarray(w_m, dtype=float) * model.n_p).reshape(-1)
    out = np.empty((w_r.shape[0], 6))
    _table(w_r, float(sign), model, out)
    return out


def corner_speed(model: DriveModel) -> float:
    """The mechanical speed (rad/s) at which the MTPA point at ``I_max`` needs ``U_max``, R
    included: the positive root of ``|v|² = R² I² + 2 R ω_r T_e/c + ω_r² |k|² = U_max²``
    (``k = (−L_q i_q, L_d i_d + ψ_f)``, ``c = 1.5 n_p``); 0 when ``R I_max > U_max``.

    Parameters
    ----------
    model : DriveModel
        The model and limits.
    """
    i_d, i_q = mtpa_at_current(model.I_max, 1.0, model)
    a = (model.L_q * i_q) ** 2 + (model.L_d * i_d + model.psi_f) ** 2
    b = model.R * i_q * (model.psi_f + (model.L_d - model.L_q) * i_d)
    c0 = model.R**2 * (i_d * i_d + i_q * i_q) - model.U_max**2
    if c0 >= 0.0:
        return 0.0
    w_r = (-b + math.sqrt(b * b - a * c0)) / a
    return w_r / model.n_p


def has_mtpv(model: DriveModel) -> bool:
    """Whether the characteristic current ``ψ_f/L_d`` lies inside the current limit: then
    the motor has an MTPV region and no maximum speed.

    Parameters
    ----------
    model : DriveModel
        The model and limits.
    """
    return model.psi_f / model.L_d < model.I_max


def max_speed(model: DriveModel) -> float:
    """The largest mechanical speed (rad/s) at which the envelope still holds a motoring
    torque >= 0, R included, by bisection on that condition (:data:`BISECTION_STEPS`);
    ``inf`` with an MTPV region (:func:`has_mtpv`).

    Parameters
    ----------
    model : DriveModel
        The model and limits.
    """
    if has_mtpv(model):
        return math.inf

    def holds(w_m: float) -> bool:
        row = envelope_table(model, np.array([w_m]))[0]
        return row[5] != REGION_NONE and row[0] >= 0.0

    lo = corner_speed(model)
    hi = 2.0 * max(lossless_speeds(model)[1], lo, 1e-9)
    for _ in range(200):
        if not holds(hi):
            break
        lo, hi = hi, 2.0 * hi
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if holds(mid):
            lo = mid
        else:
            hi = mid
    return lo


def lossless_speeds(model: DriveModel) -> tuple[float, float]:
    """Corner and maximum mechanical speed (rad/s) of the model with ``R = 0``, in closed
    form: ``ω_r,c = U_max / sqrt((L_q i_q)² + (L_d i_d + ψ_f)²)`` at the MTPA point of
    ``I_max``; ``ω_r,max = U_max / (ψ_f − L_d I_max)``, ``inf`` when ``ψ_f <= L_d I_max``.

    Parameters
    ----------
    model : DriveModel
        The model and limits (its ``R`` is not used).
    """
    i_d, i_q = mtpa_at_current(model.I_max, 1.0, model)
    w_c = model.U_max / math.hypot(model.L_q * i_q, model.L_d * i_d + model.psi_f)
    gap = model.psi_f - model.L_d * model.I_max
    w_max = model.U_max / gap if gap > 0.0 else math.inf
    return w_c / model.n_p, w_max / model.n_p


def torque_envelope(
    motor: Motor,
    inverter: InverterParams | None = None,
    speeds: np.ndarray | list[float] | None = None,
    I_max: float | None = None,
    U_max: float | None = None,
) -> Envelope:
    """The envelope of a motor on an inverter at the given speeds.

    Parameters
    ----------
    motor : Motor
        Either motor form (``I_max`` from it unless given).
    inverter : InverterParams, optional
        ``U_max = k_u V_dc/√3`` unless given; default :class:`InverterParams`.
    speeds : array_like, optional
        Mechanical speeds (rad/s), >= 0; default 12 speeds from 0 to 1.2 times the maximum
        speed (to 3 times the corner speed with an MTPV region).
    I_max, U_max : float, optional
        Other limits (A, V).

    Returns
    -------
    Envelope

    Examples
    --------
    The paper's motor on its inverter (``I_max`` 20 A, ``U_max = k_u V_dc/√3``): its
    resistance already takes more than ``U_max`` at ``I_max`` at standstill, so the envelope
    is voltage-limited (MTPV) from zero speed:

    >>> from pmsmlab.params import InverterParams, MotorParams
    >>> e = torque_envelope(MotorParams(), InverterParams(), speeds=[0.0, 10.0, 50.0])
    >>> [round(float(t), 1) for t in e.torque_max_nm]  # N m
    [160.5, 115.8, 35.9]
    >>> e.region
    ('MTPV', 'MTPV', 'MTPV')
    """
    model = drive_model(motor, inverter, I_max, U_max)
    w_c, w_max = corner_speed(model), max_speed(model)
    if speeds is None:
        top = 1.2 * w_max if math.isfinite(w_max) else 3.0 * w_c
        w_m = np.linspace(0.0, top, 12)
    else:
        w_m = np.asarray(speeds, dtype=float).reshape(-1)
    table = envelope_table(model, w_m)
    names = tuple("none" if r == REGION_NONE else REGION_NAMES[int(r)] for r in table[:, 5])
    i_d, i_q = mtpa_at_current(model.I_max, 1.0, model)
    return Envelope(
        speed_rad_s=w_m,
        torque_max_nm=table[:, 0],
        region=names,
        i_d_A=table[:, 1],
        i_q_A=table[:, 2],
        v_d_V=table[:, 3],
        v_q_V=table[:, 4],
        corner_speed_rad_s=w_c,
        max_speed_rad_s=w_max,
        I_max=model.I_max,
        U_max=model.U_max,
        torque_mtpa_nm=steady_torque(i_d, i_q, model),
    )


def check_ratings(motor: Motor, inverter: InverterParams | None = None) -> None:
    """Refuse ratings the motor cannot reach: a rated torque above ``T_MTPA(I_max)``, a
    rated speed above the maximum speed, or a rated torque above the envelope at the rated
    speed (R included, ``U_max`` of the inverter).

    Parameters
    ----------
    motor : Motor
        Either motor form.
    inverter : InverterParams, optional
        Default :class:`InverterParams`.

    Raises
    ------
    ParameterError
        Naming ``motor.T_rated`` or ``motor.w_rated`` and the limit.
    """
    model = drive_model(motor, inverter)
    T, w = motor.T_rated, motor.w_rated
    i_d, i_q = mtpa_at_current(model.I_max, 1.0, model)
    T_mtpa = steady_torque(i_d, i_q, model)
    if T is not None and T > T_mtpa * (1.0 + 1e-12):
        raise ParameterError(
            "motor.T_rated",
            f"{T:g} N m is above the envelope: at most {T_mtpa:.4g} N m within "
            f"I_max = {model.I_max:g} A",
        )
    if w is None:
        return
    limits = f"I_max = {model.I_max:g} A, U_max = {model.U_max:.4g} V"
    w_max = max_speed(model)
    if w > w_max:
        raise ParameterError(
            "motor.w_rated",
            f"{w:g} rad/s is above the maximum speed {w_max:.4g} rad/s ({limits})",
        )
    if T is not None:
        T_w = float(envelope_table(model, np.array([w]))[0, 0])
        if T > T_w * (1.0 + 1e-12):
            raise ParameterError(
                "motor.T_rated",
                f"{T:g} N m is above the envelope at w_rated = {w:g} rad/s: at most "
                f"{T_w:.4g} N m ({limits})",
            )
