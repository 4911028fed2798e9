"""The sampled plant linearized at an operating point: its steady state and the Jacobians of
the engine's own one-period map (see :mod:`pmsmlab.analysis.linear` for the model).

:func:`operating_point` finds the steady state of the average-modulation period map (rigid
or two-mass shaft, ``i_d`` given or on the MTPA curve); :class:`PeriodMap` is that map as a
function of the state, the held voltage and the load; :func:`linearize_plant` takes its
Jacobians ``Φ = ∂F/∂x``, ``Γ = ∂F/∂u`` by central differences and :class:`PlantModel` holds
them, with the frequency-dependent load input ``G_d(ω)``. The closed loop built on it is in
:mod:`pmsmlab.analysis.linear`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from pmsmlab.control.base import LinearController
from pmsmlab.control.mtpa import mtpa_currents, mtpa_i_d
from pmsmlab.errors import ParameterError
from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, MechanicsParams, Motor, SimulationParams
from pmsmlab.plant.paths import period_step_for
from pmsmlab.plant.records import load_record, plant_record
from pmsmlab.plant.state import STATE_DTYPE, initial_state

__all__ = [
    "LINEAR_STATES",
    "OperatingPoint",
    "PeriodMap",
    "PlantModel",
    "interconnect",
    "linearize_plant",
    "operating_point",
]

#: State fields of the linear plant model, in order (the first three for a rigid shaft).
LINEAR_STATES = ("i_d", "i_q", "w_m", "w_L", "theta_sh")


@dataclass(frozen=True)
class OperatingPoint:
    """A steady state of the sampled plant: ``i_d, i_q`` (A), ``w_m`` (rad/s), the dq
    voltage that holds it ``v_d, v_q`` (V) and the load ``T_L`` (N m)."""

    i_d: float
    i_q: float
    w_m: float
    v_d: float
    v_q: float
    T_L: float
    theta_sh: float = 0.0
    two_mass: bool = False

    def state(self) -> np.ndarray:
        """The plant state of the linear model: ``[i_d, i_q, w_m]``, and ``w_L = w_m``,
        ``theta_sh`` with a two-mass shaft."""
        x = [self.i_d, self.i_q, self.w_m]
        return np.array(x + [self.w_m, self.theta_sh] if self.two_mass else x)


class PeriodMap:
    """The engine's one-period map of the plant with average modulation, as a function."""

    def __init__(
        self,
        motor: Motor,
        inverter: InverterParams,
        h_max: float = 50e-6,
        mechanics: MechanicsParams | None = None,
    ):
        self.motor = motor
        self.inverter = inverter
        self.h_max = h_max
        self.mechanics = mechanics
        self.two_mass = mechanics is not None and mechanics.two_mass
        self.n_x = 5 if self.two_mass else 3
        self._fine = np.zeros((1, 4))
        self._log = np.zeros(1, dtype=STATE_DTYPE)
        # RK4 on its fixed sub-steps: a smooth map for the central differences (the exact
        # integrator's step count follows the state, a jump of ~1e-10 across its thresholds)
        self._sim = SimulationParams(modulation="average", h_max=h_max, integrator="rk4")

    def __call__(
        self,
        x: np.ndarray,
        u: np.ndarray,
        T_L: float,
        A: float = 0.0,
        f: float = 0.0,
        phi: float = 0.0,
    ) -> np.ndarray:
        """``[i_d, i_q, w_m]`` one period after ``x`` (A, A, rad/s; with a two-mass shaft
        ``[i_d, i_q, w_m, w_L, theta_sh]``) with the command ``u`` (V)
        applied over it, under the load ``T_L + A sin(2π f τ + φ)`` (N m), τ the time
        since the sample.

        The voltage is applied in the period it is computed for; a computation delay is
        added by :func:`closed_loop` as states. At steady speed the delayed modulator's
        angle ``θ_{k-N} + (N + ½) ω_r T_s`` equals ``θ_k + ω_r T_s/2``; its first-order
        dependence on speed changes within the delay is neglected. The inverter's dead time
        and threshold drop are left out (they are not smooth: ``sign(i)``); its
        on-resistance, linear, is kept. The period's mean motor-side speed (what an
        encoder's M method measures) is kept in :attr:`last_mean_speed`.
        """
        inv = self.inverter
        ideal = dataclasses.replace(inv, delay=0, dead_time=0.0, V_0=0.0)
        p = plant_record(
            self.motor, ideal, self._sim, load_record(T_L, A, f, phi), self.mechanics, i_trip=np.inf
        )
        if self.two_mass:
            s = initial_state(x[0], x[1], x[2], w_L=x[3], theta_sh=x[4])
        else:
            s = initial_state(x[0], x[1], x[2])
        steps = np.array([[np.inf], [np.nan]])
        step = period_step_for(p)
        step(0, float(u[0]), float(u[1]), s, pack(p), steps, self._fine, self._log, 0)
        self.last_mean_speed = float(s[0]["theta_e"]) / (p.motor.n_p * inv.T_s)
        names = LINEAR_STATES[: self.n_x]
        return np.array([s[0][name] for name in names])


def operating_point(
    motor: Motor,
    inverter: InverterParams,
    w_m: float,
    T_L: float,
    i_d: float | None = None,
    mechanics: MechanicsParams | None = None,
) -> OperatingPoint:
    """The equilibrium of the sampled plant at speed ``w_m`` (rad/s) and load ``T_L`` (N m):
    solves ``F(x, u) = x`` for ``i_q, v_d, v_q``.

    Parameters
    ----------
    motor : Motor
        Either motor form.
    inverter : InverterParams
        Period and DC link.
    w_m, T_L : float
        Speed (rad/s) and load (N m).
    i_d : float, optional
        Fixed d current (A); by default the controllers' reference: 0 for a surface motor,
        the MTPA value of the equilibrium's ``i_q`` with saliency (solved with it).
    mechanics : MechanicsParams, optional
        The shaft; with two masses the equilibrium has ``w_L = w_m`` and the twist
        ``theta_sh`` that carries the load (solved with the rest).
    """
    if mechanics is not None and mechanics.two_mass:
        return _two_mass_operating_point(motor, inverter, w_m, T_L, i_d, mechanics)
    motor = mechanics.rigid_equivalent(motor) if mechanics is not None else motor
    fmap = PeriodMap(motor, inverter)
    w_r = motor.n_p * w_m
    mtpa = i_d is None and motor.L_d != motor.L_q
    if i_d is None:
        i_d = 0.0
    if mtpa:
        i_d, i_q0 = mtpa_currents(T_L + motor.B_m * w_m, motor)
    else:
        i_q0 = (T_L + motor.B_m * w_m) / (1.5 * motor.k_e)
    v0 = [
        motor.R * i_d - w_r * motor.L_q * i_q0,
        motor.R * i_q0 + w_r * motor.L_d * i_d + motor.k_e * w_m,
    ]
    lam, dL = motor.lambda_m, motor.L_q - motor.L_d

    # Start inside the linear range of SVM: beyond it the period map is limited (flat in the
    # radial direction) and fsolve stalls although an equilibrium inside may exist.
    v_lim = 0.95 * inverter.v_linear_max
    v_abs = float(np.hypot(v0[0], v0[1]))
    if v_abs > v_lim:
        v0 = [v * v_lim / v_abs for v in v0]

    from scipy.optimize import fsolve

    def residual(z):
        i_q, v_d, v_q = z
        x = np.array([mtpa_i_d(i_q, lam, dL) if mtpa else i_d, i_q, w_m])
        u = np.array([v_d, v_q])
        return (fmap(x, u, T_L) - x) * np.array([1.0, 1.0, 100.0])

    sol, info, ier, msg = fsolve(residual, [i_q0, *v0], full_output=True, xtol=1e-13)
    # "not making good progress" at xtol 1e-13 can mean the residual is already at round-off
    # (e.g. J x2, R x1.3: 4e-15; or with the MTPA coupling): accept that, refuse more.
    if ier != 1 and not np.max(np.abs(info["fvec"])) < 1e-9:
        raise ParameterError(
            "operating point",
            f"the sampled plant has no equilibrium at w_m = {w_m:g} rad/s, "
            f"T_L = {T_L:g} N m (it would need i_q ~ {i_q0:.4g} A, v_q ~ {v0[1]:.4g} V; "
            f"fsolve: {' '.join(msg.split())[:80]})",
        )
    v_abs = float(np.hypot(sol[1], sol[2]))
    if v_abs > inverter.v_linear_max * (1.0 + 1e-9):
        raise ParameterError(
            "operating point",
            f"w_m = {w_m:g} rad/s, T_L = {T_L:g} N m needs |v_dq| = "
            f"{v_abs:.4g} V, beyond the linear range of SVM V_dc/sqrt(3) = "
            f"{inverter.v_linear_max:.4g} V (raise V_dc or lower the speed)",
        )
    i_q = float(sol[0])
    if mtpa:
        i_d = mtpa_i_d(i_q, lam, dL)
    return OperatingPoint(i_d=i_d, i_q=i_q, w_m=w_m, v_d=float(sol[1]), v_q=float(sol[2]), T_L=T_L)


def _two_mass_operating_point(motor, inverter, w_m, T_L, i_d, mech) -> OperatingPoint:
    """:func:`operating_point` with an elastic shaft: unknowns ``i_q, v_d, v_q, θ_sh``;
    residuals the one-period changes of ``i_d, i_q, ω_M, ω_L`` (that of ``θ_sh`` is
    ``(ω_M − ω_L) T_s = 0`` by construction)."""
    rigid = operating_point(mech.rigid_equivalent(motor), inverter, w_m, T_L, i_d)
    fmap = PeriodMap(motor, inverter, mechanics=mech)
    mtpa = i_d is None and motor.L_d != motor.L_q
    lam, dL = motor.lambda_m, motor.L_q - motor.L_d
    i_d_fixed = rigid.i_d

    from scipy.optimize import fsolve

    def state(z):
        i_q, _, _, th = z
        return np.array([mtpa_i_d(i_q, lam, dL) if mtpa else i_d_fixed, i_q, w_m, w_m, th])

    def residual(z):
        x = state(z)
        return (fmap(x, z[1:3], T_L) - x)[:4] * np.array([1.0, 1.0, 100.0, 100.0])

    z0 = [rigid.i_q, rigid.v_d, rigid.v_q, (T_L + mech.B_L * w_m) / mech.K_sh]
    sol, info, ier, msg = fsolve(residual, z0, full_output=True, xtol=1e-13)
    if ier != 1 and not np.max(np.abs(info["fvec"])) < 1e-9:
        raise RuntimeError(f"operating point not found: {msg}")
    x = state(sol)
    return OperatingPoint(
        i_d=float(x[0]),
        i_q=float(sol[0]),
        w_m=w_m,
        v_d=float(sol[1]),
        v_q=float(sol[2]),
        T_L=T_L,
        theta_sh=float(sol[3]),
        two_mass=True,
    )


@dataclass(frozen=True)
class PlantModel:
    """Sampled-data linear plant at an operating point (see module docstring)."""

    Phi: np.ndarray
    Gamma: np.ndarray
    op: OperatingPoint
    T_s: float
    fmap: PeriodMap
    _G_d: dict = field(default_factory=dict, repr=False, compare=False)

    def G_d(self, f: float) -> np.ndarray:
        """Input vector of a load torque ``Re{e^{j2πf t}}`` (per N m), shape (n_x,), complex.

        Four period maps per frequency; memoized, since a sweep asks for each twice (the
        settling time and the prediction).

        Parameters
        ----------
        f : float
            Frequency (Hz).
        """
        if f not in self._G_d:
            self._G_d[f] = self._compute_G_d(f)
        return self._G_d[f]

    def _compute_G_d(self, f: float) -> np.ndarray:
        op = self.op
        x = op.state()
        u = np.array([op.v_d, op.v_q])
        eps = 1e-3 * max(1.0, abs(op.T_L))
        cols = []
        for phi in (np.pi / 2, 0.0):  # cos(ωτ), sin(ωτ)
            hi = self.fmap(x, u, op.T_L, eps, f, phi)
            lo = self.fmap(x, u, op.T_L, -eps, f, phi)
            cols.append((hi - lo) / (2 * eps))
        return cols[0] + 1j * cols[1]


def linearize_plant(
    motor: Motor,
    inverter: InverterParams,
    op: OperatingPoint,
    mechanics: MechanicsParams | None = None,
) -> PlantModel:
    """Jacobians ``Φ = ∂F/∂x``, ``Γ = ∂F/∂u`` of the period map at ``op`` by central
    differences (the map is smooth; steps of 1e-4 A, 1e-4 rad/s, 1e-3 V give ~1e-9; 1e-6 rad
    of shaft twist).

    Parameters
    ----------
    motor : Motor
        Either motor form.
    inverter : InverterParams
        Period and DC link.
    op : OperatingPoint
        From :func:`operating_point` (with the same ``mechanics``).
    mechanics : MechanicsParams, optional
        The shaft; rigid when omitted (``J_L``, ``B_L`` then lumped into the motor).
    """
    if mechanics is not None and not mechanics.two_mass:
        motor, mechanics = mechanics.rigid_equivalent(motor), None
    fmap = PeriodMap(motor, inverter, mechanics=mechanics)
    n = fmap.n_x
    x0 = op.state()
    u0 = np.array([op.v_d, op.v_q])
    Phi = np.zeros((n, n))
    Gamma = np.zeros((n, 2))
    for j, h in enumerate((1e-4, 1e-4, 1e-4, 1e-4, 1e-6)[:n]):
        e = np.zeros(n)
        e[j] = h
        Phi[:, j] = (fmap(x0 + e, u0, op.T_L) - fmap(x0 - e, u0, op.T_L)) / (2 * h)
    for j in range(2):
        e = np.zeros(2)
        e[j] = 1e-3
        Gamma[:, j] = (fmap(x0, u0 + e, op.T_L) - fmap(x0, u0 - e, op.T_L)) / 2e-3
    return PlantModel(Phi=Phi, Gamma=Gamma, op=op, T_s=inverter.T_s, fmap=fmap)


def interconnect(
    plant: PlantModel,
    ctrl: LinearController,
    delay: int,
    Y: np.ndarray,
    U_add: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The closed loop's rows of the plant, the controller and the delay line, on the state
    ``z = [δx (n_x), controller (n_c), delay line (2 N), the caller's states]``.

    The controller reads ``y = Y z`` and commands ``u(k) = U z + D_r r`` with
    ``U = D_y Y + [0, C, 0] + U_add``; the plant receives ``w(k) = u(k − N)``, the delay
    line ``q_1(k+1) = u(k)``, ``q_j(k+1) = q_{j−1}(k)``.

    Parameters
    ----------
    plant : PlantModel
        The plant's sampled model.
    ctrl : LinearController
        The controller's model at the same operating point.
    delay : int
        Computation delay ``N`` (periods).
    Y : numpy.ndarray
        (3, n): the controller's input ``[i_d, i_q, ω_m]`` as seen, against ``z``.
    U_add : numpy.ndarray, optional
        (2, n) added to the command's row (the observer's frame error).

    Returns
    -------
    A, B_ref : numpy.ndarray
        (n, n) and (n, preview + 1), the rows of the caller's states zero.
    W, W_r : numpy.ndarray
        The voltage applied over the period, ``w(k) = W z + W_r r``.
    """
    n_r = ctrl.preview + 1
    Bc_r, Bc_y = ctrl.B[:, :n_r], ctrl.B[:, n_r:]
    Dc_r, Dc_y = ctrl.D[:, :n_r], ctrl.D[:, n_r:]
    n_x = plant.Phi.shape[0]
    q0 = n_x + ctrl.A.shape[0]
    N = int(delay)
    n = Y.shape[1]
    U = Dc_y @ Y
    U[:, n_x:q0] += ctrl.C
    if U_add is not None:
        U += U_add
    A = np.zeros((n, n))
    B = np.zeros((n, n_r))
    if N == 0:
        W, W_r = U, Dc_r
    else:  # the applied voltage is the last of the delay line
        W = np.zeros((2, n))
        W[:, q0 + 2 * N - 2 : q0 + 2 * N] = np.eye(2)
        W_r = np.zeros((2, n_r))
        A[q0 : q0 + 2] = U
        B[q0 : q0 + 2] = Dc_r
        for j in range(1, N):
            A[q0 + 2 * j : q0 + 2 * j + 2, q0 + 2 * (j - 1) : q0 + 2 * j] = np.eye(2)
    A[:n_x, :n_x] = plant.Phi
    A[:n_x] += plant.Gamma @ W
    B[:n_x] = plant.Gamma @ W_r
    A[n_x:q0] = Bc_y @ Y
    A[n_x:q0, n_x:q0] += ctrl.A
    B[n_x:q0] = Bc_r
    return A, B, W, W_r
