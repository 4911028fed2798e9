"""Cascade-free multivariable MPC (paper section IV, Fig. 4).

One controller reads ``i_d``, ``i_q`` and ``ω_m`` and produces ``v_d`` and ``v_q`` directly.
At every sample ``k`` it

1. rebuilds the Euler prediction model ``A_D = I + T_s A_c(ω_r)``, ``B_D = T_s B_c`` at the
   measured ``ω_r = n_p ω_m`` (eq. 10) and the augmented model (eq. 14);
2. forms the augmented state ``x(k) = [x_D(k) − x_D(k−1), i_d(k), ω_m(k)]`` from the present
   and previous measurements (at the first step the Δ states are zero);
3. takes the first increment ``Δu(k)`` of the unconstrained optimum (eq. 19), with references
   ``i_d,ref = 0`` (with saliency: the MTPA ``i_d`` of the measured ``i_q``, and the model
   with ``L_d``, ``L_q`` and the torque linearized at the measured currents, beyond.md) and
   ``ω_ref`` either constant over the horizon (MPC-1, ``preview=False``:
   all N references equal ``ω_ref(k)``) or the true future samples ``ω_ref(k+1..k+N)``
   (MPC-2, ``preview=True``);
4. applies ``u(k) = u(k−1) + Δu(k)`` clipped to ``±v_max`` on each axis (flag
   ``LIMIT_VOLTAGE``); the stored ``u(k−1)`` for the next step is the clipped, applied input.

The math lives in :mod:`pmsmlab.control.mpc_model`.
"""

from __future__ import annotations

import numpy as np

from pmsmlab.control.base import LIMIT_VOLTAGE, Controller, LinearController
from pmsmlab.control.mpc_model import (
    augmented_model,
    discrete_model_dq,
    mpc_gain,
    mpc_increment,
    pack_params,
    prediction_matrices,
)
from pmsmlab.control.mtpa import mtpa_i_d, mtpa_slope
from pmsmlab.control.prediction import check_prediction, exact_model_dq, model_increment
from pmsmlab.control.settings import MPCSettings, check_horizons
from pmsmlab.errors import ParameterError
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import non_negative, positive


def _horizon(field: str, value: object) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(field, f"must be a whole number of samples, got {value!r}")
    if value < 1:
        raise ParameterError(field, f"must be >= 1, got {value}")
    return value


def clip(v: float, lim: float) -> tuple[float, bool]:
    """``v`` clipped to ``[−lim, lim]`` (V) and whether it was clipped.

    Parameters
    ----------
    v : float
        Voltage (V).
    lim : float
        Limit (V), > 0.
    """
    if v > lim:
        return lim, True
    if v < -lim:
        return -lim, True
    return v, False


class MPC(Controller):
    """Unconstrained state-space MPC on the augmented Δu model, receding horizon.

    Parameters
    ----------
    motor : Motor
        Motor (either form) whose Euler model is the prediction model.
    T_s : float
        Control period (s).
    name : str
        Display name (``"MPC-1"``, ``"MPC-2"``).
    N, M : int
        Prediction and control horizons, ``1 <= M <= N`` (paper: 8 and 2).
    lam_id, lam_w : float
        Weights of the i_d and speed prediction errors, ``Λ = diag(λ_id, λ_ω)`` (eq. 15),
        >= 0 (paper: 1 and 0.1).
    gam_vd, gam_vq : float
        Weights of the input increments, ``Γ = diag(γ_vd, γ_vq)``, >= 0
        (paper: 0.5/200² each).
    v_max : float
        Limit on each of ``|v_d|`` and ``|v_q|`` (V).
    preview : bool
        False (MPC-1): the reference is held over the horizon. True (MPC-2): the controller
        reads ``ω_ref[k+1 .. k+N]`` and :attr:`preview` is set to N so that the engine pads
        the reference.
    prediction : {"euler", "exact"}
        Prediction model: the paper's Euler model (eqs. 10-11, default, the compiled fused
        path) or the exact one-period map of :mod:`pmsmlab.control.prediction`.

    Raises
    ------
    ParameterError
        Horizons not whole numbers >= 1 or ``M > N`` (``mpc.N``, ``mpc.M``), a negative
        weight (``mpc.lam_id`` ...), a non-positive ``T_s`` or ``v_max``, or weights for
        which the Hessian ``Hᵀ Λ̄ H + Γ̄`` is not positive definite (``mpc.weights``,
        checked at ``ω_r = 0``).
    """

    def __init__(
        self,
        motor: Motor,
        T_s: float,
        name: str = "MPC-1",
        N: int = MPCSettings.N,
        M: int = MPCSettings.M,
        lam_id: float = MPCSettings.lam_id,
        lam_w: float = MPCSettings.lam_w,
        gam_vd: float = MPCSettings.gam_vd,
        gam_vq: float = MPCSettings.gam_vq,
        v_max: float = MPCSettings.v_max,
        preview: bool = False,
        prediction: str = MPCSettings.prediction,
    ) -> None:
        self.motor = motor
        self.prediction = check_prediction("mpc.prediction", prediction)
        self.T_s = positive("mpc.T_s", T_s)
        self.name = str(name)
        self.N = _horizon("mpc.N", N)
        self.M = _horizon("mpc.M", M)
        check_horizons(self.N, self.M)
        self.lam_id = non_negative("mpc.lam_id", lam_id)
        self.lam_w = non_negative("mpc.lam_w", lam_w)
        self.gam_vd = non_negative("mpc.gam_vd", gam_vd)
        self.gam_vq = non_negative("mpc.gam_vq", gam_vq)
        self.v_max = positive("mpc.v_max", v_max)
        if not isinstance(preview, bool):
            raise ParameterError("mpc.preview", f"must be true or false, got {preview!r}")
        self.use_preview = preview
        self.preview = self.N if preview else 0
        self._n_p = float(motor.n_p)
        self._params = pack_params(
            motor.R,
            motor.L_d,
            motor.J,
            motor.B_m,
            motor.k_e,
            motor.n_p,
            self.T_s,
            self.lam_id,
            self.lam_w,
            self.gam_vd,
            self.gam_vq,
            L_q=motor.L_q,
        )
        self.mtpa = motor.L_d != motor.L_q
        self._lam_m = motor.lambda_m
        self._dL = motor.L_q - motor.L_d
        self._check_hessian()
        self._x = np.zeros(5)  # augmented state, reused every step
        self._Y = np.zeros(2 * self.N)  # Y_ref; the i_d entries stay 0 without MTPA
        self._w_ref_view = self._Y[1::2]
        self._i_d_ref_view = self._Y[0::2]
        self.reset()

    def _check_hessian(self) -> None:
        A, B, C = self._augmented(0.0)
        H, _ = prediction_matrices(A, B, C, self.N, self.M)
        lam = np.tile([self.lam_id, self.lam_w], self.N)
        gam = np.tile([self.gam_vd, self.gam_vq], self.M)
        G = H.T @ (lam[:, None] * H) + np.diag(gam)
        eig = np.linalg.eigvalsh(G)
        if not eig[0] > 1e-12 * max(eig[-1], 1e-300):
            raise ParameterError("mpc.weights", self._hessian_reason(eig))

    def _hessian_reason(self, eig: np.ndarray) -> str:
        """Why the Hessian of eq. (19) is refused, and which weights to change."""
        weights = (
            f"N={self.N}, M={self.M}, lam_id={self.lam_id:g}, lam_w={self.lam_w:g}, "
            f"gam_vd={self.gam_vd:g}, gam_vq={self.gam_vq:g}"
        )
        if min(self.gam_vd, self.gam_vq) == 0.0 and not eig[0] > 0.0:
            return (
                f"the Hessian H'ΛH + Γ of eq. (19) is singular (smallest eigenvalue "
                f"{eig[0]:.3g}) with {weights}: make gam_vd and gam_vq > 0"
            )
        big = "lam_w" if self.lam_w >= self.lam_id else "lam_id"
        return (
            f"the Hessian H'ΛH + Γ of eq. (19) is ill-conditioned (condition number "
            f"{eig[-1] / max(eig[0], 1e-300):.3g} > 1e12) with {weights}: the weights "
            f"span too many decades; lower {big} or raise gam_vd and gam_vq"
        )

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

    def _increment(self, w_r: float, x: np.ndarray, i_q: float = 0.0) -> tuple[float, float]:
        """First increment of eq. (19) from the augmented state ``x`` and ``Y_ref``, the
        torque linearized at ``(x[3], i_q)`` with saliency."""
        if self.prediction == "euler":
            return mpc_increment(w_r, self._params, x, self._Y, self.N, self.M, i_q)
        return model_increment(
            *self._discrete(w_r, x[3], i_q),
            x,
            self._Y,
            (self.lam_id, self.lam_w, self.gam_vd, self.gam_vq),
            self.N,
            self.M,
        )

    def _set_i_d_reference(self, i_q: float) -> None:
        """The i_d entries of ``Y_ref``: the MTPA value of the measured ``i_q`` (A) over the
        horizon with saliency; they stay 0 without."""
        if self.mtpa:
            self._i_d_ref_view[:] = mtpa_i_d(i_q, self._lam_m, self._dL)

    def reset(self) -> None:
        self._v_d = 0.0
        self._v_q = 0.0
        self._i_d = 0.0
        self._i_q = 0.0
        self._w_m = 0.0
        self._started = False
        self.flags = 0

    def _measure(self, i_d: float, i_q: float, w_m: float) -> np.ndarray:
        """Fill the augmented state ``x(k) = [Δi_d, Δi_q, Δω_m, i_d, ω_m]`` (eq. 14) from the
        new sample and the stored previous one (Δ = 0 at the first step); returns it."""
        x = self._x
        if self._started:
            x[0] = i_d - self._i_d
            x[1] = i_q - self._i_q
            x[2] = w_m - self._w_m
        else:
            x[0] = x[1] = x[2] = 0.0
            self._started = True
        x[3] = i_d
        x[4] = w_m
        return x

    def _set_reference(self, w_ref: np.ndarray, k: int, first: int) -> None:
        """Speed entries of ``Y_ref``: ``w_ref[first .. first+N-1]`` with preview (an
        unpadded end holds the last value), else ``w_ref[k]`` over the whole horizon."""
        if self.use_preview:
            seg = w_ref[first : first + self.N]
            if seg.shape[0] < self.N:
                seg = np.concatenate([seg, np.full(self.N - seg.shape[0], w_ref[-1])])
            self._w_ref_view[:] = seg
        else:
            self._w_ref_view[:] = w_ref[k]

    def _apply(
        self, dv_d: float, dv_q: float, i_d: float, i_q: float, w_m: float
    ) -> tuple[float, float]:
        """``u(k) = u(k−1) + Δu`` clipped at ±v_max; stores the applied (clipped) input
        and the sample for the next step, sets ``flags``."""
        v_d, lim_d = clip(self._v_d + dv_d, self.v_max)
        v_q, lim_q = clip(self._v_q + dv_q, self.v_max)
        self.flags = LIMIT_VOLTAGE if (lim_d or lim_q) else 0
        self._v_d, self._v_q = v_d, v_q
        self._i_d, self._i_q, self._w_m = i_d, i_q, w_m
        return v_d, v_q

    def step(
        self, k: int, i_d: float, i_q: float, w_m: float, w_ref: np.ndarray
    ) -> tuple[float, float]:
        x = self._measure(i_d, i_q, w_m)
        self._set_reference(w_ref, k, k + 1)
        if self.mtpa:
            self._set_i_d_reference(i_q)
        dv_d, dv_q = self._increment(self._n_p * w_m, x, i_q)
        return self._apply(dv_d, dv_q, i_d, i_q, w_m)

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
        return mtpa_slope(float(i_q), self._lam_m, self._dL) * K1[:, 0::2].sum(axis=1)

    def get_state(self) -> np.ndarray:
        """``[v_d(k−1), v_q(k−1), i_d(k−1), i_q(k−1), ω_m(k−1), started]``: the applied
        input and the measurement of the previous step, and 1.0 once a step has run."""
        return np.array(
            [self._v_d, self._v_q, self._i_d, self._i_q, self._w_m, 1.0 if self._started else 0.0]
        )

    def set_state(self, state: np.ndarray) -> None:
        s = np.asarray(state, dtype=float)
        if s.shape != (6,):
            raise ParameterError("mpc.state", f"must have 6 entries, got shape {s.shape}")
        self._v_d, self._v_q, self._i_d, self._i_q, self._w_m = (float(v) for v in s[:5])
        self._started = bool(s[5])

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
        w_r = self._n_p * float(w_m)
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

    def compiled(self):
        """The compiled loop of this controller (:mod:`pmsmlab.control.mpc_compiled`), or
        None where only the Python path exists (the constrained MPC, other subclasses)."""
        from pmsmlab.control.mpc_compiled import compiled_mpc

        return compiled_mpc(self)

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
            "v_max": self.v_max,
            "preview": self.use_preview,
            "prediction_model": (
                "Euler" if self.prediction == "euler" else "exact ZOH (rotating voltage)"
            )
            + " at measured w_r",
            "prediction": self.prediction,
            "constraints": "none (clipped)",
        } | self.settings_record()
