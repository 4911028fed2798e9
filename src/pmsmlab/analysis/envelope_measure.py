"""The torque a speed controller delivers at a held speed: the dynamometer measurement of
the operating envelope (docs/model.md, "The dynamometer" and "Field weakening in the
controllers").

The shaft is brought to ``ω_m`` by a dynamometer (:class:`pmsmlab.plant.dynamometer.Dynamometer`)
along a ramp from standstill (:data:`T_RAMP`; started at speed, the motor's back-EMF above the
DC link would drive the currents before the controller has field-weakened, as on a real
bench) and held there, and the controller's speed reference is set above the dynamometer's
speed (:data:`REFERENCE_MARGIN`): a speed
controller then asks for all the torque it can get, and once its limits have settled the
shaft torque is the largest torque that controller delivers at that speed.
:func:`measured_torque` runs that experiment and returns the steady shaft torque, the mean
over the last :data:`WINDOW` of the run of the power the dynamometer absorbs over the speed
(``ΔE_L / (ω_m Δt)``, the true mean between the samples; the torque of the sampled currents
differs from it when the rotor turns far in a period), the largest ``|i_dq|`` and the fraction
of the
physical envelope ``T_max(ω_m)`` (:func:`pmsmlab.analysis.envelope.torque_envelope`, the same
motor, ``I_max`` and ``U_max = k_u V_dc/√3``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pmsmlab.analysis.envelope import torque_envelope
from pmsmlab.control.base import Controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.motor import Motor
from pmsmlab.params.simulation import SimulationParams
from pmsmlab.params.validation import non_negative, positive
from pmsmlab.plant.dynamometer import Dynamometer

#: The speed reference above the held speed: ``ω_ref = (1 + a) ω_m + b`` with
#: ``(a, b) = (0.2, 10 rad/s)``: far enough that every built-in controller's speed loop
#: saturates.
REFERENCE_MARGIN = (0.2, 10.0)
#: Default length of the run (s), of the dynamometer's ramp at its start (s), and the
#: fraction of the run at its end that is averaged.
T_RUN = 0.8
T_RAMP = 0.4
WINDOW = 0.25


@dataclass(frozen=True)
class MeasuredTorque:
    """One dynamometer measurement.

    Attributes
    ----------
    speed_rad_s : float
        The held speed ``ω_m`` (rad/s).
    torque_nm : float
        The steady shaft torque (N m): the dynamometer's absorbed energy over the last
        :data:`WINDOW` of the run divided by ``ω_m`` and the time (at ``ω_m = 0``: the mean
        shaft torque of the samples).
    sampled_torque_nm : float
        The mean shaft torque of the sampled currents over the same window (N m).
    torque_max_nm : float
        The physical envelope at that speed (N m).
    fraction : float
        ``torque_nm / torque_max_nm``.
    peak_current_A : float
        The largest ``|i_dq|`` over the whole run (A).
    ripple_nm : float
        Peak-to-peak shaft torque of the samples over the averaging window (N m).
    """

    speed_rad_s: float
    torque_nm: float
    sampled_torque_nm: float
    torque_max_nm: float
    fraction: float
    peak_current_A: float
    ripple_nm: float


def measured_torque(
    controller: Controller,
    motor: Motor,
    inverter: InverterParams,
    w: float,
    t_run: float = T_RUN,
    sim: SimulationParams | None = None,
) -> MeasuredTorque:
    """The steady shaft torque ``controller`` delivers with the shaft held at ``w`` (rad/s)
    and its speed reference above it (module docstring).

    Parameters
    ----------
    controller : Controller
        A speed controller (reset before the run).
    motor : Motor
        The motor (plant and envelope).
    inverter : InverterParams
        The inverter (its ``U_max`` bounds the envelope).
    w : float
        Held mechanical speed (rad/s), >= 0.
    t_run : float
        Length of the run (s), a whole number of control periods, longer than
        :data:`T_RAMP` over ``1 − WINDOW``.
    sim : SimulationParams, optional
        Simulation settings (default: switched modulation).
    """
    w = non_negative("envelope.speed", w)
    t_run = positive("envelope.t_run", t_run)
    if T_RAMP >= (1.0 - WINDOW) * t_run:
        raise ParameterError(
            "envelope.t_run",
            f"must leave the averaging window after the {T_RAMP:g} s ramp: > "
            f"{T_RAMP / (1.0 - WINDOW):g} s, got {t_run:g} s",
        )
    a, b = REFERENCE_MARGIN
    dyno = Dynamometer(times=(0.0, T_RAMP), values=(0.0, w), slopes=(w / T_RAMP, 0.0))
    scenario = Scenario(
        name="dynamometer",
        t_end=t_run,
        speed_ref=SpeedReference(w_0=(1.0 + a) * w + b),
        dynamometer=dyno,
    )
    controller.reset()
    r = simulate(controller, scenario, motor=motor, inverter=inverter, sim=sim, progress=False)
    n = r.t.shape[0]
    k0 = int((1.0 - WINDOW) * n)
    T_sh = np.asarray(r.T_sh)[k0:]
    T_sampled = float(np.mean(T_sh))
    E_L = r.energy[:, 3]
    dt = float(r.t[-1] - r.t[k0])
    T = float((E_L[-1] - E_L[k0]) / (w * dt)) if w > 0.0 and dt > 0.0 else T_sampled
    T_max = float(torque_envelope(motor, inverter, [w]).torque_max_nm[0])
    return MeasuredTorque(
        speed_rad_s=float(w),
        torque_nm=T,
        sampled_torque_nm=T_sampled,
        torque_max_nm=T_max,
        fraction=T / T_max,
        peak_current_A=float(np.max(np.hypot(r.i_d, r.i_q))),
        ripple_nm=float(np.ptp(T_sh)),
    )
