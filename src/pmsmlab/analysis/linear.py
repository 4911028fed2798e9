"""Linear prediction: the closed loop linearized at an operating point, in discrete time.

The plant's sampled-data model is the exact Jacobian of the engine's own one-period map
(average modulation: the voltage held in the stationary frame for the period, turned with
the angle advance, the rotor turning beneath it; bilinear coupling linearized at the
operating point)::

    δx(k+1) = Φ δx(k) + Γ δu(k) + G_d(ω) δd(k),    x = [i_d, i_q, ω_m],  u = [v_d, v_q]

taken by central differences of :func:`pmsmlab.plant.kernel.period_step`, so it carries the
zero-order hold, the rotation during the period and the angle advance exactly. A load
torque ``δT_L(t) = Re{D e^{jωt}}`` varies *within* the period; its input vector is
frequency-dependent, ``G_d(ω) = G_cos(ω) + j G_sin(ω)``, the responses over one period to
``cos(ωτ)`` and ``sin(ωτ)``. With a computation delay of ``N`` periods, the voltages in the
delay line are ``2 N`` more states.

Each controller supplies its own linear model (:meth:`Controller.linearize`); the MPC's is
its unconstrained law with the gain at the operating point. The closed-loop response at
``z = e^{jωT_s}`` is ``(zI − A_cl)^{-1}(B_r(z) R + B_d(ω) D)``, where ``B_r(z)`` sums the
controller's preview columns times ``z^j``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from pmsmlab.control.base import Controller, LinearController
from pmsmlab.control.mtpa import mtpa_currents, mtpa_i_d
from pmsmlab.params import InverterParams, Motor, SimulationParams
from pmsmlab.plant import kernel
from pmsmlab.plant.records import load_record, plant_record
from pmsmlab.plant.state import STATE_DTYPE, initial_state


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


class PeriodMap:
    """The engine's one-period map of the plant with average modulation, as a function."""

    def __init__(self, motor: Motor, inverter: InverterParams, h_max: float = 50e-6):
        self.motor = motor
        self.inverter = inverter
        self.h_max = h_max
        self._fine = np.zeros((1, 4))
        self._log = np.zeros(1, dtype=STATE_DTYPE)
        self._sim = SimulationParams(modulation="average", h_max=h_max)

    def __call__(self, x: np.ndarray, u: np.ndarray, T_L: float, A: float = 0.0,
                 f: float = 0.0, phi: float = 0.0) -> np.ndarray:
        """``[i_d, i_q, w_m]`` one period after ``x`` (A, A, rad/s) with the command ``u``
        (V) applied over it, under the load ``T_L + A sin(2π f τ + φ)`` (N m), τ the time
        since the sample.

        The voltage is applied in the period it is computed for; a computation delay is
        added by :func:`closed_loop` as states. At steady speed the delayed modulator's
        angle ``θ_{k-N} + (N + ½) ω_r T_s`` equals ``θ_k + ω_r T_s/2``; its first-order
        dependence on speed changes within the delay is neglected. The inverter's dead time
        and threshold drop are left out (they are not smooth: ``sign(i)``); its
        on-resistance, linear, is kept.
        """
        inv = self.inverter
        ideal = dataclasses.replace(inv, delay=0, dead_time=0.0, V_0=0.0)
        p = plant_record(self.motor, ideal, self._sim,
                         load_record(T_L, A, f, phi), i_trip=np.inf)
        s = initial_state(x[0], x[1], x[2])
        steps = np.array([[np.inf], [np.nan]])
        kernel.period_step(0, float(u[0]), float(u[1]), s, p, steps, self._fine, self._log, 0)
        return np.array([s[0]["i_d"], s[0]["i_q"], s[0]["w_m"]])


def operating_point(motor: Motor, inverter: InverterParams, w_m: float, T_L: float,
                    i_d: float | None = None) -> OperatingPoint:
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
    """
    fmap = PeriodMap(motor, inverter)
    w_r = motor.n_p * w_m
    mtpa = i_d is None and motor.L_d != motor.L_q
    if i_d is None:
        i_d = 0.0
    if mtpa:
        i_d, i_q0 = mtpa_currents(T_L + motor.B_m * w_m, motor)
    else:
        i_q0 = (T_L + motor.B_m * w_m) / (1.5 * motor.k_e)
    v0 = [motor.R * i_d - w_r * motor.L_q * i_q0,
          motor.R * i_q0 + w_r * motor.L_d * i_d + motor.k_e * w_m]
    lam, dL = motor.lambda_m, motor.L_q - motor.L_d

    from scipy.optimize import fsolve

    def residual(z):
        i_q, v_d, v_q = z
        x = np.array([mtpa_i_d(i_q, lam, dL) if mtpa else i_d, i_q, w_m])
        u = np.array([v_d, v_q])
        return (fmap(x, u, T_L) - x) * np.array([1.0, 1.0, 100.0])

    sol, info, ier, msg = fsolve(residual, [i_q0, *v0], full_output=True, xtol=1e-13)
    # "no further progress" at round-off (seen with the MTPA coupling) is a solution too
    if ier != 1 and not np.max(np.abs(info["fvec"])) < 1e-9:
        raise RuntimeError(f"operating point not found: {msg}")
    i_q = float(sol[0])
    if mtpa:
        i_d = mtpa_i_d(i_q, lam, dL)
    return OperatingPoint(i_d=i_d, i_q=i_q, w_m=w_m, v_d=float(sol[1]),
                          v_q=float(sol[2]), T_L=T_L)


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
        """Input vector of a load torque ``Re{e^{j2πf t}}`` (per N m), shape (3,), complex.

        Four period maps per frequency; memoized, since a sweep asks for each twice (the
        settling time and the prediction)."""
        if f not in self._G_d:
            self._G_d[f] = self._compute_G_d(f)
        return self._G_d[f]

    def _compute_G_d(self, f: float) -> np.ndarray:
        op = self.op
        x = np.array([op.i_d, op.i_q, op.w_m])
        u = np.array([op.v_d, op.v_q])
        eps = 1e-3 * max(1.0, abs(op.T_L))
        cols = []
        for phi in (np.pi / 2, 0.0):  # cos(ωτ), sin(ωτ)
            hi = self.fmap(x, u, op.T_L, eps, f, phi)
            lo = self.fmap(x, u, op.T_L, -eps, f, phi)
            cols.append((hi - lo) / (2 * eps))
        return cols[0] + 1j * cols[1]


def linearize_plant(motor: Motor, inverter: InverterParams,
                    op: OperatingPoint) -> PlantModel:
    """Jacobians ``Φ = ∂F/∂x``, ``Γ = ∂F/∂u`` of the period map at ``op`` by central
    differences (the map is smooth; steps of 1e-4 A, 1e-4 rad/s, 1e-3 V give ~1e-9)."""
    fmap = PeriodMap(motor, inverter)
    x0 = np.array([op.i_d, op.i_q, op.w_m])
    u0 = np.array([op.v_d, op.v_q])
    Phi = np.zeros((3, 3))
    Gamma = np.zeros((3, 2))
    for j, h in enumerate((1e-4, 1e-4, 1e-4)):
        e = np.zeros(3)
        e[j] = h
        Phi[:, j] = (fmap(x0 + e, u0, op.T_L) - fmap(x0 - e, u0, op.T_L)) / (2 * h)
    for j in range(2):
        e = np.zeros(2)
        e[j] = 1e-3
        Gamma[:, j] = (fmap(x0, u0 + e, op.T_L) - fmap(x0, u0 - e, op.T_L)) / 2e-3
    return PlantModel(Phi=Phi, Gamma=Gamma, op=op, T_s=inverter.T_s, fmap=fmap)


@dataclass(frozen=True)
class ClosedLoop:
    """The linear closed loop ``z(k+1) = A z(k) + ...``; state ``[δx (3), controller
    states, (voltages in the delay line, 2 N_delay)]``; output ``δω_m``."""

    A: np.ndarray
    B_ref: np.ndarray  # (n, preview+1): one column per reference sample r(k+j)
    plant: PlantModel
    delay: int
    T_s: float

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def ss_reference(self):
        """The reference → speed path as a ``control.StateSpace`` (python-control; preview
        columns summed as if the reference were constant — exact for controllers without
        preview). Imported on demand: python-control takes seconds to import."""
        import control

        C = np.zeros((1, self.n))
        C[0, 2] = 1.0
        return control.ss(self.A, self.B_ref.sum(axis=1, keepdims=True), C, 0, self.T_s)

    def poles(self) -> np.ndarray:
        """Closed-loop poles (z-plane), the eigenvalues of ``A``."""
        return np.linalg.eigvals(self.A)

    def _state_phasor(self, f: float, load: bool) -> np.ndarray:
        """Steady-state phasor of the closed-loop state per unit excitation at ``f`` (Hz):
        a load torque (``load``) or the speed reference (with its preview columns)."""
        zf = np.exp(2j * np.pi * f * self.T_s)
        if load:
            b = np.zeros(self.n, dtype=complex)
            b[:3] = self.plant.G_d(f)
        else:
            b = self.B_ref @ (zf ** np.arange(self.B_ref.shape[1]))
        return np.linalg.solve(zf * np.eye(self.n) - self.A, b)

    def speed_per_reference(self, f: float) -> complex:
        """Speed phasor per unit reference phasor at ``f`` (Hz): the Bode value."""
        return complex(self._state_phasor(f, load=False)[2])

    def speed_per_load(self, f: float) -> complex:
        """Speed phasor per unit load-torque phasor at ``f`` (Hz) (rad/s per N m)."""
        return complex(self._state_phasor(f, load=True)[2])

    def transient_samples(self, f: float, tol: float = 1e-3, k_max: int = 20000,
                          load: bool = True) -> int:
        """Samples after switching the sinusoid on (from the operating point) until the
        predicted transient falls below ``tol`` of the steady-state speed amplitude."""
        z_ss = self._state_phasor(f, load)
        amp = abs(z_ss[2])
        if amp == 0.0:
            return 0
        e = -z_ss  # the transient starts at minus the steady state's initial value
        A = self.A
        for k in range(k_max):
            if abs(e[2]) < tol * amp and np.linalg.norm(e) < tol * np.linalg.norm(z_ss) * 10:
                return k
            e = A @ e
        return k_max


def closed_loop(plant: PlantModel, ctrl: LinearController, delay: int) -> ClosedLoop:
    """Interconnect the plant and the controller's linear model (module docstring).

    Parameters
    ----------
    plant : PlantModel
        The sampled plant at the operating point.
    ctrl : LinearController
        The controller's linear model.
    delay : int
        Computation delay ``N`` (periods): the plant receives ``u(k − N)``, the delay line
        ``q_1(k+1) = u(k)``, ``q_j(k+1) = q_{j−1}(k)`` adds ``2 N`` states.
    """
    n_r = ctrl.preview + 1
    Bc_r, Bc_y = ctrl.B[:, :n_r], ctrl.B[:, n_r:]
    Dc_r, Dc_y = ctrl.D[:, :n_r], ctrl.D[:, n_r:]
    nc = ctrl.A.shape[0]
    Phi, Gam = plant.Phi, plant.Gamma
    N = int(delay)
    if N == 0:
        A = np.block([[Phi + Gam @ Dc_y, Gam @ ctrl.C], [Bc_y, ctrl.A]])
        B = np.vstack([Gam @ Dc_r, Bc_r])
    else:  # applied voltage w(k) = u(k-N), the last of the delay line
        n = 3 + nc + 2 * N
        A = np.zeros((n, n))
        q0 = 3 + nc
        A[:3, :3] = Phi
        A[:3, n - 2:] = Gam
        A[3:q0, :3] = Bc_y
        A[3:q0, 3:q0] = ctrl.A
        A[q0:q0 + 2, :3] = Dc_y
        A[q0:q0 + 2, 3:q0] = ctrl.C
        for j in range(1, N):
            A[q0 + 2 * j:q0 + 2 * j + 2, q0 + 2 * (j - 1):q0 + 2 * j] = np.eye(2)
        B = np.vstack([np.zeros((3, n_r)), Bc_r, Dc_r, np.zeros((2 * (N - 1), n_r))])
    return ClosedLoop(A=A, B_ref=B, plant=plant, delay=N, T_s=plant.T_s)


def linear_closed_loop(controller: Controller, motor: Motor, inverter: InverterParams,
                       w_m: float, T_L: float) -> ClosedLoop:
    """The closed loop of ``controller`` at speed ``w_m`` (rad/s) and load ``T_L`` (N m)."""
    op = operating_point(motor, inverter, w_m, T_L)
    plant = linearize_plant(motor, inverter, op)
    return closed_loop(plant, controller.linearize(op.i_d, op.i_q, op.w_m),
                       inverter.n_delay)
