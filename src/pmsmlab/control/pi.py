"""Cascaded PI field-oriented control (paper section III, Fig. 1).

The speed PI turns the speed error into the q-current reference ``i_q*`` (the d reference is
``i_d* = 0``, MTPA for a surface PMSM); two current PIs with the same gains turn the current
errors into ``v_d`` and ``v_q``. Gains come from :func:`pmsmlab.control.pi_design.design_imc`;
:func:`pmsmlab.control.pi_records.pi_coefficients` turns them and the settings into the
coefficient record :class:`pmsmlab.control.pi_records.PICoefficients`, and
:func:`cascade_step` is the one compiled step (:mod:`pmsmlab.control.base`) over it and the
state record :class:`PIState`.

With saliency (``L_d != L_q``, docs/model.md) the speed PI's output ``u`` is the torque demand
``T* = 1.5 k_e u`` (the speed loop is designed on that plant, eq. 6), mapped to the MTPA
currents ``(i_d*, i_q*)`` by :func:`pmsmlab.control.mtpa.mtpa_currents`; the current PIs
are designed per axis from ``L_d`` and ``L_q`` (``design.current``, ``design.current_q``).

Discretization
--------------
Each PI ``c(s) = K_p + K_i/s`` is discretized at the control period ``T_s`` with error
``e(k)`` and output ``u(k)``, all three from zero initial state (``I(-1) = e(-1) = 0``):

``"forward"`` (forward Euler integrator, Simulink's default)::

    u(k)   = K_p e(k) + I(k)
    I(k+1) = I(k) + K_i T_s e(k)

``"backward"`` (backward Euler)::

    I(k) = I(k-1) + K_i T_s e(k)
    u(k) = K_p e(k) + I(k)

``"tustin"`` (trapezoidal)::

    I(k) = I(k-1) + K_i T_s (e(k) + e(k-1))/2
    u(k) = K_p e(k) + I(k)

All three are one state-space form with a single state ``x`` per PI::

    u(k)   = (K_p + α K_i T_s) e(k) + x(k)
    x(k+1) = x(k) + K_i T_s e(k)

with ``α = 0`` (forward, ``x(k) = I(k)``), ``α = 1`` (backward, ``x(k) = I(k-1)``) and
``α = 1/2`` (tustin, ``x(k) = I(k-1) + K_i T_s e(k-1)/2``). The backward and Tustin forms are
therefore the forward form with a larger proportional gain: for the paper's current PI
(``K_p = 23.86 Ω``, ``K_i T_s = 9.73 Ω``) the difference is 41 % and 20 % of ``K_p``.

Limits and anti-windup
----------------------
With the inverter's round limit (``PISettings.v_max`` None, the default but on the paper's
motor) the cascade runs :func:`pmsmlab.control.pi_envelope.envelope_cascade`: the torque
demand through the reference generator with field weakening, ``|v| <= U_max`` with d-axis
priority, and the speed PI held while a limit acts. With the paper's per-axis clip
(``v_max`` given), as follows.

``i_q*`` (with saliency: the torque demand's ``u``) is clipped to ``±i_q_max`` (flag
``LIMIT_CURRENT``); ``v_d`` and ``v_q`` are each
clipped to ``±v_max`` (flag ``LIMIT_VOLTAGE``), after the optional feed-forward is added. Every
PI has anti-windup by conditional integration (clamping): the state update
``x(k+1) = x(k) + K_i T_s e(k)`` is skipped, ``x(k+1) = x(k)``, when the unclipped output
``u(k)`` (including feed-forward) lies beyond its limit *and* ``e(k)`` has the sign that drives
it further out (``u > +limit`` with ``e > 0``, or ``u < -limit`` with ``e < 0``). An error that
pulls the output back integrates normally, so the PI leaves saturation as soon as the
proportional part and the frozen integral allow. The speed PI does not see the voltage limits
(no cascade anti-windup): while a current loop is voltage-limited the speed integrator keeps
integrating within ``±i_q_max``.

Feed-forward
------------
Off by default (the paper uses plain PIs). When on, the decoupling and back-EMF terms of the
plant are added to the current PI outputs, from the measured currents and speed::

    v_d_ff = -ω_r L_q i_q
    v_q_ff =  ω_r L_d i_d + k_e ω_m,      ω_r = n_p ω_m

(``L_d = L_q = L_e`` for the paper's motor).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from typing import Any

import numba as nb
import numpy as np

from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE, LinearController, RecordController
from pmsmlab.control.defaults import defaults_for
from pmsmlab.control.mtpa import mtpa_gains, mtpa_i_d, mtpa_solve
from pmsmlab.control.operating_limits import DriveModel
from pmsmlab.control.pi_design import CascadeDesign
from pmsmlab.control.pi_envelope import envelope_cascade, envelope_linear
from pmsmlab.control.pi_records import (
    DISCRETIZATIONS as DISCRETIZATIONS,  # re-exported: defined there
)
from pmsmlab.control.pi_records import PICoefficients as PICoefficients
from pmsmlab.control.pi_records import PIState, pi_coefficients
from pmsmlab.control.settings import PISettings
from pmsmlab.errors import ParameterError
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import finite, positive
from pmsmlab.variants import rebuild


@nb.njit(cache=True, inline="always")
def pi_update(
    e: float, x: float, kpe: float, kit: float, ff: float, lim: float
) -> tuple[float, float, bool]:
    """One PI in the state form of the module docstring, with clamping anti-windup.

    ``u = kpe e + x + ff`` clipped to ``±lim``; ``x`` integrates ``kit e`` unless ``u`` is
    beyond the limit and ``e`` pushes it further out. Returns ``(u, x_next, clipped)``.

    Parameters
    ----------
    e : float
        Error of the loop.
    x : float
        Integrator state.
    kpe : float
        Proportional gain.
    kit : float
        Increment of the integrator per unit error and period (K_i T_s).
    ff : float
        Feed-forward added to the output.
    lim : float
        Output limit, > 0 (clamping anti-windup).
    """
    u = kpe * e + x + ff
    if u > lim:
        return lim, (x + kit * e if e < 0.0 else x), True
    if u < -lim:
        return -lim, (x + kit * e if e > 0.0 else x), True
    return u, x + kit * e, False


#: The branches :func:`cascade_step` may take: both here; :func:`cascade_for` drops those
#: a controller's coefficients never take (:mod:`pmsmlab.variants`).
MAY_ROUND = MAY_MTPA = True


@nb.njit(cache=True)
def cascade_step(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """One step of the cascade (the step convention of :mod:`pmsmlab.control.base`).

    Speed PI on ``w_ref[k] − w_m`` → ``i_q*`` (clipped to ``±i_q_max``; with saliency the
    torque demand, mapped to the MTPA currents warm-started from the last ``i_q*``), then
    the d and q current PIs with the optional feed-forward, clipped to ``±v_max``.

    Parameters
    ----------
    c : numpy.ndarray
        Packed :class:`PICoefficients`.
    s : numpy.ndarray
        Packed :class:`PIState`, advanced in place.
    k : int
        Sample index into ``w_ref``.
    i_d, i_q, w_m, theta_e : float
        The sample (A, A, rad/s, rad; the angle is not used).
    w_ref : numpy.ndarray
        Speed reference (rad/s).

    Returns
    -------
    v_d, v_q : float
        The command (V).
    flags : int
        ``LIMIT_CURRENT`` and ``LIMIT_VOLTAGE`` bits.
    """
    c = c[0]
    s = s[0]
    if MAY_ROUND and c.round:
        return envelope_cascade(c, s, i_d, i_q, w_m, w_ref[k])
    u, s.x_w, lim_w = pi_update(w_ref[k] - w_m, s.x_w, c.kpe_w, c.kit_w, 0.0, c.i_q_max)
    if MAY_MTPA and c.mtpa:  # warm start from the last i_q* (kept in the state)
        i_d_ref, u = mtpa_solve(c.ke15 * u, c.lambda_m, c.dL, c.c_T, s.i_q_ref)
        e_d = i_d_ref - i_d
    else:  # i_d* = 0
        e_d = -i_d
    s.i_q_ref = u
    if c.feedforward:
        ff_d = -c.npLq * w_m * i_q
        ff_q = c.npLd * w_m * i_d + c.k_e * w_m
    else:
        ff_d = 0.0
        ff_q = 0.0
    v_d, s.x_d, lim_d = pi_update(e_d, s.x_d, c.kpe_d, c.kit_d, ff_d, c.v_max)
    v_q, s.x_q, lim_q = pi_update(u - i_q, s.x_q, c.kpe_q, c.kit_q, ff_q, c.v_max)
    flags = (LIMIT_CURRENT if lim_w else 0) | (LIMIT_VOLTAGE if lim_d or lim_q else 0)
    return v_d, v_q, flags


@functools.cache
def cascade_for(round_limit: bool, mtpa: bool) -> Any:
    """:func:`cascade_step` compiled with only the branches of coefficients with these
    ``round`` and ``mtpa`` flags (once per process; numba's cache keeps it).

    Parameters
    ----------
    round_limit, mtpa : bool
        :attr:`PICoefficients.round`, :attr:`PICoefficients.mtpa`.
    """
    flags = {"MAY_ROUND": round_limit, "MAY_MTPA": mtpa and not round_limit}
    suffix = "round" if round_limit else ("mtpa" if mtpa else "axes")
    return rebuild(sys.modules[__name__], ("cascade_step",), flags, suffix)["cascade_step"]


class CascadedPI(RecordController):
    """Speed PI → i_q*, i_d* = 0 (MTPA with saliency), current PIs → v_d, v_q (section III).

    Parameters
    ----------
    motor : Motor
        Motor, either form; used for the feed-forward terms (``L_d``, ``L_q``, ``k_e``,
        ``n_p``) and, with saliency, the MTPA map.
    T_s : float
        Control period (s).
    design : CascadeDesign
        Speed and current PI gains (:func:`~pmsmlab.control.pi_design.design_imc`).
    name : str
        Display name (``"PI-1"``, ``"PI-2"``).
    settings : PISettings, optional
        Discretization, limits, feed-forward and field weakening (its bandwidths are the
        design's inputs and are not read here); the defaults on ``motor`` when omitted
        (:func:`~pmsmlab.control.settings.defaults_for`: the paper's limits on its motor).
    U_max : float, optional
        The inverter's round voltage limit ``k_u V_dc/√3`` (V) of the default limits;
        default that of :class:`~pmsmlab.params.InverterParams`.
    **options
        Fields of :class:`~pmsmlab.control.settings.PISettings` replacing those of
        ``settings`` (``v_max`` (V), ``i_q_max`` (A), ``feedforward``, ``discretization``),
        validated by the dataclass.

    Attributes
    ----------
    i_q_ref : float
        The (clipped) ``i_q*`` of the last step (A).
    i_d_ref : float
        The ``i_d*`` on the MTPA curve at that ``i_q*`` (A): 0 without saliency.
    """

    step_function = cascade_step
    state_field = "pi.state"
    settings_class = PISettings

    def __init__(
        self,
        motor: Motor,
        T_s: float,
        design: CascadeDesign,
        name: str = "PI-1",
        settings: PISettings | None = None,
        U_max: float | None = None,
        **options: Any,
    ) -> None:
        if not isinstance(design, CascadeDesign):
            raise ParameterError("pi.design", f"must be a CascadeDesign, got {design!r}")
        base = settings or defaults_for(self.settings_class(), motor, options)
        self.options = dataclasses.replace(base, **options)
        self.settings = settings
        self.motor = motor
        self.T_s = positive("pi.T_s", T_s)
        self.design = design
        self.name = str(name)
        if design.w_ci >= math.pi / self.T_s:
            raise ParameterError(
                "design.w_ci",
                f"{design.w_ci:g} rad/s is at or above the Nyquist rate "
                f"pi/T_s = {math.pi / self.T_s:.6g} rad/s of this controller's period",
            )
        for loop, gains in (
            ("speed", design.speed),
            ("current", design.current),
            ("current_q", design.q_current),
        ):
            finite(f"design.{loop}.K_p", gains.K_p)
            finite(f"design.{loop}.K_i", gains.K_i)
        if U_max is not None:
            positive("pi.U_max", U_max)
        self.coef = pi_coefficients(motor, self.T_s, design, self.options, U_max)
        self.alpha = DISCRETIZATIONS[self.options.discretization]
        self.preview = 0
        self._set_records(self.coef, PIState())
        self.reset()

    def compiled_function(self) -> Any:
        return cascade_for(bool(self.coef.round), bool(self.coef.mtpa))

    @property
    def v_max(self) -> float:
        """Limit on each of ``|v_d|`` and ``|v_q|`` (V); with the round limit, ``U_max``."""
        return self.coef.v_max

    @property
    def i_q_max(self) -> float:
        """Limit on the speed PI's output ``u`` (A, ``T* = 1.5 k_e u``)."""
        return self.coef.i_q_max

    @property
    def round_limit(self) -> bool:
        """Whether the voltage limit is the round ``|v| <= U_max`` with d-axis priority."""
        return self.coef.round

    @property
    def fw_law(self) -> str:
        """The field-weakening law (``"off"`` with the paper's per-axis clip)."""
        return self.options.fw if self.coef.round else "off"

    @property
    def reference_model(self) -> DriveModel:
        """The reference generator's model (its ``U_max`` the regulated voltage, V)."""
        return self.coef.drive

    @property
    def feedforward(self) -> bool:
        """Whether the decoupling and back-EMF feed-forward is added."""
        return self.options.feedforward

    @property
    def discretization(self) -> str:
        """``"forward"``, ``"backward"`` or ``"tustin"``."""
        return self.options.discretization

    @property
    def mtpa(self) -> bool:
        """Whether the MTPA map is on (a motor with saliency)."""
        return self.coef.mtpa

    @property
    def i_q_ref(self) -> float:
        return float(self._s[0]["i_q_ref"])

    @property
    def i_d_ref(self) -> float:
        c = self.coef
        if c.round:
            return float(self._s[0]["i_d_ref"])
        return float(mtpa_i_d(self.i_q_ref, c.lambda_m, c.dL)) if c.mtpa else 0.0

    def get_state(self) -> np.ndarray:
        """``[x_ω, x_d, x_q, i_q*, Δi_d, i_d*]``: the three integrator states of the
        state-space form (module docstring), the last ``i_q*`` (for logging, and the start
        of the next MTPA solve), the voltage law's state and the last ``i_d*`` (A)."""
        return super().get_state()

    def linearize(self, i_d: float, i_q: float, w_m: float) -> LinearController:
        """The controller as a discrete LTI system when no limiter is active.

        State ``xc = [x_ω, x_d, x_q]`` (the integrator states), input
        ``u = [ω_ref(k), i_d(k), i_q(k), ω_m(k)]``, output ``[v_d, v_q]``, all deviations from
        the operating point. Without feed-forward and saliency the controller is linear, the
        operating point does not enter and the model reproduces :meth:`step` exactly. With
        saliency the MTPA map is linearized at the operating point's ``i_q``:
        ``δi_d* = c_d δu``, ``δi_q* = c_q δu`` (:func:`~pmsmlab.control.mtpa.mtpa_gains`;
        ``c_d = 0, c_q = 1`` without saliency). The feed-forward terms are bilinear; they
        are linearized at the given ``(i_d, i_q, ω_m)``::

            δv_d_ff = -n_p L_q (ω_m δi_q + i_q δω_m)
            δv_q_ff =  n_p L_d (ω_m δi_d + i_d δω_m) + k_e δω_m

        so the model is exact to first order (the neglected terms are ``n_p L δω_m δi``
        and the curvature of the MTPA map).

        Parameters
        ----------
        i_d : float
            d-axis current of the operating point (A).
        i_q : float
            q-axis current of the operating point (A).
        w_m : float
            Mechanical speed of the operating point (rad/s).
        """
        c = self.coef
        if c.round:
            return envelope_linear(c, self.T_s, float(i_d), float(i_q), float(w_m))
        kpe_w, kit_w = c.kpe_w, c.kit_w
        c_d, c_q = mtpa_gains(i_q, self.motor) if c.mtpa else (0.0, 1.0)
        # δu = kpe_w (δw_ref - δw_m) + δx_w; e_d = c_d δu - δi_d; e_q = c_q δu - δi_q
        u_x = np.array([1.0, 0.0, 0.0])
        u_u = np.array([kpe_w, 0.0, 0.0, -kpe_w])
        ed_x, ed_u = c_d * u_x, c_d * u_u + np.array([0.0, -1.0, 0.0, 0.0])
        eq_x, eq_u = c_q * u_x, c_q * u_u + np.array([0.0, 0.0, -1.0, 0.0])
        A = np.eye(3)
        A[1] += c.kit_d * ed_x
        A[2] += c.kit_q * eq_x
        B = np.zeros((3, 4))
        B[0] = kit_w * np.array([1.0, 0.0, 0.0, -1.0])
        B[1] = c.kit_d * ed_u
        B[2] = c.kit_q * eq_u
        C = np.array(
            [
                c.kpe_d * ed_x + np.array([0.0, 1.0, 0.0]),
                c.kpe_q * eq_x + np.array([0.0, 0.0, 1.0]),
            ]
        )
        D = np.vstack([c.kpe_d * ed_u, c.kpe_q * eq_u])
        if c.feedforward:
            D[0] += np.array([0.0, 0.0, -c.npLq * w_m, -c.npLq * i_q])
            D[1] += np.array([0.0, c.npLd * w_m, 0.0, c.npLd * i_d + c.k_e])
        return LinearController(A=A, B=B, C=C, D=D, T_s=self.T_s, preview=0)

    def describe(self) -> dict:
        d = self.design
        return (
            {
                "name": self.name,
                "type": "cascaded-pi",
                "T_s": self.T_s,
                "discretization": self.discretization,
                "anti_windup": "clamping",
                "v_max": self.v_max,
                "i_q_max": self.i_q_max,
                "voltage_limit": "round, d-axis priority" if self.round_limit else "per axis",
                "fw": self.fw_law,
                "feedforward": self.feedforward,
                "w_ci": d.w_ci,
                "w_cw": d.w_cw,
                "w_z": d.w_z,
                "speed_K_p": d.speed.K_p,
                "speed_K_i": d.speed.K_i,
                "current_K_p": d.current.K_p,
                "current_K_i": d.current.K_i,
            }
            | (
                {
                    "mtpa": self.mtpa,
                    "current_q_K_p": d.q_current.K_p,
                    "current_q_K_i": d.q_current.K_i,
                }
                if self.mtpa or d.current_q
                else {}
            )
            | self.settings_record()
        )
