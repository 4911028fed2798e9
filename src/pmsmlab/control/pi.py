"""Cascaded PI field-oriented control (paper section III, Fig. 1).

The speed PI turns the speed error into the q-current reference ``i_q*`` (the d reference is
``i_d* = 0``, MTPA for a surface PMSM); two current PIs with the same gains turn the current
errors into ``v_d`` and ``v_q``. Gains come from :func:`pmsmlab.control.pi_design.design_imc`.

With saliency (``L_d != L_q``, beyond.md) the speed PI's output ``u`` is the torque demand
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

import math

import numpy as np

from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE, Controller, LinearController
from pmsmlab.control.mtpa import mtpa_gains, mtpa_solve
from pmsmlab.control.pi_design import CascadeDesign
from pmsmlab.control.settings import PISettings
from pmsmlab.errors import ParameterError
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import finite, positive

#: Discretizations of the PI integrator and their ``α`` (see the module docstring).
DISCRETIZATIONS: dict[str, float] = {"forward": 0.0, "backward": 1.0, "tustin": 0.5}


def pi_step(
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


class CascadedPI(Controller):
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
    v_max : float
        Limit on each of ``|v_d|`` and ``|v_q|`` (V).
    i_q_max : float
        Limit on ``|i_q*|`` (A). The paper gives none; 20 A does not bind in its
        experiments (30 N m needs 3.6 A).
    feedforward : bool
        Add the decoupling and back-EMF feed-forward (module docstring).
    discretization : str
        ``"forward"``, ``"backward"`` or ``"tustin"`` (module docstring).

    Attributes
    ----------
    i_q_ref : float
        The (clipped) ``i_q*`` of the last step (A).
    i_d_ref : float
        The ``i_d*`` of the last step (A): 0, or the MTPA value with saliency.
    """

    def __init__(
        self,
        motor: Motor,
        T_s: float,
        design: CascadeDesign,
        name: str = "PI-1",
        v_max: float = PISettings.v_max,
        i_q_max: float = PISettings.i_q_max,
        feedforward: bool = PISettings.feedforward,
        discretization: str = PISettings.discretization,
    ) -> None:
        if not isinstance(design, CascadeDesign):
            raise ParameterError("pi.design", f"must be a CascadeDesign, got {design!r}")
        if discretization not in DISCRETIZATIONS:
            raise ParameterError(
                "pi.discretization",
                f"must be one of {', '.join(DISCRETIZATIONS)}, got {discretization!r}",
            )
        if not isinstance(feedforward, bool):
            raise ParameterError("pi.feedforward", f"must be true or false, got {feedforward!r}")
        self.motor = motor
        self.T_s = positive("pi.T_s", T_s)
        self.design = design
        self.name = str(name)
        self.v_max = positive("pi.v_max", v_max)
        self.i_q_max = positive("pi.i_q_max", i_q_max)
        self.feedforward = feedforward
        self.discretization = discretization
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
        alpha = DISCRETIZATIONS[discretization]
        self.alpha = alpha
        # Discrete coefficients: u = kpe e + x, x += kit e.
        self._kit_w = design.speed.K_i * self.T_s
        self._kpe_w = design.speed.K_p + alpha * self._kit_w
        self._kit_i = design.current.K_i * self.T_s
        self._kpe_i = design.current.K_p + alpha * self._kit_i
        self._kit_q = design.q_current.K_i * self.T_s
        self._kpe_q = design.q_current.K_p + alpha * self._kit_q
        self._npLd = motor.n_p * motor.L_d
        self._npLq = motor.n_p * motor.L_q
        self._ke = motor.k_e
        self.mtpa = motor.L_d != motor.L_q
        self._ke15 = 1.5 * motor.k_e
        self._lam_m, self._dL, self._c_T = motor.lambda_m, motor.L_q - motor.L_d, 1.5 * motor.n_p
        self.preview = 0
        self.reset()

    def reset(self) -> None:
        self._x_w = 0.0
        self._x_d = 0.0
        self._x_q = 0.0
        self.i_q_ref = 0.0
        self.i_d_ref = 0.0
        self.flags = 0

    def step(
        self, k: int, i_d: float, i_q: float, w_m: float, w_ref: np.ndarray
    ) -> tuple[float, float]:
        # Plain floats throughout: this runs once per simulated millisecond.
        u, self._x_w, lim_w = pi_step(
            float(w_ref[k]) - w_m, self._x_w, self._kpe_w, self._kit_w, 0.0, self.i_q_max
        )
        if self.mtpa:  # warm start from the last i_q* (kept in the state)
            i_d_ref, u = mtpa_solve(self._ke15 * u, self._lam_m, self._dL, self._c_T, self.i_q_ref)
            self.i_d_ref = i_d_ref
            e_d = i_d_ref - i_d
        else:  # i_d* = 0
            e_d = -i_d
        self.i_q_ref = u
        if self.feedforward:
            ff_d = -self._npLq * w_m * i_q
            ff_q = self._npLd * w_m * i_d + self._ke * w_m
        else:
            ff_d = ff_q = 0.0
        v_d, self._x_d, lim_d = pi_step(e_d, self._x_d, self._kpe_i, self._kit_i, ff_d, self.v_max)
        v_q, self._x_q, lim_q = pi_step(
            u - i_q, self._x_q, self._kpe_q, self._kit_q, ff_q, self.v_max
        )
        self.flags = (LIMIT_CURRENT if lim_w else 0) | (LIMIT_VOLTAGE if lim_d or lim_q else 0)
        return v_d, v_q

    def get_state(self) -> np.ndarray:
        """``[x_ω, x_d, x_q, i_q*]``: the three integrator states of the state-space form
        (module docstring) and the last ``i_q*`` (for logging, and the start of the next
        MTPA solve)."""
        return np.array([self._x_w, self._x_d, self._x_q, self.i_q_ref])

    def set_state(self, state: np.ndarray) -> None:
        s = np.asarray(state, dtype=float)
        if s.shape != (4,):
            raise ParameterError("pi.state", f"must have 4 entries, got shape {s.shape}")
        self._x_w, self._x_d, self._x_q, self.i_q_ref = (float(v) for v in s)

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
        kpe_w, kit_w = self._kpe_w, self._kit_w
        c_d, c_q = mtpa_gains(i_q, self.motor) if self.mtpa else (0.0, 1.0)
        # δu = kpe_w (δw_ref - δw_m) + δx_w; e_d = c_d δu - δi_d; e_q = c_q δu - δi_q
        u_x = np.array([1.0, 0.0, 0.0])
        u_u = np.array([kpe_w, 0.0, 0.0, -kpe_w])
        ed_x, ed_u = c_d * u_x, c_d * u_u + np.array([0.0, -1.0, 0.0, 0.0])
        eq_x, eq_u = c_q * u_x, c_q * u_u + np.array([0.0, 0.0, -1.0, 0.0])
        A = np.eye(3)
        A[1] += self._kit_i * ed_x
        A[2] += self._kit_q * eq_x
        B = np.zeros((3, 4))
        B[0] = kit_w * np.array([1.0, 0.0, 0.0, -1.0])
        B[1] = self._kit_i * ed_u
        B[2] = self._kit_q * eq_u
        C = np.array(
            [
                self._kpe_i * ed_x + np.array([0.0, 1.0, 0.0]),
                self._kpe_q * eq_x + np.array([0.0, 0.0, 1.0]),
            ]
        )
        D = np.vstack([self._kpe_i * ed_u, self._kpe_q * eq_u])
        if self.feedforward:
            D[0] += np.array([0.0, 0.0, -self._npLq * w_m, -self._npLq * i_q])
            D[1] += np.array([0.0, self._npLd * w_m, 0.0, self._npLd * i_d + self._ke])
        return LinearController(A=A, B=B, C=C, D=D, T_s=self.T_s, preview=0)

    def compiled(self):
        """The compiled loop of this controller (:mod:`pmsmlab.control.pi_compiled`); None
        for a subclass (which may change :meth:`step`)."""
        if type(self) is not CascadedPI:
            return None
        from pmsmlab.control.pi_compiled import CompiledPI

        return CompiledPI(self)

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
