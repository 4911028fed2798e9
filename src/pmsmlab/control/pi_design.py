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
``tests/test_pi_design.py``); this module uses the values as the paper writes them.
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
    w_z = finite("design.w_z", w_z_factor * motor.B_m / motor.J)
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
