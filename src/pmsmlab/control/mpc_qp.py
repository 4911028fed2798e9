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

Solver: DAQP (dual active set, Arnström et al. 2022), its C library called from the one
compiled step (:mod:`pmsmlab.control.mpc_qp_step`, :mod:`pmsmlab.control.daqp_c`), one
workspace per controller with :class:`daqp.Model`'s default settings: a cold sample sets it
up, every other one updates its data without a ``sense`` argument, which DAQP documents as
reusing the complete state (active set) of the previous solve: the warm start. If a solve
does not return an optimum (exit flag < 1) the previous input is held, the sample is flagged
:data:`~pmsmlab.control.base.QP_FAILED` and counted (the first one also raises a
``RuntimeWarning``), and the next sample starts cold.
"""

from __future__ import annotations

import functools
import math
import warnings
import weakref
from importlib.metadata import PackageNotFoundError, version
from typing import Any

import numpy as np

from pmsmlab.control import daqp_c
from pmsmlab.control.base import CompiledStep, LinearController
from pmsmlab.control.envelope_control import FW_HEADROOM
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_qp_build import RHO_L, RHO_Q, check_size, qp_constants
from pmsmlab.control.mpc_qp_step import QPArrays, QPCoefficients, qp_records, qp_step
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

    Its step is :func:`~pmsmlab.control.mpc_qp_step.qp_step` over the records of
    :func:`~pmsmlab.control.mpc_qp_step.qp_records`, from Python (:meth:`step`) and in the
    engine's compiled loop alike (:mod:`pmsmlab.control.base`); the parent gives the model,
    the settings and the linear model of the unconstrained law.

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
        self.qp = qp_constants(
            self.options, self.V_dc, self.n_sides, self.current_limit, self.hexagon_margin
        )
        c, s = qp_records(self._c, n_delay, self.qp, self.N, self.M, daqp_c.default_settings())
        self._set_qp_records(c, s)
        self.reset()

    step_function = qp_step

    def compiled_function(self) -> Any:
        return qp_step

    def _set_qp_records(self, c: Any, s: QPArrays) -> None:
        """Take the records (``_s0`` the packed initial :class:`QPState`); DAQP's
        allocations in the workspace are freed with the controller."""
        self._c, self._s, self._s0 = c, s, s.state.copy()
        self._entry = None
        self._warned = False
        weakref.finalize(self, daqp_c.release, s.work, s.meta)

    @property
    def coefficients(self) -> QPCoefficients:
        """The coefficient record (copies of its arrays)."""
        return QPCoefficients(*(a.copy() for a in self._c))

    @property
    def state(self) -> QPArrays:
        """The state record (copies of its arrays): the last sample's QP among them."""
        return QPArrays(*(a.copy() for a in self._s))

    def _v_max(self) -> float:
        return math.inf  # the hexagon replaces the clip

    def reset(self) -> None:
        s = self._s
        if not isinstance(s, QPArrays):  # the parent's constructor, before the QP exists
            super().reset()
            return
        s.state[:] = self._s0  # cold: the next sample sets the workspace up
        s.hist[:] = 0.0
        s.counts[:] = 0
        s.weights[:] = self.qp.weights
        self.flags = 0
        self.theta_e = 0.0
        self._warned = False

    def solver_settings(self, **values: Any) -> None:
        """Set DAQP's settings (names as :attr:`daqp.Model.settings` has them, e.g.
        ``iter_limit``) over its defaults; the next sample starts cold with them.

        Parameters
        ----------
        **values
            Setting name → value.
        """
        self._c.settings[:] = daqp_c.settings_of(values)
        self._s.state[0]["ready"] = 0.0

    def step_with_flags(
        self, k: int, i_d: float, i_q: float, w_m: float, theta_e: float, w_ref: np.ndarray
    ) -> tuple[float, float, int]:
        out = super().step_with_flags(k, i_d, i_q, w_m, theta_e, w_ref)
        self._warn_failure()
        return out

    def _warn_failure(self) -> None:
        """The ``RuntimeWarning`` of the first sample without an optimum, once."""
        first = int(self._s.state[0]["first_failed"])
        if first >= 0 and not self._warned:
            self._warned = True
            warnings.warn(
                f"{self.name}: the QP solver returned no optimum at sample {first} "
                "(previous input held; every such sample is flagged "
                "qp-failed and counted in qp_stats)",
                RuntimeWarning,
                stacklevel=4,
            )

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
        d: dict = {k: int(v) for k, v in zip(keys, self._s.counts, strict=True)}
        first = int(self._s.state[0]["first_failed"])
        d["first_not_converged_k"] = first if first >= 0 else None
        return d

    def compiled_step(self) -> CompiledStep:
        """The step on this controller's records, with the warning of a failed sample after
        each compiled chunk."""
        return CompiledStep(qp_step, self._c, self._s, self._warn_failure)

    def __getstate__(self) -> dict:
        """Pickled with a zeroed DAQP workspace (its pointers are this process's), cold."""
        d = super().__getstate__()
        s = self._s
        state = s.state.copy()
        state[0]["ready"] = 0.0
        zeroed = daqp_c.buffers(s.sense.shape[0])
        d["_s"] = s._replace(state=state, problem=zeroed[0], result=zeroed[1], work=zeroed[2])
        d["_s"] = d["_s"]._replace(meta=zeroed[4])
        return d

    def __setstate__(self, d: dict) -> None:
        self.__dict__.update(d)
        weakref.finalize(self, daqp_c.release, self._s.work, self._s.meta)

    # ---- state, linear model, description ---------------------------------------------

    def get_state(self) -> np.ndarray:
        """``[u(k−1), ..., u(k−d−1) (2 each), i_d(k−1), i_q(k−1), ω_m(k−1), started,
        Δi_d]`` (V, A, A, rad/s, -, A: the voltage law's state); the solver's warm start is
        not part of it (the next solve after a :meth:`set_state` starts cold, with the same
        solution)."""
        st = self._s.state[0]
        scalars = [st["i_d"], st["i_q"], st["w_m"], st["started"], st["x_fw"]]
        return np.concatenate([self._s.hist.ravel(), scalars])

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
        self._s.hist[:] = s[: n - 5].reshape(-1, 2)
        st = self._s.state[0]
        for name, value in zip(("i_d", "i_q", "w_m", "started", "x_fw"), s[n - 5 :], strict=True):
            st[name] = value
        st["started"] = 1.0 if s[n - 2] else 0.0
        st["ready"] = 0.0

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
