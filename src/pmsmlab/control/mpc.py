"""Cascade-free multivariable MPC (paper section IV, Fig. 4).

One controller reads ``i_d``, ``i_q`` and ``ω_m`` and produces ``v_d`` and ``v_q`` directly.
At every sample ``k`` it

1. rebuilds the Euler prediction model ``A_D = I + T_s A_c(ω_r)``, ``B_D = T_s B_c`` at the
   measured ``ω_r = n_p ω_m`` (eq. 10) and the augmented model (eq. 14);
2. forms the augmented state ``x(k) = [x_D(k) − x_D(k−1), i_d(k), ω_m(k)]`` from the present
   and previous measurements (at the first step the Δ states are zero);
3. takes the first increment ``Δu(k)`` of the unconstrained optimum (eq. 19), with references
   ``i_d,ref = 0`` (with saliency: the MTPA ``i_d`` of the measured ``i_q``, and the model
   with ``L_d``, ``L_q`` and the torque linearized at the measured currents, docs/model.md) and
   ``ω_ref`` either constant over the horizon (MPC-1, ``preview=False``:
   all N references equal ``ω_ref(k)``) or the true future samples ``ω_ref(k+1..k+N)``
   (MPC-2, ``preview=True``);
4. applies ``u(k) = u(k−1) + Δu(k)`` limited to the inverter's ``|v| <= U_max`` with d-axis
   priority, or with the paper's settings clipped to ``±v_max`` on each axis (flag
   ``LIMIT_VOLTAGE``); the stored ``u(k−1)`` for the next step is the limited, applied input.

With a field-weakening law (``fw``) the ``i_d`` reference of step 3 is the reference
generator's (:mod:`pmsmlab.control.mpc_envelope`).

The matrices are in :mod:`pmsmlab.control.mpc_model`, the per-sample increment in
:mod:`pmsmlab.control.mpc_increment`; :func:`pmsmlab.control.mpc_records.mpc_coefficients`
builds the coefficient record :class:`pmsmlab.control.mpc_records.MPCCoefficients`, and
:func:`horizon_step` is the one compiled step over it and the state record
:class:`pmsmlab.control.mpc_records.MPCState` (:mod:`pmsmlab.control.base`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.control.base import LIMIT_VOLTAGE, STEP_FAILED, LinearController, RecordController
from pmsmlab.control.defaults import defaults_for
from pmsmlab.control.envelope_control import MPC_FW_HEADROOM
from pmsmlab.control.mpc_envelope import fw_references, limit_command
from pmsmlab.control.mpc_increment import first_increment
from pmsmlab.control.mpc_model import (
    augmented_model,
    check_hessian,
    discrete_model_dq,
    mpc_gain,
    prediction_matrices,
)
from pmsmlab.control.mpc_records import MPCCoefficients as MPCCoefficients  # re-exported
from pmsmlab.control.mpc_records import MPCState, mpc_coefficients
from pmsmlab.control.mpc_variants import step_for
from pmsmlab.control.mtpa import mtpa_i_d, mtpa_slope
from pmsmlab.control.operating_limits import DriveModel
from pmsmlab.control.prediction import exact_model_dq
from pmsmlab.control.settings import MPCSettings
from pmsmlab.errors import ParameterError
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import positive

#: What :data:`~pmsmlab.control.base.STEP_FAILED` means for the MPC.
NOT_POSITIVE_DEFINITE = (
    "the Hessian H'ΛH + Γ of eq. (19) is not positive definite at the measured speed"
)


@nb.njit(cache=True, inline="always")
def references(c, w_ref, k, first, i_q):
    """``Y_ref`` over the horizon (shape (2N,)): the speed entries ``w_ref[first ..
    first+N-1]`` with preview (an unpadded end holds the last value), else ``w_ref[k]``;
    the i_d entries the MTPA value of the measured ``i_q`` (A) with saliency, else 0.

    Parameters
    ----------
    c : record
        :class:`MPCCoefficients`.
    w_ref : numpy.ndarray
        Speed reference (rad/s).
    k, first : int
        The present sample and the first predicted one.
    i_q : float
        Measured q current (A).
    """
    N = c.N
    Y = np.zeros(2 * N)
    n_w = w_ref.shape[0]
    for j in range(N):
        if c.preview:
            i = first + j
            Y[2 * j + 1] = w_ref[i] if i < n_w else w_ref[n_w - 1]
        else:
            Y[2 * j + 1] = w_ref[k]
    if c.mtpa:
        i_d_ref = mtpa_i_d(i_q, c.lambda_m, c.dL)
        for j in range(N):
            Y[2 * j] = i_d_ref
    return Y


@nb.njit(cache=True, inline="always")
def delta_state(s, i_d, i_q, w_m):
    """The Δ part of the augmented state ``x(k) = [x_D(k) − x_D(k−1), i_d(k), ω_m(k)]``
    (eq. 14) from the sample and the state record (zero at the first step).

    Parameters
    ----------
    s : record
        :class:`MPCState` (or the delay-compensated one): ``x_D(k−1)`` and ``started``.
    i_d, i_q, w_m : float
        The sample ``x_D(k)`` (A, A, rad/s).
    """
    if s.started != 0.0:
        return i_d - s.i_d, i_q - s.i_q, w_m - s.w_m
    return 0.0, 0.0, 0.0


@nb.njit(cache=True, error_model="numpy")
def horizon_step(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """One step of the MPC (module docstring; the convention of
    :mod:`pmsmlab.control.base`).

    Parameters
    ----------
    c : numpy.ndarray
        Packed :class:`MPCCoefficients`.
    s : numpy.ndarray
        Packed :class:`MPCState`, advanced in place.
    k : int
        Sample index into ``w_ref``.
    i_d, i_q, w_m, theta_e : float
        The sample (A, A, rad/s, rad; the angle is not used).
    w_ref : numpy.ndarray
        Speed reference (rad/s), padded by the horizon with preview.

    Returns
    -------
    v_d, v_q : float
        ``u(k) = u(k−1) + Δu(k)`` clipped to ``±v_max`` (V); NaN when the Hessian is not
        positive definite (``STEP_FAILED``, the state untouched).
    flags : int
        ``LIMIT_VOLTAGE`` when clipped.
    """
    c = c[0]
    s = s[0]
    x0, x1, x2 = delta_state(s, i_d, i_q, w_m)
    Y = references(c, w_ref, k, k + 1, i_q)
    delta_min = fw_references(c, s, Y, i_d, i_q, w_m)
    dv_d, dv_q, ok = first_increment(c, c.n_p * w_m, (x0, x1, x2, i_d, w_m), Y, i_q)
    if not ok:
        return np.nan, np.nan, STEP_FAILED
    v_d, v_q, limited = limit_command(c, s, s.v_d + dv_d, s.v_q + dv_q, w_m, delta_min)
    s.v_d = v_d
    s.v_q = v_q
    s.i_d = i_d
    s.i_q = i_q
    s.w_m = w_m
    s.started = 1.0
    return v_d, v_q, LIMIT_VOLTAGE if limited else 0


class MPC(RecordController):
    """Unconstrained state-space MPC on the augmented Δu model, receding horizon.

    Parameters
    ----------
    motor : Motor
        Motor (either form) whose Euler model is the prediction model.
    T_s : float
        Control period (s).
    name : str
        Display name (``"MPC-1"``, ``"MPC-2"``).
    preview : bool
        False (MPC-1): the reference is held over the horizon. True (MPC-2): the controller
        reads ``ω_ref[k+1 .. k+N]`` and :attr:`preview` is set to N so that the engine pads
        the reference.
    settings : MPCSettings, optional
        Horizons ``N, M`` (paper: 8 and 2), weights ``λ_id, λ_ω`` of the i_d and speed
        errors (eq. 15; 1 and 0.1) and ``γ_vd, γ_vq`` of the input increments (0.5/200²
        each), the clip ``v_max`` (V) and the prediction model (``"euler"``, the paper's,
        or ``"exact"``, :mod:`pmsmlab.control.prediction`); the defaults when omitted.
    **options
        Fields of :class:`~pmsmlab.control.settings.MPCSettings` replacing those of
        ``settings``, validated by the dataclass.

    Raises
    ------
    ParameterError
        An invalid setting (by the dataclass: ``mpc.N``, ``mpc.M``, ``mpc.lam_id`` ...), a
        non-positive ``T_s``, ``preview`` not a bool, or weights for which the Hessian
        ``Hᵀ Λ̄ H + Γ̄`` is not positive definite (``mpc.weights``, checked at ``ω_r = 0``).
    """

    step_function = horizon_step

    def compiled_function(self) -> Any:
        fn = type(self).step_function
        return step_for(fn.py_func.__module__, fn.py_func.__name__, self.coef)

    step_failure = NOT_POSITIVE_DEFINITE
    state_field = "mpc.state"
    settings_class: type = MPCSettings

    def __init__(
        self,
        motor: Motor,
        T_s: float,
        name: str = "MPC-1",
        preview: bool = False,
        settings: Any = None,
        U_max: float | None = None,
        **options: Any,
    ) -> None:
        base = settings or defaults_for(self.settings_class(), motor, options)
        self.options = dataclasses.replace(base, **options)
        self.settings = settings
        self.U_max = None if U_max is None else positive("mpc.U_max", U_max)
        self.motor = motor
        self.T_s = positive("mpc.T_s", T_s)
        self.name = str(name)
        if not isinstance(preview, bool):
            raise ParameterError("mpc.preview", f"must be true or false, got {preview!r}")
        self.use_preview = preview
        self.preview = self.N if preview else 0
        self.coef = mpc_coefficients(
            motor, self.T_s, self.options, preview, self._v_max(), self.U_max, self.headroom
        )
        self._check_hessian()
        self._set_records(self.coef, self._initial_state())
        self.reset()

    #: The field weakening's headroom below ``U_max`` (the command moves about 1 % from
    #: sample to sample under switched modulation; the round limit is hard).
    headroom: float = MPC_FW_HEADROOM

    def _v_max(self) -> float | None:
        return self.options.v_max

    @property
    def fw_law(self) -> str:
        """The field-weakening law of the ``i_d`` reference."""
        return self.options.fw

    @property
    def reference_model(self) -> DriveModel:
        """The reference generator's model (its ``U_max`` the regulated voltage, V)."""
        return self.coef.drive

    def _initial_state(self) -> NamedTuple:
        return MPCState()

    def __getattr__(self, name: str) -> Any:
        """The settings' fields as attributes (``N``, ``M``, ``lam_id``, ..., ``v_max``,
        ``prediction``)."""
        options = self.__dict__.get("options")
        if options is not None and name in getattr(options, "__dataclass_fields__", ()):
            return getattr(options, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def mtpa(self) -> bool:
        """Whether the i_d reference is the MTPA value (a motor with saliency)."""
        return self.coef.mtpa

    def _check_hessian(self) -> None:
        A, B, C = self._augmented(0.0)
        check_hessian(prediction_matrices(A, B, C, self.N, self.M)[0], self.options)

    def _discrete(
        self, w_r: float, i_d: float = 0.0, i_q: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``A_D, B_D, C_D`` of the chosen prediction model (Euler or exact) at ``w_r``
        (rad/s), the torque linearized at ``(i_d, i_q)`` (A) with saliency."""
        m = self.motor
        model = exact_model_dq if self.prediction == "exact" else discrete_model_dq
        return model(
            float(w_r),
            m.R,
            m.L_d,
            m.L_q,
            m.J,
            m.B_m,
            m.k_e,
            float(m.n_p),
            self.T_s,
            float(i_d),
            float(i_q),
        )

    def _augmented(
        self, w_r: float, i_d: float = 0.0, i_q: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return augmented_model(*self._discrete(w_r, i_d, i_q))

    def matrices(self, w_r: float, i_d: float = 0.0, i_q: float = 0.0) -> dict[str, np.ndarray]:
        """The MPC's matrices at electrical speed ``w_r`` (rad/s) and, with saliency, the
        currents ``i_d, i_q`` (A) of the torque linearization, for inspection.

        Parameters
        ----------
        w_r : float
            Electrical speed (rad/s).
        i_d, i_q : float
            Currents of the torque linearization (A); unused without saliency.

        Returns
        -------
        dict
            ``A_D, B_D, C_D``: Euler model (eqs. 10, 11); ``A, B, C``: augmented model
            (eq. 14); ``H`` (2N×2M, eq. 20) and ``Phi`` (2N×5, eq. 21); ``K`` (2M×2N): the
            full gain ``(Hᵀ Λ̄ H + Γ̄)⁻¹ Hᵀ Λ̄`` of eq. (19), of which :meth:`step` applies
            rows 0-1.
        """
        A_D, B_D, C_D = self._discrete(w_r, i_d, i_q)
        A, B, C = augmented_model(A_D, B_D, C_D)
        H, Phi = prediction_matrices(A, B, C, self.N, self.M)
        K = mpc_gain(H, self.lam_id, self.lam_w, self.gam_vd, self.gam_vq, self.N)
        return {
            "A_D": A_D,
            "B_D": B_D,
            "C_D": C_D,
            "A": A,
            "B": B,
            "C": C,
            "H": H,
            "Phi": Phi,
            "K": K,
        }

    def _reference_slope(self, K1: np.ndarray, i_q: float) -> np.ndarray:
        """``s K₁ E_d``: the first-order change of ``Δu(k)`` per A of ``i_q(k)`` through the
        MTPA i_d reference (zero without saliency)."""
        if not self.mtpa:
            return np.zeros(2)
        return mtpa_slope(float(i_q), self.coef.lambda_m, self.coef.dL) * K1[:, 0::2].sum(axis=1)

    def get_state(self) -> np.ndarray:
        """``[v_d(k−1), v_q(k−1), i_d(k−1), i_q(k−1), ω_m(k−1), started]``: the applied
        input and the measurement of the previous step, and 1.0 once a step has run."""
        return super().get_state()

    def linearize(self, i_d: float, i_q: float, w_m: float) -> LinearController:
        """The MPC as a discrete LTI system around a steady state, limiter inactive.

        The gain ``K₁`` (rows 0-1 of eq. 19) and ``Φ`` are taken at the operating point's
        ``ω_r = n_p ω_m``. :meth:`step` rebuilds them at the measured speed, but at a steady
        state of the controller (``i_d = 0``, ``ω_ref = ω_m``, ``x_D(k) = x_D(k−1)``) the
        predicted error ``Y_ref − Φ x`` is zero, and ``Φ(ω_r) x`` is the stacked ``y`` for
        every ``ω_r`` when the Δ states are zero, so the dependence of gain and ``Φ`` on
        ``ω_r`` drops out to first order: the model is the exact first-order expansion of
        :meth:`step`, and exactly :meth:`step` with the gain frozen. ``i_d`` and ``i_q``
        therefore do not enter (the equilibrium has ``i_d = 0``). With saliency the gain is
        taken at the operating point's currents as well (same argument: the error it
        multiplies is zero), and the MTPA reference ``i_d,ref(i_q(k))`` adds its slope
        ``s = d i_d/d i_q`` times ``K₁ E_d`` to the ``i_q(k)`` column (``E_d`` places it in
        the i_d entries of ``Y_ref``).

        State ``xc = [v_d(k−1), v_q(k−1), i_d(k−1), i_q(k−1), ω_m(k−1)]``; input
        ``u = [ω_ref(k), ..., ω_ref(k+preview), i_d(k), i_q(k), ω_m(k)]`` (``preview = 0`` for
        MPC-1, N for MPC-2, whose ``ω_ref(k)`` column is zero); output ``[v_d, v_q](k)``; all
        deviations. With ``Φ = [Φ_Δ | Φ_y]`` (columns of the Δ states and of ``y``) and
        ``E`` placing the references in ``Y_ref``::

            Δu(k) = K₁ (E w_ref − Φ_Δ (x_D(k) − x_D(k−1)) − Φ_y C_D x_D(k))
            u(k)  = u(k−1) + Δu(k)

        Parameters
        ----------
        i_d : float
            d-axis current of the operating point (A).
        i_q : float
            q-axis current of the operating point (A).
        w_m : float
            Mechanical speed of the operating point (rad/s).
        """
        w_r = self.coef.n_p * float(w_m)
        mats = self.matrices(w_r, i_d, i_q)
        K1 = mats["K"][:2]
        Phi = mats["Phi"]
        P_d, P_y = Phi[:, :3], Phi[:, 3:]
        C_D = mats["C_D"]
        N = self.N
        n_ref = self.preview + 1
        E = np.zeros((2 * N, n_ref))
        for j in range(N):
            E[2 * j + 1, j + 1 if self.preview else 0] = 1.0
        Kx = K1 @ P_d  # coefficient of x_D(k−1)
        Km = -K1 @ (P_d + P_y @ C_D)  # coefficient of x_D(k)
        Km[:, 1] += self._reference_slope(K1, i_q)
        Kr = K1 @ E
        A = np.zeros((5, 5))
        A[:2, :2] = np.eye(2)
        A[:2, 2:] = Kx
        B = np.zeros((5, n_ref + 3))
        B[:2, :n_ref] = Kr
        B[:2, n_ref:] = Km
        B[2:, n_ref:] = np.eye(3)
        C = A[:2].copy()
        D = B[:2].copy()
        return LinearController(A=A, B=B, C=C, D=D, T_s=self.T_s, preview=self.preview)

    def describe(self) -> dict:
        return {
            "name": self.name,
            "type": "mpc",
            "T_s": self.T_s,
            "N": self.N,
            "M": self.M,
            "lam_id": self.lam_id,
            "lam_w": self.lam_w,
            "gam_vd": self.gam_vd,
            "gam_vq": self.gam_vq,
            "v_max": self.coef.v_max,
            "preview": self.use_preview,
            "prediction_model": (
                "Euler" if self.prediction == "euler" else "exact ZOH (rotating voltage)"
            )
            + " at measured w_r",
            "prediction": self.prediction,
            "constraints": "none (clipped)",
        } | self.settings_record()
