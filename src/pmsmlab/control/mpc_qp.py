"""Constrained cascade-free MPC: the paper's cost on the SVM hexagon, solved as a QP by DAQP.

The paper's MPC (:class:`pmsmlab.control.mpc.MPC`) takes the unconstrained optimum of eq.
(19) and clips each axis to ±200 V afterwards; it has no current limit. This controller keeps
the paper's model (eqs. 12-14), cost (16), horizons and weights, and at every sample solves::

    min  ½ ΔUᵀ (Hᵀ Λ̄ H + Γ̄) ΔU − (Y_ref − Φ x₀)ᵀ Λ̄ H ΔU  + ½ ρ_q s² + ρ_l s
    s.t. u(k+j) inside the SVM hexagon of V_dc at its modulator angle,  j = 0..M−1
         |i_dq(k+l)| <= I_max (inscribed polygon) + s,                     l = 1..N
         s >= 0

(:mod:`pmsmlab.control.mpc_qp_build`, :mod:`pmsmlab.control.constraints`), a dense QP of the
``2M`` increments and one slack. The current limit is soft: with the exact-penalty weight
``ρ_l`` the slack is zero whenever the limit can be met, and the QP is always feasible
(the hexagon is never empty and the increments are otherwise free). With no constraint
active the solution is eq. (19) itself.

Angles: the input ``u(k+j)`` is applied during ``[t_{k+j+d}, t_{k+j+d+1}]`` (``d`` periods of
computation delay) and turned into αβ at the middle of that period, so its hexagon is
rotated into dq at ``θ_e(k) + (j + d + 0.5) ω_r T_s`` with the measured angle and speed.
The engine passes the measured ``θ_e(k)`` (:attr:`reads_angle`).

Delay: with ``n_delay = d > 0`` the prediction starts from ``x(k+d|k)``, predicted with the
``d`` commands already committed (for ``d = 1`` exactly the one-step prediction of
:class:`pmsmlab.control.mpc_delay.DelayCompensatedMPC`), and the references are those at
``k+d+1 .. k+d+N``.

Solver: DAQP (dual active set, Arnström et al. 2022), one :class:`daqp.Model` workspace per
controller; each sample updates its data without a ``sense`` argument, which DAQP documents
as reusing the complete state (active set) of the previous solve: the warm start. If a solve
does not return an optimum (exit flag < 1) the previous input is held, the sample is flagged
:data:`~pmsmlab.control.base.QP_FAILED` and counted (the first one also raises a
``RuntimeWarning``), and the next sample starts cold.
"""

from __future__ import annotations

import functools
import math
import warnings
from importlib.metadata import PackageNotFoundError, version
from typing import Any

import daqp
import numpy as np

from pmsmlab.control.base import (
    LIMIT_CURRENT,
    LIMIT_VOLTAGE,
    QP_FAILED,
    CompiledStep,
    LinearController,
)
from pmsmlab.control.envelope_control import (
    FW_FREE,
    FW_HEADROOM,
    FW_VOLTAGE,
    fw_step,
    magnitude,
)
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_envelope import free_weight, qp_fw_reference
from pmsmlab.control.mpc_qp_build import (
    INF,
    RHO_L,
    RHO_Q,
    active_summary,
    build_qp,
    check_size,
    qp_constants,
)
from pmsmlab.control.mpc_qp_step import compiled_step as compiled_qp_step
from pmsmlab.control.mpc_qp_step import start_state
from pmsmlab.control.mtpa import mtpa_i_d
from pmsmlab.control.settings import ConstrainedMPCSettings
from pmsmlab.errors import ParameterError
from pmsmlab.params.motor import Motor
from pmsmlab.params.validation import positive


@functools.cache
def _daqp_version() -> str:
    try:
        return version("daqp")
    except PackageNotFoundError:  # pragma: no cover - built from source
        return "unknown version"


class ConstrainedMPC(MPC):
    """The paper's MPC with hexagon voltage and soft current constraints (module docstring).

    Its :meth:`step` is written in Python (DAQP called through its Python interface); the
    engine's compiled loop runs the same step compiled (:meth:`compiled_step`, DAQP's C
    solver called from it); the parent gives the model, the settings and the linear model
    of the unconstrained law.

    Parameters
    ----------
    motor : Motor
        Motor whose model is the prediction model.
    T_s : float
        Control period (s).
    name : str
        Display name (``"MPC-1c"``, ``"MPC-2c"``).
    preview : bool
        As for :class:`~pmsmlab.control.mpc.MPC`.
    settings : ConstrainedMPCSettings, optional
        Horizons, weights, prediction, the current limit ``i_max`` (A) and the hexagon
        ``margin`` in ``[0, 1)`` (the edges at ``(1 − margin) V_dc/√3``); ``**options``
        replace its fields (validated by the dataclass).
    V_dc : float
        DC-link voltage of the hexagon (V).
    n_delay : int
        Periods of computation delay of the inverter (0 or more).
    n_sides : int
        Sides of the inscribed current polygon, >= 3 (default 12).

    Raises
    ------
    ParameterError
        An invalid setting (by the dataclass), ``mpc.V_dc`` <= 0, ``mpc.n_delay``
        negative, ``mpc.n_sides`` < 3, or a QP larger than
        :data:`~pmsmlab.control.mpc_qp_build.MAX_QP_VARIABLES` /
        :data:`~pmsmlab.control.mpc_qp_build.MAX_QP_ROWS` (``mpc.M`` / ``mpc.N``).
    """

    reads_angle = True
    settings_class = ConstrainedMPCSettings
    #: The field weakening's headroom: the hexagon beyond its inscribed circle takes the
    #: command's ripple.
    headroom = FW_HEADROOM

    def __init__(
        self,
        motor: Motor,
        T_s: float,
        name: str = "MPC-1c",
        preview: bool = False,
        settings: Any = None,
        V_dc: float = 540.0,
        n_delay: int = 0,
        n_sides: int = 12,
        U_max: float | None = None,
        **options: Any,
    ) -> None:
        super().__init__(
            motor, T_s, name=name, preview=preview, settings=settings, U_max=U_max, **options
        )
        self.V_dc = positive("mpc.V_dc", V_dc)
        self.current_limit = float(motor.I_max if self.options.i_max is None else self.i_max)
        if self.options.margin is None:  # the inscribed circle at U_max = k_u V_dc/√3
            U = self.coef.drive.U_max / (1.0 - self.headroom)
            self.hexagon_margin = max(0.0, 1.0 - U / (self.V_dc / math.sqrt(3.0)))
        else:
            self.hexagon_margin = float(self.margin)
        if isinstance(n_delay, bool) or not isinstance(n_delay, int) or n_delay < 0:
            raise ParameterError("mpc.n_delay", f"must be a whole number >= 0, got {n_delay!r}")
        if isinstance(n_sides, bool) or not isinstance(n_sides, int) or n_sides < 3:
            raise ParameterError("mpc.n_sides", f"must be a whole number >= 3, got {n_sides!r}")
        check_size(self.N, self.M, n_sides)
        self.n_delay = n_delay
        self.n_sides = n_sides
        self.preview = self.N + n_delay if self.use_preview else 0
        self._x = np.zeros(5)  # augmented state, reused every step
        self._Y = np.zeros(2 * self.N)  # Y_ref; the i_d entries stay 0 without MTPA
        self._setup_qp()
        self.reset()

    def _v_max(self) -> float:
        return math.inf  # the hexagon replaces the clip

    def _setup_qp(self) -> None:
        N, M = self.N, self.M
        nz = 2 * M + 1
        self._n_volt = 6 * M
        rows = self._n_volt + self.n_sides * N
        self._G = np.zeros((nz, nz))
        self._f = np.zeros(nz)
        self._Acon = np.zeros((rows, nz))
        self._bu = np.zeros(nz + rows)
        self._bl = np.full(nz + rows, -INF)
        self._bl[0] = 0.0  # s >= 0
        self.qp = qp_constants(
            self.options, self.V_dc, self.n_sides, self.current_limit, self.hexagon_margin
        )
        self._poly = self.qp.poly
        self._poly_b = self.qp.poly_b
        self._hex_b = self.qp.hex_b
        self._weights = self.qp.weights
        self._u_prev = np.zeros(2)
        self._i_base = np.zeros(2)
        self._model = daqp.Model()
        self._ready = False  # set up the workspace at next solve

    def reset(self) -> None:
        self._v_d = self._v_q = 0.0  # u(k−1)
        self._i_d = self._i_q = self._w_m = 0.0  # x_D(k−1)
        self._started = False
        self.flags = 0
        d = getattr(self, "n_delay", 0)
        self._hist = np.zeros((d + 1, 2))  # u(k−1), u(k−2), ..., u(k−d−1): applied commands
        self.theta_e = 0.0
        self._ready = False
        # samples, iterations, max iterations, voltage / current active, slack used,
        # not converged (counts over the run since the last reset)
        self._counts = np.zeros(7, dtype=np.int64)
        self._first_failed: int | None = None
        self._x_fw = 0.0  # the voltage law's Δi_d (A)

    # ---- the per-sample QP -----------------------------------------------------------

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

    def _set_reference(self, w_ref: np.ndarray, k: int, first: int, i_q: float) -> None:
        """``Y_ref``: the speed entries ``w_ref[first .. first+N-1]`` with preview (an
        unpadded end holds the last value), else ``w_ref[k]`` over the whole horizon; the
        i_d entries the MTPA value of the measured ``i_q`` (A) with saliency, else 0."""
        if self.use_preview:
            seg = w_ref[first : first + self.N]
            if seg.shape[0] < self.N:
                seg = np.concatenate([seg, np.full(self.N - seg.shape[0], w_ref[-1])])
            self._Y[1::2] = seg
        else:
            self._Y[1::2] = w_ref[k]
        if self.mtpa:
            self._Y[0::2] = mtpa_i_d(i_q, self.coef.lambda_m, self.coef.dL)

    def _start_state(
        self, x: np.ndarray, A: np.ndarray, B: np.ndarray, i_d: float, i_q: float
    ) -> np.ndarray:
        """``x(k+d|k)`` from the measured augmented state and the ``d`` committed commands;
        sets ``i(k+d|k)`` (the measured currents plus the predicted Δ currents) as the
        base of the current predictions."""
        return start_state(A, B, x, self._hist, self.n_delay, i_d, i_q, self._i_base)

    def _solve(self) -> tuple[np.ndarray | None, int, np.ndarray]:
        m = self._model
        if not self._ready:
            m.setup(self._G, self._f, self._Acon, self._bu, self._bl)
            self._ready = True
        else:
            m.update(H=self._G, f=self._f, A=self._Acon, bupper=self._bu)
        z, _, exitflag, info = m.solve()
        if exitflag < 1:
            self._ready = False  # next sample starts cold
            return None, int(info["iterations"]), info["lam"]
        return z, int(info["iterations"]), info["lam"]

    def step(
        self, k: int, i_d: float, i_q: float, w_m: float, w_ref: np.ndarray
    ) -> tuple[float, float]:
        """One control step: build the QP at the measured state and solve it.

        Parameters
        ----------
        k : int
            Sample index; the present reference is ``w_ref[k]``.
        i_d, i_q : float
            Sampled dq currents (A).
        w_m : float
            Sampled mechanical speed (rad/s).
        w_ref : numpy.ndarray
            Speed reference at every sample (rad/s), padded by :attr:`preview`.

        Returns
        -------
        v_d, v_q : float
            ``u(k)`` (V), applied after ``n_delay`` periods; the previous one if the solver
            gave no optimum. The angle ``θ_e(k)`` (rad) is read from :attr:`theta_e`, set by
            the engine.
        """
        x = self._measure(i_d, i_q, w_m)
        w_r = self.coef.n_p * w_m
        A, B, _ = self._augmented(w_r, i_d, i_q)
        x0 = self._start_state(x, A, B, i_d, i_q)
        self._set_reference(w_ref, k, k + 1 + self.n_delay, i_q)
        self._u_prev[0], self._u_prev[1] = self._v_d, self._v_q
        drive, law = self.coef.drive, self.coef.fw
        delta_min = qp_fw_reference(law, self._Y, i_d, i_q, w_r, self._x_fw, drive)
        if law == FW_FREE:
            self._weights[0] = free_weight(self.lam_id, self._u_prev, drive.U_max)
        dtheta = w_r * self.T_s
        build_qp(
            A,
            B,
            x0,
            self._i_base,
            self._Y,
            self._u_prev,
            self.theta_e + (self.n_delay + 0.5) * dtheta,
            dtheta,
            self._weights,
            self._hex_b,
            self._poly,
            self._poly_b,
            self.N,
            self.M,
            self._G,
            self._f,
            self._Acon,
            self._bu,
        )
        z, iters, lam = self._solve()
        if law == FW_VOLTAGE and z is not None:
            v = magnitude(self._v_d + z[1], self._v_q + z[2])
            self._x_fw = fw_step(self._x_fw, v, self.w_fw, w_r, self.T_s, delta_min, drive)
        return self._record(k, z, iters, lam, i_d, i_q, w_m)

    @property
    def stats(self) -> dict:
        """Solver counters since the last :meth:`reset`: ``samples``, ``iterations``
        (total), ``max_iterations``, samples with a ``voltage_active`` / ``current_active``
        constraint, with the current ``slack_used`` (> 1e-9 A), ``not_converged`` samples
        and the first of them (``first_not_converged_k``, None if none)."""
        keys = (
            "samples",
            "iterations",
            "max_iterations",
            "voltage_active",
            "current_active",
            "slack_used",
            "not_converged",
        )
        d: dict = {k: int(v) for k, v in zip(keys, self._counts, strict=True)}
        d["first_not_converged_k"] = self._first_failed
        return d

    def _record(
        self,
        k: int,
        z: np.ndarray | None,
        iters: int,
        lam: np.ndarray,
        i_d: float,
        i_q: float,
        w_m: float,
    ) -> tuple[float, float]:
        c = self._counts
        c[0] += 1
        c[1] += iters
        if iters > c[2]:
            c[2] = iters
        if z is None:
            c[6] += 1
            if self._first_failed is None:
                self._first_failed = int(k)
                warnings.warn(
                    f"{self.name}: the QP solver returned no optimum at sample {k} "
                    "(previous input held; every such sample is flagged "
                    "qp-failed and counted in qp_stats)",
                    RuntimeWarning,
                    stacklevel=3,
                )
            self.flags = QP_FAILED
            v_d, v_q = self._v_d, self._v_q  # hold the previous input
        else:
            n_v, n_i = active_summary(lam, self._f.shape[0], self._n_volt)
            self.flags = (LIMIT_VOLTAGE if n_v else 0) | (LIMIT_CURRENT if n_i else 0)
            if self.flags:
                c[3] += n_v > 0
                c[4] += n_i > 0
                c[5] += z[0] > 1e-9
            v_d = self._v_d + float(z[1])
            v_q = self._v_q + float(z[2])
        h = self._hist
        if h.shape[0] > 1:
            h[1:] = h[:-1]
        h[0, 0] = v_d
        h[0, 1] = v_q
        self._v_d, self._v_q = v_d, v_q
        self._i_d, self._i_q, self._w_m = i_d, i_q, w_m
        return v_d, v_q

    def compiled_step(self) -> CompiledStep:
        """This step compiled, calling DAQP's C solver (:mod:`pmsmlab.control.mpc_qp_step`),
        on this controller's state."""
        return compiled_qp_step(self)

    # ---- state, linear model, description ---------------------------------------------

    def get_state(self) -> np.ndarray:
        """``[u(k−1), ..., u(k−d−1) (2 each), i_d(k−1), i_q(k−1), ω_m(k−1), started,
        Δi_d]`` (V, A, A, rad/s, -, A: the voltage law's state); the solver's warm start is
        not part of it (the next solve after a :meth:`set_state` starts cold, with the same
        solution)."""
        started = 1.0 if self._started else 0.0
        return np.concatenate(
            [self._hist.ravel(), [self._i_d, self._i_q, self._w_m, started, self._x_fw]]
        )

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state of :meth:`get_state` (the next solve starts cold).

        Parameters
        ----------
        state : numpy.ndarray
            ``2 (n_delay + 1) + 5`` entries.
        """
        s = np.asarray(state, dtype=float)
        n = 2 * (self.n_delay + 1) + 5
        if s.shape != (n,):
            raise ParameterError("mpc.state", f"must have {n} entries, got shape {s.shape}")
        self._hist[:] = s[: n - 5].reshape(-1, 2)
        self._v_d, self._v_q = float(self._hist[0, 0]), float(self._hist[0, 1])
        self._i_d, self._i_q, self._w_m = (float(v) for v in s[n - 5 : n - 2])
        self._started = bool(s[n - 2])
        self._x_fw = float(s[n - 1])
        self._ready = False

    def unconstrained(self) -> MPC:
        """The same MPC without constraints (the paper's for ``n_delay = 0``, the
        delay-compensated one for ``n_delay = 1``), for :meth:`linearize` and tests."""
        kw: dict[str, Any] = {
            "N": self.N,
            "M": self.M,
            "lam_id": self.lam_id,
            "lam_w": self.lam_w,
            "gam_vd": self.gam_vd,
            "gam_vq": self.gam_vq,
            "preview": self.use_preview,
            "prediction": self.prediction,
            "v_max": 1e12,
            "fw": "off",
        }
        if self.n_delay == 0:
            return MPC(self.motor, self.T_s, name=self.name, **kw)
        if self.n_delay == 1:
            return DelayCompensatedMPC(self.motor, self.T_s, name=self.name, **kw)
        raise NotImplementedError(f"{self.name}: no linear model for n_delay = {self.n_delay}")

    def linearize(self, i_d: float, i_q: float, w_m: float) -> LinearController:
        """The unconstrained law's linear model (valid while no constraint is active).

        Parameters
        ----------
        i_d, i_q : float
            Operating currents (A); they do not enter (see the parent).
        w_m : float
            Operating speed (rad/s).

        Returns
        -------
        LinearController
            :meth:`pmsmlab.control.mpc.MPC.linearize` or, with one period of delay,
            :meth:`pmsmlab.control.mpc_delay.DelayCompensatedMPC.linearize`.
        """
        return self.unconstrained().linearize(i_d, i_q, w_m)

    def describe(self) -> dict:
        d = super().describe()
        d.update(
            type="mpc-qp",
            preview=self.use_preview,
            v_max=None,
            V_dc=self.V_dc,
            i_max=self.current_limit,
            fw=self.fw,
            margin=self.hexagon_margin,
            n_delay=self.n_delay,
            n_sides=self.n_sides,
            constraints=(
                f"SVM hexagon of V_dc (margin {self.hexagon_margin:g}) over M steps; "
                f"|i_dq| <= {self.current_limit:g} A ({self.n_sides}-gon, soft) over "
                "N steps"
            ),
            solver=f"DAQP {_daqp_version()}",
            slack_weights={"rho_q": RHO_Q, "rho_l": RHO_L},
            qp_stats=self.stats,
        )
        return d
