"""IMC design of the cascaded PI controllers (paper section III, eqs. 5-9, Table II).

Internal Model Control on a first-order plant model gives a PI controller
``c(s) = K_p + K_i/s`` (eq. 5) whose closed loop is the filter ``1/(s/ω_c + 1)``:

* current loops, plant ``1/(s L_e + R)`` (eq. 7): ``c_i(s) = ω_ci (s L_e + R)/s`` (eq. 9), i.e.
  ``K_p = ω_ci L_e`` and ``K_i = ω_ci R`` (the zero cancels the electrical pole ``R/L_e``);
  for a motor with saliency each axis by the same rule from its own inductance,
  ``K_p,d = ω_ci L_d``, ``K_p,q = ω_ci L_q``, ``K_i = ω_ci R`` (docs/model.md);
* speed loop, plant ``1.5 k_e/(s J + B_m)`` (eq. 6): ``c_ω(s) = ω_cω (s J + B_m)/(1.5 k_e s)``
  (eq. 8), i.e. ``K_p = ω_cω J/(1.5 k_e)``. Cancelling the mechanical pole (``ω_z = B_m/J``)
  gives a tiny integral gain and a very slow load rejection, so the paper moves the zero up to
  ``ω_z = 6000 B_m/J`` (PI-1) or ``300 B_m/J`` (PI-2) and sets ``K_i = K_p ω_z``.

The paper's defaults are ω_ci = 628 rad/s (100 Hz) and ω_cω = 62.8 rad/s (10 Hz), both at the
1 ms control period. Table II was printed with a mix of 628 and 2π·100 = 628.3 (see
``tests/control/test_pi_design.py``); this module uses the values as the paper writes them.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

from pmsmlab.control.settings import PI_PRESETS as PI_PRESETS  # re-exported; defined there
from pmsmlab.control.settings import PISettings
from pmsmlab.errors import ParameterError, PmsmlabWarning
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import finite, non_negative, positive


@dataclass(frozen=True)
class PIGains:
    """Gains of one continuous-time PI ``c(s) = K_p + K_i/s`` (eq. 5).

    Parameters
    ----------
    K_p : float
        Proportional gain (A/(rad/s) for the speed loop, V/A = Ω for the current loops).
    K_i : float
        Integral gain (the unit of ``K_p`` per second).
    """

    K_p: float
    K_i: float

    @property
    def w_z(self) -> float:
        """The controller zero ``K_i/K_p`` (rad/s); infinite for a pure I controller."""
        return self.K_i / self.K_p if self.K_p else math.inf


@dataclass(frozen=True)
class CascadeDesign:
    """A complete cascade tuning: one speed PI and the d and q current PIs.

    Parameters
    ----------
    speed : PIGains
        Speed PI (ω_m error → i_q*, or the torque demand ``1.5 k_e i_q*`` with MTPA).
    current : PIGains
        Current PI of the d axis, and of both axes when ``current_q`` is None (the paper's
        one current PI, current error → voltage).
    w_ci : float
        Current-loop bandwidth ω_ci (rad/s).
    w_cw : float
        Speed-loop bandwidth ω_cω (rad/s).
    w_z : float
        Speed-controller zero ω_z (rad/s).
    current_q : PIGains, optional
        Current PI of the q axis when it differs from the d axis (``L_q != L_d``).
    """

    speed: PIGains
    current: PIGains
    w_ci: float
    w_cw: float
    w_z: float
    current_q: PIGains | None = None

    @property
    def q_current(self) -> PIGains:
        """The q-axis current PI (``current_q``, or ``current`` for both axes)."""
        return self.current if self.current_q is None else self.current_q


def design_imc(
    motor: Motor,
    w_ci: float = PISettings.w_ci,
    w_cw: float = PISettings.w_cw,
    w_z_factor: float = PISettings.w_z_factor,
    T_s: float = 1e-3,
    w_z: float | None = None,
) -> CascadeDesign:
    """IMC design of the speed and current PIs (eqs. 8, 9 and Table II).

    Parameters
    ----------
    motor : Motor
        The motor, either form (uses ``R``, ``L_d``, ``L_q``, ``J``, ``B_m``, ``k_e``).
    w_ci : float
        Current-loop bandwidth ω_ci (rad/s), > 0 and below the Nyquist rate ``π/T_s``.
    w_cw : float
        Speed-loop bandwidth ω_cω (rad/s), > 0.
    w_z_factor : float
        Speed zero as a multiple of the mechanical pole: ``ω_z = w_z_factor · B_m/J``, >= 0
        (6000 for PI-1, 300 for PI-2, see :data:`PI_PRESETS`; 1 cancels the pole, 0 gives a
        pure P speed controller).
    T_s : float
        Control period (s), used only to check the bandwidth against the Nyquist rate.
    w_z : float, optional
        The speed zero itself (rad/s), >= 0, instead of ``w_z_factor · B_m/J``.

    Returns
    -------
    CascadeDesign
        ``current``: ``K_p = ω_ci L_d``, ``K_i = ω_ci R`` (``L_d = L_e`` in the paper's form);
        ``current_q``: ``K_p = ω_ci L_q``, ``K_i = ω_ci R`` when ``L_q != L_d``, else None;
        ``speed``: ``K_p = ω_cω J/(1.5 k_e)``, ``K_i = K_p ω_z``.

    Raises
    ------
    ParameterError
        A non-positive or non-finite bandwidth or period, a negative ``w_z_factor``, or
        ``w_ci >= π/T_s``.

    Examples
    --------
    The paper's motor gives Table II (the current PI ``K_p = ω_ci L_e``, ``K_i = ω_ci R``; the
    speed PI from eq. 9):

    >>> from pmsmlab.params import MotorParams
    >>> d = design_imc(MotorParams())
    >>> round(d.current.K_p, 3), round(d.current.K_i, 1)  # V/A, V/(A s)
    (23.864, 9734.0)
    >>> round(d.speed.K_p, 4), round(d.speed.K_i, 2)  # A s/rad, A/rad
    (1.1708, 43.96)
    """
    w_ci = positive("design.w_ci", w_ci)
    w_cw = positive("design.w_cw", w_cw)
    w_z_factor = non_negative("design.w_z_factor", w_z_factor)
    T_s = positive("design.T_s", T_s)
    check_bandwidths(w_ci, w_cw, T_s)
    current = PIGains(K_p=w_ci * motor.L_d, K_i=w_ci * motor.R)
    current_q = (
        None if motor.L_q == motor.L_d else PIGains(K_p=w_ci * motor.L_q, K_i=w_ci * motor.R)
    )
    if w_z is None:
        w_z = finite("design.w_z", w_z_factor * motor.B_m / motor.J)
    else:
        w_z = non_negative("design.w_z", w_z)
    K_p_w = w_cw * motor.J / (1.5 * motor.k_e)
    speed = PIGains(K_p=K_p_w, K_i=K_p_w * w_z)
    return CascadeDesign(
        speed=speed, current=current, w_ci=w_ci, w_cw=w_cw, w_z=w_z, current_q=current_q
    )


def check_bandwidths(w_ci: float, w_cw: float, T_s: float) -> None:
    """Refuse loop bandwidths the sampled cascade cannot reach; warn on a cascade inversion.

    Parameters
    ----------
    w_ci, w_cw : float
        Current- and speed-loop bandwidths (rad/s).
    T_s : float
        Control period (s); the Nyquist rate is ``π/T_s``.

    Raises
    ------
    ParameterError
        ``w_ci`` or ``w_cw`` at or above the Nyquist rate.

    Warns
    -----
    PmsmlabWarning
        ``w_cw >= w_ci``: the IMC cascade assumes the speed loop sees a closed current loop
        much faster than itself (the paper: ω_cω = ω_ci/10).
    """

    w_nyq = math.pi / T_s
    for field, w in (("design.w_ci", w_ci), ("design.w_cw", w_cw)):
        if w >= w_nyq:
            raise ParameterError(
                field,
                f"must be below the Nyquist rate pi/T_s = {w_nyq:.6g} rad/s of the {T_s:g} s "
                f"control loop, got {w:g} rad/s: a discrete PI cannot reach that bandwidth "
                f"(the paper uses 628 and 62.8 rad/s at T_s = 1 ms)",
            )
    if w_cw >= w_ci:
        warnings.warn(
            f"design.w_cw = {w_cw:g} rad/s is not below design.w_ci = {w_ci:g} "
            "rad/s: the cascade design assumes a speed loop much slower than the "
            "current loop (the paper: w_cw = w_ci/10); expect limiter action or "
            "oscillation",
            PmsmlabWarning,
            stacklevel=3,
        )


def design_table(design: CascadeDesign) -> list[dict]:
    """The design as the rows of the paper's Table II.

    Parameters
    ----------
    design : CascadeDesign
        A design of :func:`design_imc`.

    Returns
    -------
    list of dict
        Rows ``{"loop", "w_z_rad_s", "K_p", "K_i", "w_c_rad_s"}``: ``loop`` is
        ``"speed"`` (the speed PI) and ``"current"`` (the PI of both current loops, whose zero
        is ``R/L_e``), or ``"current_d"`` and ``"current_q"`` when the axes differ.
    """
    rows = [
        {
            "loop": "speed",
            "w_z_rad_s": design.w_z,
            "K_p": design.speed.K_p,
            "K_i": design.speed.K_i,
            "w_c_rad_s": design.w_cw,
        }
    ]
    axes = (
        [("current", design.current)]
        if design.current_q is None
        else [("current_d", design.current), ("current_q", design.current_q)]
    )
    for loop, g in axes:
        rows.append(
            {"loop": loop, "w_z_rad_s": g.w_z, "K_p": g.K_p, "K_i": g.K_i, "w_c_rad_s": design.w_ci}
        )
    return rows


#: The largest current bandwidth (rad/s) per unit of the control rate ``2π/T_s`` without a
#: warning: a tenth (the paper's 628 rad/s at 1 kHz is at it).
BANDWIDTH_PER_RATE = 0.1
#: The largest rotor angle per control period (rad) at the rated speed without a warning
#: (measured: the PI cascade holds the 6000 rpm servo at 4 kHz, 0.47 rad, not at 1 kHz, 1.9).
ANGLE_PER_PERIOD = 1.0


def design_warnings(motor: Motor, design: CascadeDesign, T_s: float) -> list[str]:
    """What makes no sense in a cascade design for this motor and rate (one line each):
    a speed zero above the speed bandwidth (the integral then acts before the loop's
    proportional design, and the speed loop overshoots), none at all (no integral action: the
    speed settles ``T_L / (J ω_cω)`` low per N m of load), a current bandwidth above
    :data:`BANDWIDTH_PER_RATE` of the rate, and a rated speed at which the rotor turns more
    than :data:`ANGLE_PER_PERIOD` per period.

    Parameters
    ----------
    motor : Motor
        The design motor (its optional ``w_rated``, rad/s).
    design : CascadeDesign
        The design.
    T_s : float
        Control period (s).
    """
    out = []
    if design.w_z > design.w_cw:
        out.append(
            f"design.w_z: the speed zero {design.w_z:.4g} rad/s is above the speed bandwidth "
            f"w_cw = {design.w_cw:g} rad/s (the paper's rule w_z_factor B_m/J fits its motor "
            "only: a smaller factor, or the ratio w_z/w_cw the presets keep off it)"
        )
    elif design.w_z == 0.0:
        out.append(
            f"design.w_z: 0 (B_m = {motor.B_m:g}): the speed PI has no integral action and "
            f"settles {1.0 / (motor.J * design.w_cw):.3g} rad/s low per N m of load"
        )
    rate = 2.0 * math.pi / T_s
    if design.w_ci > BANDWIDTH_PER_RATE * rate:
        out.append(
            f"design.w_ci: {design.w_ci:g} rad/s is above a tenth of the control rate "
            f"2 pi/T_s = {rate:.5g} rad/s: the sampled loop's delay takes over its phase margin"
        )
    w_rated = getattr(motor, "w_rated", None)
    if w_rated is not None and motor.n_p * w_rated * T_s > ANGLE_PER_PERIOD:
        out.append(
            f"T_s: at the rated speed {w_rated:g} rad/s the rotor turns "
            f"{motor.n_p * w_rated * T_s:.2g} rad per period (> {ANGLE_PER_PERIOD:g}): raise "
            f"the switching frequency above {motor.n_p * w_rated / ANGLE_PER_PERIOD:.4g} Hz"
        )
    return out
