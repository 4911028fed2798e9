"""The dynamometer: the shaft follows the profile exactly, the power balance closes with the
power it absorbs, and the torque it measures under an open-loop dq voltage at a fixed speed
is the steady state of the dq equations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.scenario_file import Profile, parse
from pmsmlab.engine.scenario_refs import with_dynamometer
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params import MechanicsParams, MotorParams, SalientMotorParams, SimulationParams
from pmsmlab.plant.dynamometer import Dynamometer
from pmsmlab.plant.load import LoadTorque

IPMSM = SalientMotorParams(
    R=3.6, L_d=0.036, L_q=0.051, k_e=3 * 0.545, P=6, J=0.015, B_m=1e-3, I_max=9.12
)
PARTS = {
    "steps": [(0.0, 5.0), (0.1005, 12.0)],  # a jump between two samples
    "ramps": [(0.15, 0.25, 0.0, -8.0)],
    "sine": (1.5, 7.0, 0.4),
    "table": ((0.05, 0.3), (0.0, 6.0)),
}


def test_segments_are_the_profile():
    """The plant's segment form evaluates the scenario profile's parts to 1e-12."""
    profile = Profile(**PARTS)
    dyno = Dynamometer.from_parts(**PARTS)
    t = np.linspace(0.0, 0.4, 4001)
    assert np.allclose(dyno.speed(t), profile(t), rtol=0, atol=1e-12)
    h = 1e-7  # the acceleration is the profile's slope away from the jumps and kinks
    smooth = np.all(np.abs(t[:, None] - np.array(dyno.times)) > 2 * h, axis=1)
    fd = (profile(t + h) - profile(t - h)) / (2 * h)
    assert np.allclose(dyno.acceleration(t)[smooth], fd[smooth], atol=1e-5)


def _balance(res, motor):
    """Residual of ``E_in = E_R + E_B + E_L + ΔE_kin + ΔE_mag`` and ``E_in`` (J)."""
    x = res.snapshot.x[0]
    E_kin = 0.5 * motor.J * (x["w_m"] ** 2 - res.w_m[0] ** 2)
    E_mag = 0.75 * (motor.L_d * x["i_d"] ** 2 + motor.L_q * x["i_q"] ** 2)
    return x["E_in"] - (x["E_R"] + x["E_B"] + x["E_L"] + E_kin + E_mag), x["E_in"]


@pytest.mark.parametrize("integrator", ["exact", "rk4"])
@pytest.mark.parametrize("modulation", ["switched", "average"])
@pytest.mark.parametrize("controller", ["open-loop", "pi-1"])
def test_speed_is_the_profile_and_the_power_balance_closes(modulation, controller, integrator):
    """With steps, a ramp, a sine and a table, the sampled speed is the profile to 1e-9 of
    its range, and the energy the drive puts in is the losses, the stored energy and what
    the dynamometer absorbs, to 1e-6 of the input."""
    dyno = Dynamometer.from_parts(**PARTS)
    sc = Scenario(name="dyno", t_end=0.3, speed_ref=SpeedReference(w_0=30.0), dynamometer=dyno)
    opts = {"v_d": -20.0, "v_q": 150.0} if controller == "open-loop" else {}
    ctrl = make_controller(controller, motor=IPMSM, **opts)
    sim = SimulationParams(modulation=modulation, integrator=integrator)
    res = simulate(ctrl, sc, motor=IPMSM, sim=sim)
    w = dyno.speed(res.t)
    assert np.abs(res.w_m - w).max() <= 1e-9 * np.ptp(w)
    residual, E_in = _balance(res, IPMSM)
    assert abs(E_in) > 1.0 and abs(residual) <= 1e-6 * abs(E_in)
    assert res.T_sh is not None and "shaft_torque_Nm" in res.csv_text().splitlines()[0]


def _steady_torque(motor, v_d, v_q, w_m):
    """``T_e − B ω`` of the steady-state currents of the dq equations under ``v_d, v_q``."""
    w_r = motor.n_p * w_m
    Z = np.array([[motor.R, -w_r * motor.L_q], [w_r * motor.L_d, motor.R]])
    i_d, i_q = np.linalg.solve(Z, [v_d, v_q - w_r * motor.lambda_m])
    return 1.5 * motor.n_p * i_q * (motor.lambda_m + (motor.L_d - motor.L_q) * i_d) - (
        motor.B_m * w_m
    )


@pytest.mark.parametrize(
    "motor, w_m, rel", [(MotorParams(), 10.0, 1e-9), (IPMSM, 120.0, 1e-4)], ids=["spm", "ipmsm"]
)
def test_measured_torque_of_an_open_loop_voltage_is_the_steady_state(motor, w_m, rel):
    """At a fixed speed under a constant dq command (average modulation: the period's mean
    rotor-frame voltage is the command times ``sin(x)/x``, ``x = ω_r T_s/2``), the mean shaft
    torque over the last 100 periods (the absorbed energy over ``ω ΔT``) is the torque of the
    steady-state currents, exactly for the surface motor (linear in the currents), to the
    current ripple's share for the salient one (the mean of ``i_d i_q`` is not the
    product of the means: 1.05e-5 here, the same at a fifth of the step size). The sampled
    column is the instantaneous torque at the period starts, off the mean by the current
    ripple at that instant (0.7 % for the paper's motor here)."""
    v_d, v_q = -30.0, 0.8 * motor.k_e * w_m + 40.0
    sc = with_dynamometer(Scenario(name="bench", t_end=0.6), w_m)
    res = simulate(
        make_controller("open-loop", v_d=v_d, v_q=v_q),
        sc,
        motor=motor,
        sim=SimulationParams(modulation="average"),
    )
    x = 0.5 * motor.n_p * w_m * 1e-3
    T_ss = _steady_torque(motor, v_d * math.sin(x) / x, v_q * math.sin(x) / x, w_m)
    E_L = res.energy[:, 3]
    T_mean = (E_L[-1] - E_L[-101]) / (w_m * 0.1)
    assert T_mean == pytest.approx(T_ss, rel=rel)
    assert res.T_sh[-100:].mean() == pytest.approx(T_ss, rel=2e-2)


def test_exact_integrator_on_the_dynamometer_is_rk4_to_its_step_error():
    """At a constant dynamometer speed the exact integrator (the frozen-speed closed form,
    exact there) and RK4 at its default step agree to RK4's error (measured 1.1e-9 of the
    current's range; RK4 at 5 µs 1.1e-13) and are two integrations, not one."""
    sc = Scenario(name="d", t_end=0.05, dynamometer=Dynamometer.constant(10.0))
    runs = [
        simulate(make_controller("pi-1"), sc, sim=SimulationParams(integrator=i))
        for i in ("rk4", "exact")
    ]
    assert not np.array_equal(runs[0].i_q, runs[1].i_q)
    assert np.abs(runs[0].i_q - runs[1].i_q).max() <= 1e-8 * np.ptp(runs[0].i_q)


def test_scenario_file_dynamometer_round_trips_and_refuses_a_load():
    data = {
        "scenario": {"name": "bench", "t_end": 0.2},
        "speed_ref": {"steps": [[0.0, 50.0]]},
        "dynamometer": {"ramps": [[0.0, 0.1, 0.0, 20.0]], "sine": {"amplitude": 1.0}},
    }
    sc = parse(data)
    assert sc.dynamometer is not None and sc.load == LoadTorque()
    assert parse(sc.data).dynamometer == sc.dynamometer
    assert sc.describe()["dynamometer"]["values"][0] == 0.0
    with pytest.raises(ParameterError, match="scenario.load: a dynamometer holds"):
        parse({**data, "load": {"steps": [[0.1, 5.0]]}})
    with pytest.raises(ParameterError, match=r"dynamometer.steps\[0\]: must be finite"):
        parse({**data, "dynamometer": {"steps": [[0.0, math.nan]]}})
    with pytest.raises(ParameterError, match="dynamometer.bogus: unknown key"):
        parse({**data, "dynamometer": {"bogus": 1}})


def test_dynamometer_refuses_a_two_mass_shaft_a_locked_rotor_and_non_finite_speeds():
    sc = Scenario(name="d", t_end=0.01, dynamometer=Dynamometer.constant(5.0))
    with pytest.raises(ParameterError, match="dynamometer: holds a rigid shaft"):
        simulate(make_controller("pi-1"), sc, mechanics=MechanicsParams(K_sh=500.0, J_L=0.05))
    with pytest.raises(ParameterError, match="dynamometer: holds the speed already"):
        simulate(make_controller("pi-1"), sc, sim=SimulationParams(lock_rotor=True))
    with pytest.raises(ParameterError, match="dynamometer.speed: must be finite"):
        Dynamometer.constant(math.inf)
    with pytest.raises(ParameterError, match="dynamometer.values: must be finite"):
        Dynamometer(values=(math.nan,))


def test_without_a_dynamometer_the_csv_is_unchanged():
    res = simulate(make_controller("pi-1"), Scenario(name="s", t_end=0.01))
    assert res.T_sh is None and "shaft_torque_Nm" not in res.csv_text()
