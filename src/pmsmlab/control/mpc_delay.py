"""The cascade-free MPC of section IV, compensated for one period of computation delay.

With ``InverterParams(delay=True)`` the voltage ``u(k)`` computed at sample ``k`` is applied
during ``[t_{k+1}, t_{k+2}]``; during ``[t_k, t_{k+1}]`` the plant still receives ``u(k−1)``.
The paper's MPC (:class:`pmsmlab.control.mpc.MPC`) predicts as if ``u(k)`` acted at once,
and with the delay its linear closed loop is unstable (a pole at ``|z| ≈ 1.17`` at 5 rad/s,
20 N m). :class:`DelayCompensatedMPC` keeps the paper's Δu-augmented Euler model (eqs.
12-14), cost (16) and unconstrained optimum (19) unchanged, and only moves the point the
optimisation starts from one sample ahead, to the state the already committed voltage will
produce (a Smith-predictor-like one-step prediction with the controller's own model).

At every sample ``k``, with ``x_D = [i_d, i_q, ω_m]`` (A, A, rad/s), ``y = [i_d, ω_m]``,
``u = [v_d, v_q]`` (V) and ``A, B`` of eq. (14) at the measured ``ω_r = n_p ω_m(k)``
(rad/s):

1. augmented state from the measurements, as in the parent:
   ``x(k) = [x_D(k) − x_D(k−1); y(k)]`` (zero Δ part at the first step);
2. one-step prediction with the increment that starts being applied now::

       x(k+1|k) = A x(k) + B (u(k−1) − u(k−2))

3. the unconstrained optimum (19) from ``x(k+1|k)``, whose first increment is
   ``Δu(k+1) = u(k) − u(k−1)`` (the increment of the applied voltage at ``t_{k+1}``)::

       ΔU* = (Hᵀ Λ̄ H + Γ̄)⁻¹ Hᵀ Λ̄ (Y_ref − Φ x(k+1|k))

   with ``Y_ref`` the references at ``k+2 .. k+1+N`` (``i_d,ref = 0``; the speed reference
   held at ``ω_ref(k)`` for MPC-1d, the true samples ``ω_ref(k+2 .. k+1+N)`` for MPC-2d);
4. ``u(k) = u(k−1) + Δu`` clipped to ``±v_max`` per axis (flag ``LIMIT_VOLTAGE``); the
   clipped, applied values are stored as ``u(k−1)``, ``u(k−2)`` for the next samples.

Because the law still integrates increments and the prediction starts from the measured
output, a steady state of the loop has zero predicted error whatever the constant load:
the loop stays offset-free.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.control.base import LIMIT_VOLTAGE, STEP_FAILED, LinearController
from pmsmlab.control.mpc import MPC, delta_state, references
from pmsmlab.control.mpc_envelope import fw_references, limit_command
from pmsmlab.control.mpc_increment import first_increment
from pmsmlab.control.mpc_model import augmented_model, discrete_model_dq
from pmsmlab.control.prediction import exact_model_dq
from pmsmlab.params.motor import Motor


class DelayMPCState(NamedTuple):
    """The compensated MPC's state as seen from the next sample ``k``: the last two applied
    (clipped) commands ``u(k−1)``, ``u(k−2)`` (V), the previous measurement (A, A, rad/s),
    ``started`` (1.0 once a step has run) and the voltage law's ``Δi_d`` ``x_fw`` (A)."""

    v_d: float = 0.0
    v_q: float = 0.0
    v_d2: float = 0.0
    v_q2: float = 0.0
    i_d: float = 0.0
    i_q: float = 0.0
    w_m: float = 0.0
    started: float = 0.0
    x_fw: float = 0.0


@nb.njit(cache=True)
def one_step_prediction(c, w_r, i_d, i_q, x_aug, dv_d, dv_q):
    """``x(k+1|k) = A x(k) + B (u(k−1) − u(k−2))`` (module docstring, step 2) with the
    augmented model (eq. 14) of the prediction model at ``w_r`` (rad/s) and the measured
    currents (A).

    Parameters
    ----------
    c : record
        :class:`pmsmlab.control.mpc.MPCCoefficients`.
    w_r : float
        Measured electrical speed (rad/s).
    i_d, i_q : float
        Measured currents (A).
    x_aug : numpy.ndarray, shape (5,)
        ``x(k)``.
    dv_d, dv_q : float
        ``u(k−1) − u(k−2)`` (V).
    """
    if c.exact:
        A_D, B_D, C_D = exact_model_dq(
            w_r, c.R, c.L_d, c.L_q, c.J, c.B_m, c.k_e, c.n_p, c.T_s, i_d, i_q
        )
    else:
        A_D, B_D, C_D = discrete_model_dq(
            w_r, c.R, c.L_d, c.L_q, c.J, c.B_m, c.k_e, c.n_p, c.T_s, i_d, i_q
        )
    A, B, _ = augmented_model(A_D, B_D, C_D)
    du = np.empty(2)
    du[0] = dv_d
    du[1] = dv_q
    return A @ x_aug + B @ du


@nb.njit(cache=True)
def delayed_horizon_step(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """One step of the compensated MPC (module docstring; the convention of
    :mod:`pmsmlab.control.base`).

    Parameters
    ----------
    c : numpy.ndarray
        Packed :class:`pmsmlab.control.mpc.MPCCoefficients`.
    s : numpy.ndarray
        Packed :class:`DelayMPCState`, advanced in place.
    k : int
        Sample index into ``w_ref``.
    i_d, i_q, w_m, theta_e : float
        The sample (A, A, rad/s, rad; the angle is not used).
    w_ref : numpy.ndarray
        Speed reference (rad/s), padded by ``N + 1`` with preview.

    Returns
    -------
    v_d, v_q : float
        ``u(k)`` (V), applied from ``t_{k+1}``; NaN with ``STEP_FAILED`` when the Hessian
        is not positive definite.
    flags : int
        ``LIMIT_VOLTAGE`` when clipped.
    """
    c = c[0]
    s = s[0]
    x0, x1, x2 = delta_state(s, i_d, i_q, w_m)
    w_r = c.n_p * w_m
    x = np.empty(5)
    x[0], x[1], x[2], x[3], x[4] = x0, x1, x2, i_d, w_m
    x_p = one_step_prediction(c, w_r, i_d, i_q, x, s.v_d - s.v_d2, s.v_q - s.v_q2)
    Y = references(c, w_ref, k, k + 2, i_q)
    delta_min = fw_references(c, s, Y, i_d, i_q, w_m)
    dv_d, dv_q, ok = first_increment(c, w_r, (x_p[0], x_p[1], x_p[2], x_p[3], x_p[4]), Y, i_q)
    if not ok:
        return np.nan, np.nan, STEP_FAILED
    s.v_d2 = s.v_d
    s.v_q2 = s.v_q
    v_d, v_q, limited = limit_command(c, s, s.v_d + dv_d, s.v_q + dv_q, w_m, delta_min)
    s.v_d = v_d
    s.v_q = v_q
    s.i_d = i_d
    s.i_q = i_q
    s.w_m = w_m
    s.started = 1.0
    return v_d, v_q, LIMIT_VOLTAGE if limited else 0


class DelayCompensatedMPC(MPC):
    """The paper's MPC predicting across one period of computation delay.

    Meant for an inverter with ``delay=True`` (the voltage computed at sample ``k`` is
    applied during ``[t_{k+1}, t_{k+2}]``). Without the delay it compensates a delay that is
    not there and the loop is unstable (measured: linear closed-loop pole ``|z| = 2.47`` at
    5 rad/s, 20 N m; the tracking run sits on the ±200 V limits below 7 rad/s) — use
    :class:`~pmsmlab.control.mpc.MPC` then.

    With the delay, measured largest closed-loop pole at 20 N m: 0.807 (5 rad/s), 0.835
    (10 rad/s), against 1.168 and 1.232 for the uncompensated MPC. The one-step prediction
    uses the Euler model, whose error grows with ``ω_r T_s``; the compensated loop loses
    stability near 21.4 rad/s (``ω_r T_s ≈ 0.51`` rad; |z| = 1.21 at 30 rad/s, a pole at
    ``z ≈ −1``), whereas the paper's MPC without delay stays stable there. The law is also
    unstable on its own (controller eigenvalue ≈ 1.5): it is stable only with the plant.

    The law (module docstring): ``x(k+1|k) = A x(k) + B (u(k−1) − u(k−2))``, then eq. (19)
    from ``x(k+1|k)`` for ``Δu = u(k) − u(k−1)``, ``u(k) = sat(u(k−1) + Δu)``. The model
    ``A, B`` (eq. 14), the horizons and weights are the parent's, and so is the increment
    (:func:`~pmsmlab.control.mpc_increment.first_increment`). Both the one-step
    prediction and the gain use the speed measured at ``k`` (``ω_r = n_p ω_m(k)``), not the
    predicted ``ω_m(k+1|k)``: within one period the speed changes by a small fraction, and
    the difference is a second-order effect at a steady state (see :meth:`linearize`).

    Parameters
    ----------
    motor : Motor
        Motor whose Euler model is the prediction model.
    T_s : float
        Control period (s).
    name : str
        Display name (``"MPC-1d"``, ``"MPC-2d"``).
    preview : bool
        False (MPC-1d): the speed reference ``ω_ref(k)`` is held over the horizon. True
        (MPC-2d): the controller reads ``ω_ref(k+2 .. k+1+N)``, the samples at which its
        predictions fall, and :attr:`preview` is ``N + 1`` so the engine pads the reference.
    settings : MPCSettings, optional
        As for :class:`~pmsmlab.control.mpc.MPC` (horizons, weights, the clip, the model of
        the one-step prediction and of the horizon); ``**options`` replace its fields.

    Raises
    ------
    ParameterError
        As :class:`~pmsmlab.control.mpc.MPC`.
    """

    step_function = delayed_horizon_step

    def __init__(
        self,
        motor: Motor,
        T_s: float,
        name: str = "MPC-1d",
        preview: bool = False,
        settings: Any = None,
        U_max: float | None = None,
        **options: Any,
    ) -> None:
        super().__init__(
            motor, T_s, name=name, preview=preview, settings=settings, U_max=U_max, **options
        )
        self.preview = self.N + 1 if self.use_preview else 0

    def _initial_state(self) -> NamedTuple:
        return DelayMPCState()

    def get_state(self) -> np.ndarray:
        """``[v_d(k−1), v_q(k−1), v_d(k−2), v_q(k−2), i_d(k−1), i_q(k−1), ω_m(k−1),
        started]`` as seen from the next sample ``k``: the last two applied (clipped)
        commands (V), the previous measurement (A, A, rad/s), and 1.0 once a step has run.

        With the delay, ``u(k−1)`` is the voltage the inverter holds pending; a snapshot of
        a consistent drive has it equal to the plant's pending voltage.
        """
        return super().get_state()

    def linearize(self, i_d: float, i_q: float, w_m: float) -> LinearController:
        """The compensated MPC as a discrete LTI system around a steady state, limiter
        inactive, with ``A, B, K₁, Φ`` frozen at the operating point's ``ω_r = n_p ω_m``.

        As for the parent, this is both :meth:`step` with the gain frozen and the exact
        first-order expansion of :meth:`step`: at a steady state the Δ states and
        ``u(k−1) − u(k−2)`` are zero, so ``x(k+1|k) = A(ω_r) [0; y] = [0; y]`` for every
        ``ω_r``, ``Φ(ω_r) x(k+1|k)`` is the stacked ``y`` and the predicted error is zero;
        the dependence of ``A``, ``Φ`` and ``K₁`` on the measured speed drops out to first
        order. ``i_d`` and ``i_q`` do not enter without saliency; with it, as for the parent
        (the gain at the operating currents, and the MTPA reference's slope on ``i_q(k)``).

        State ``xc = [u(k−1) (2), u(k−2) (2), x_D(k−1) (3)]`` (V, V, A, A, rad/s); input
        ``u = [ω_ref(k), ..., ω_ref(k+preview), i_d(k), i_q(k), ω_m(k)]`` (``preview = 0``
        for MPC-1d, ``N + 1`` for MPC-2d, whose ``ω_ref(k)`` and ``ω_ref(k+1)`` columns are
        zero); output ``u(k) = [v_d, v_q]``; all deviations. With ``x(k) = T_m x_D(k) +
        T_p x_D(k−1)``, ``T_m = [I₃; C_D]``, ``T_p = [−I₃; 0]``, ``P_A = K₁ Φ A``,
        ``P_B = K₁ Φ B`` and ``E`` placing the references in ``Y_ref``::

            u(k) = (I − P_B) u(k−1) + P_B u(k−2) − P_A T_p x_D(k−1)
                   + K₁ E w_ref − P_A T_m x_D(k)

        Parameters
        ----------
        i_d : float
            d-axis current of the operating point (A).
        i_q : float
            q-axis current of the operating point (A).
        w_m : float
            Mechanical speed of the operating point (rad/s).
        """
        mats = self.matrices(self.coef.n_p * float(w_m), i_d, i_q)
        K1, Phi = mats["K"][:2], mats["Phi"]
        A_aug, B_aug, C_D = mats["A"], mats["B"], mats["C_D"]
        N = self.N
        n_ref = self.preview + 1
        E = np.zeros((2 * N, n_ref))
        for j in range(N):
            E[2 * j + 1, j + 2 if self.use_preview else 0] = 1.0
        P_A = K1 @ Phi @ A_aug
        P_B = K1 @ Phi @ B_aug
        T_m = np.vstack([np.eye(3), C_D])
        T_p = np.vstack([-np.eye(3), np.zeros((2, 3))])
        A = np.zeros((7, 7))
        A[:2, :2] = np.eye(2) - P_B
        A[:2, 2:4] = P_B
        A[:2, 4:] = -P_A @ T_p
        A[2:4, :2] = np.eye(2)
        B = np.zeros((7, n_ref + 3))
        B[:2, :n_ref] = K1 @ E
        B[:2, n_ref:] = -P_A @ T_m
        B[:2, n_ref + 1] += self._reference_slope(K1, i_q)
        B[4:, n_ref:] = np.eye(3)
        return LinearController(
            A=A, B=B, C=A[:2].copy(), D=B[:2].copy(), T_s=self.T_s, preview=self.preview
        )

    def describe(self) -> dict:
        d = super().describe()
        d.update(
            type="mpc-delay",
            prediction_model=d["prediction_model"] + ", one-step prediction "
            "x(k+1|k) = A x(k) + B (u(k-1) - u(k-2))",
            delay_compensation="one period (for InverterParams(delay=True))",
        )
        return d
