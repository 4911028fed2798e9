"""Linear prediction: the closed loop linearized at an operating point, in discrete time.

The plant's sampled-data model is the exact Jacobian of the engine's own one-period map
(average modulation: the voltage held in the stationary frame for the period, turned with
the angle advance, the rotor turning beneath it; bilinear coupling linearized at the
operating point)::

    δx(k+1) = Φ δx(k) + Γ δu(k) + G_d(ω) δd(k),    x = [i_d, i_q, ω_m],  u = [v_d, v_q]

(a two-mass shaft adds the load-side speed and the twist, ``x = [i_d, i_q, ω_m, ω_L, θ_sh]``;
the controllers see the first three, the load acts on ``ω_L``)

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

The plant's half (operating point, period map, Jacobians) is in
:mod:`pmsmlab.analysis.plant_linear` and re-exported here; this module builds the closed loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pmsmlab.analysis.fw_operating import fw_operating_point
from pmsmlab.analysis.observer_linear import closed_loop_with_observer, observer_model
from pmsmlab.analysis.plant_linear import (
    LINEAR_STATES,
    OperatingPoint,
    PeriodMap,
    PlantModel,
    interconnect,
    linearize_plant,
    operating_point,
)
from pmsmlab.analysis.sensor_linear import (
    SpeedSensorModel,
    closed_loop_with_sensor,
    speed_sensor_model,
)
from pmsmlab.control.base import Controller, LinearController
from pmsmlab.params import InverterParams, MechanicsParams, Motor, SensorParams

__all__ = [  # the plant's model is re-exported: it was defined here before
    "LINEAR_STATES",
    "ClosedLoop",
    "OperatingPoint",
    "PeriodMap",
    "PlantModel",
    "closed_loop",
    "linear_closed_loop",
    "linearize_plant",
    "operating_point",
]


@dataclass(frozen=True)
class ClosedLoop:
    """The linear closed loop ``z(k+1) = A z(k) + ...``; state ``[δx (3, or 5 with a
    two-mass shaft), controller states, (voltages in the delay line, 2 N_delay)]``; output
    ``δω_m`` (and ``δω_L``, state 3, with a two-mass shaft)."""

    A: np.ndarray
    B_ref: np.ndarray  # (n, preview+1): one column per reference sample r(k+j)
    plant: PlantModel
    delay: int
    T_s: float
    #: The measured speed's model and its state index (last), with an encoder or a speed
    #: filter (:mod:`pmsmlab.analysis.sensor_linear`); None: the ideal sampled speed.
    sensor: SpeedSensorModel | None = None
    #: With an observer, its states' input from the plant's load vector (its error states
    #: last; :mod:`pmsmlab.analysis.observer_linear`); None without one.
    observer_load: np.ndarray | None = None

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
            g = self.plant.G_d(f)
            b[: g.shape[0]] = g
            if self.sensor is not None:
                b[-1] = (1.0 - self.sensor.a) * self.sensor.Psi_d(f)
            if self.observer_load is not None and self.observer_load.shape[0]:
                b[-self.observer_load.shape[0] :] = self.observer_load @ g
        else:
            b = self.B_ref @ (zf ** np.arange(self.B_ref.shape[1]))
        return np.linalg.solve(zf * np.eye(self.n) - self.A, b)

    def speed_per_reference(self, f: float) -> complex:
        """Speed phasor per unit reference phasor at ``f`` (Hz): the Bode value.

        Parameters
        ----------
        f : float
            Frequency (Hz).
        """
        return complex(self._state_phasor(f, load=False)[2])

    def speed_per_load(self, f: float) -> complex:
        """Speed phasor per unit load-torque phasor at ``f`` (Hz) (rad/s per N m).

        Parameters
        ----------
        f : float
            Frequency (Hz).
        """
        return complex(self._state_phasor(f, load=True)[2])

    @property
    def two_mass(self) -> bool:
        """True when the plant has a load side (state 3 is ``δω_L``)."""
        return self.plant.Phi.shape[0] == 5

    def load_speed(self, f: float, load: bool) -> complex:
        """Load-side speed phasor per unit excitation at ``f`` (Hz): a load torque
        (``load``, rad/s per N m) or the speed reference; two-mass shafts only.

        Parameters
        ----------
        f : float
            Frequency (Hz).
        load : bool
            Load-torque excitation (stiffness) or speed reference (Bode).
        """
        if not self.two_mass:
            raise ValueError("load_speed: the plant has a rigid shaft (w_L = w_m)")
        return complex(self._state_phasor(f, load)[3])

    def transient_samples(
        self, f: float, tol: float = 1e-3, k_max: int = 20000, load: bool = True
    ) -> int:
        """Samples after switching the sinusoid on (from the operating point) until the
        predicted transient falls below ``tol`` of the steady-state speed amplitude (of
        each side's, with a two-mass shaft: the load side's response can be far smaller
        than the motor side's while the shaft mode rings on).

        Parameters
        ----------
        f : float
            Frequency of the sinusoid (Hz).
        tol : float
            Relative size of the transient left at the end.
        k_max : int
            Largest number of samples returned.
        load : bool
            A load-torque sinusoid (True) or a speed-reference one (False).
        """
        z_ss = self._state_phasor(f, load)
        two = self.two_mass
        amp_m, amp_l = abs(z_ss[2]), (abs(z_ss[3]) if two else 1.0)
        if amp_m == 0.0 or amp_l == 0.0:
            return 0
        lim_m, lim_l = tol * amp_m, tol * amp_l  # scalars: the loop runs thousands of times
        lim_norm = tol * np.linalg.norm(z_ss) * 10
        e = -z_ss  # the transient starts at minus the steady state's initial value
        A = self.A
        for k in range(k_max):
            if (
                abs(e[2]) < lim_m
                and (not two or abs(e[3]) < lim_l)
                and np.linalg.norm(e) < lim_norm
            ):
                return k
            e = A @ e
        return k_max


def closed_loop(plant: PlantModel, ctrl: LinearController, delay: int) -> ClosedLoop:
    """Interconnect the plant and the controller's linear model (module docstring).

    The controller measures the plant's first three states ``[i_d, i_q, ω_m]`` (the
    motor side, with a two-mass shaft).

    Parameters
    ----------
    plant : PlantModel
        From :func:`linearize_plant`.
    ctrl : LinearController
        The controller's model at the same operating point.
    delay : int
        Computation delay ``N`` (periods): the plant receives ``u(k − N)``, the delay line
        ``q_1(k+1) = u(k)``, ``q_j(k+1) = q_{j−1}(k)`` adds ``2 N`` states.
    """
    N = int(delay)
    n = plant.Phi.shape[0] + ctrl.A.shape[0] + 2 * N
    A, B, _, _ = interconnect(plant, ctrl, N, np.eye(3, n))
    return ClosedLoop(A=A, B_ref=B, plant=plant, delay=N, T_s=plant.T_s)


def linear_closed_loop(
    controller: Controller,
    motor: Motor,
    inverter: InverterParams,
    w_m: float,
    T_L: float,
    mechanics: MechanicsParams | None = None,
    sensors: SensorParams | None = None,
    observer=None,
) -> ClosedLoop:
    """The closed loop of ``controller`` at speed ``w_m`` (rad/s) and load ``T_L`` (N m).

    Parameters
    ----------
    controller : Controller
        Any controller with :meth:`~pmsmlab.control.base.Controller.linearize`; one with a
        field-weakening law (``fw_law``, ``reference_model``) is linearized at the d current
        that law settles to (:func:`pmsmlab.analysis.fw_operating.fw_operating_point`).
    motor : Motor
        The plant's motor (motor side with a shaft).
    inverter : InverterParams
        Period, DC link, delay (``n_delay`` periods).
    w_m, T_L : float
        Operating speed (rad/s) and load (N m).
    mechanics : MechanicsParams, optional
        The shaft; rigid when omitted.
    sensors : SensorParams, optional
        With an encoder (its M-method speed) or a speed filter, the controller reads the
        measured speed (:mod:`pmsmlab.analysis.sensor_linear`); quantization and noise are
        left out.
    observer : ObserverConfig, optional
        The controller reads the observer's estimate: its linearized error dynamics join
        the loop (:mod:`pmsmlab.analysis.observer_linear`; the sensors are then left out).
    """
    law = getattr(controller, "fw_law", "off")
    if law in ("voltage", "feedforward"):  # the d current the field weakening settles to
        model = controller.reference_model  # type: ignore[attr-defined]
        op = fw_operating_point(motor, inverter, w_m, T_L, law, model, mechanics)
    else:
        op = operating_point(motor, inverter, w_m, T_L, mechanics=mechanics)
    plant = linearize_plant(motor, inverter, op, mechanics)
    lin = controller.linearize(op.i_d, op.i_q, op.w_m)
    if observer is not None:
        obs = observer_model(observer, motor, inverter, op)
        A, B, row = closed_loop_with_observer(plant, lin, inverter.n_delay, obs, op)
        return ClosedLoop(
            A=A, B_ref=B, plant=plant, delay=inverter.n_delay, T_s=plant.T_s, observer_load=row
        )
    sensor = speed_sensor_model(plant, sensors) if sensors is not None else None
    if sensor is None:
        return closed_loop(plant, lin, inverter.n_delay)
    A, B, _ = closed_loop_with_sensor(plant, lin, inverter.n_delay, sensor)
    return ClosedLoop(
        A=A, B_ref=B, plant=plant, delay=inverter.n_delay, T_s=plant.T_s, sensor=sensor
    )
