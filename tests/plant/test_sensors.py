"""Sensors (docs/model.md, "Sensors"): encoder, M-method speed, filter, ADC, seeded noise, and
the controller seeing their output."""

import math

import numpy as np
import pytest

from pmsmlab.cli.main import main
from pmsmlab.control.base import Controller
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, PmsmlabWarning
from pmsmlab.params import InverterParams, MotorParams, SensorParams, load_toml
from pmsmlab.plant import sensors
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.transforms import inverse_park

MOTOR = MotorParams()
T_S = InverterParams().T_s


def _record(**kw):
    return sensors.make_record(MOTOR.n_p, T_S, **kw)


def test_encoder_speed_is_a_multiple_of_the_quantum_and_averages_the_true_speed():
    """At constant speed the M-method speed takes the two neighbouring multiples of
    2π/(4 N_lines T_s) (1.534 rad/s at 1024 lines) and its mean is the true speed."""
    N = 1024
    quantum = 2 * math.pi / (4 * N * T_S)
    assert quantum == pytest.approx(1.534, abs=1e-3)
    assert SensorParams(N_lines=N).speed_quantum(T_S) == pytest.approx(quantum, rel=1e-15)
    rec = _record(N_lines=N)
    w_m = 10.0
    state = sensors.initial_state(rec, 0.3, w_m)
    speeds, errors = [], []
    for k in range(2000):
        theta_e = 0.3 + MOTOR.n_p * w_m * k * T_S
        _, _, w, th = sensors.measure(0.0, 0.0, theta_e, w_m, 0.0, 0.0, rec, state)
        speeds.append(w)
        errors.append(theta_e - th)
    speeds = np.array(speeds)
    counts = speeds / quantum
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert set(np.round(counts).astype(int)) == {6, 7}  # 10 / 1.534 = 6.52
    assert speeds.mean() == pytest.approx(w_m, abs=quantum / 2000 * 2)
    # the Park angle is the counted position: behind by less than one step (electrical)
    errors = np.array(errors)
    assert errors.min() >= 0.0 and errors.max() < MOTOR.n_p * rec.q_theta


def test_speed_filter_is_the_sampled_first_order_lag():
    tau = 5e-3
    rec = _record(tau_w=tau)
    state = sensors.initial_state(rec, 0.0, 0.0)
    out = [sensors.measure(0.0, 0.0, 0.0, 3.0, 0.0, 0.0, rec, state)[2] for _ in range(20)]
    k = np.arange(1, 21)
    np.testing.assert_allclose(out, 3.0 * (1 - np.exp(-k * T_S / tau)), rtol=1e-13)


def test_adc_quantizes_to_the_nearest_code_and_saturates():
    bits, I_range = 10, 20.0
    rec = _record(adc_bits=bits, I_range=I_range)
    q = 2 * I_range / 2**bits
    assert rec.q_i == q
    assert sensors.adc(0.0, rec.q_i, rec.code_max) == 0.0
    assert sensors.adc(0.49 * q, rec.q_i, rec.code_max) == 0.0
    assert sensors.adc(0.51 * q, rec.q_i, rec.code_max) == q
    assert sensors.adc(-1.51 * q, rec.q_i, rec.code_max) == -2 * q
    assert sensors.adc(1e3, rec.q_i, rec.code_max) == I_range - q
    assert sensors.adc(-1e3, rec.q_i, rec.code_max) == -I_range
    # phase currents are what is quantized: a, b on the grid, i_c = -i_a - i_b
    state = sensors.initial_state(rec, 0.0, 0.0)
    i_d, i_q, th = 1.234, -3.21, 0.7
    m_d, m_q, _, _ = sensors.measure(i_d, i_q, th, 0.0, 0.0, 0.0, rec, state)
    i_al, i_be = inverse_park(m_d, m_q, th)
    i_a, i_b = i_al, -0.5 * i_al + math.sqrt(3) / 2 * i_be
    assert i_a / q == pytest.approx(round(i_a / q), abs=1e-9)
    assert i_b / q == pytest.approx(round(i_b / q), abs=1e-9)
    assert math.hypot(m_d - i_d, m_q - i_q) < q


def test_ideal_sensors_pass_the_truth():
    rec = _record()
    state = sensors.initial_state(rec, 0.0, 0.0)
    got = sensors.measure(1.5, -2.5, 0.9, 7.0, 0.0, 0.0, rec, state)
    np.testing.assert_allclose(got, (1.5, -2.5, 7.0, 0.9), rtol=1e-14)
    assert not SensorParams().enabled
    v = sensors.command_in_true_frame(10.0, 20.0, 0.9, 7.0, 0.9, 7.0, rec)
    np.testing.assert_allclose(v, (10.0, 20.0), rtol=1e-14)


@pytest.mark.parametrize("n_delay", [0, 1, 2])
def test_command_turned_at_the_measured_angle(n_delay):
    """The modulator turns the command at θ̂ + (N + ½) n_p ω̂ T_s; the plant-frame command
    gives the same αβ voltage at the true angle."""
    rec = _record(N_lines=256, n_delay=n_delay)
    th_m, w_mm, th, w = 1.0, 9.0, 1.02, 10.0
    v_pl = sensors.command_in_true_frame(30.0, -40.0, th_m, w_mm, th, w, rec)
    adv = (n_delay + 0.5) * MOTOR.n_p * T_S
    np.testing.assert_allclose(
        inverse_park(*v_pl, th + adv * w), inverse_park(30.0, -40.0, th_m + adv * w_mm), rtol=1e-13
    )


def test_noise_is_seeded_and_indexed_by_sample():
    a = sensors.noise(0.1, 7, 0, 100)
    b = sensors.noise(0.1, 7, 40, 60)
    np.testing.assert_array_equal(a[40:], b)
    assert a.std() == pytest.approx(0.1, rel=0.2)
    assert not np.array_equal(a, sensors.noise(0.1, 8, 0, 100))
    assert not sensors.noise(0.0, 7, 0, 5).any()


SENSED = SensorParams(N_lines=1024, adc_bits=12, I_range=25.0, sigma_i=0.02, seed=11, tau_w=2e-3)


def _short():
    return Scenario(
        name="short",
        t_end=0.4,
        speed_ref=SpeedReference(w_0=10.0),
        load=LoadTorque.step_profile([(0.2, 20.0)]),
    )


def test_same_seed_same_run_bit_for_bit_another_seed_not():
    runs = [
        simulate(make_controller("pi-1"), _short(), sensors=s)
        for s in (SENSED, SENSED, SensorParams(**{**SENSED.__dict__, "seed": 12}))
    ]
    for name in ("w_m", "i_d", "i_q", "v_d", "v_q", "measured"):
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name))
    assert not np.array_equal(runs[0].measured, runs[2].measured)
    assert not np.array_equal(runs[0].w_m, runs[2].w_m)


def test_continued_run_equals_the_uninterrupted_one():
    sc = _short()
    whole = simulate(make_controller("pi-1"), sc, sensors=SENSED)
    half = Scenario(name="h", t_end=0.2, speed_ref=sc.speed_ref, load=sc.load)
    first = simulate(make_controller("pi-1"), half, sensors=SENSED)
    second = simulate(make_controller("pi-1"), half, start=first.snapshot, sensors=SENSED)
    np.testing.assert_array_equal(np.concatenate([first.w_m, second.w_m]), whole.w_m)
    np.testing.assert_array_equal(np.concatenate([first.measured, second.measured]), whole.measured)


class _Recorder(Controller):
    """Open loop that records what it is given."""

    name = "recorder"

    def __init__(self):
        self.seen = []

    def reset(self):
        self.seen = []

    def step(self, k, i_d, i_q, w_m, w_ref):
        self.seen.append((i_d, i_q, w_m))
        return 0.0, 100.0


def test_the_controller_sees_the_sensor_output_and_results_keep_both():
    ctrl = _Recorder()
    res = simulate(ctrl, Scenario(name="s", t_end=0.05), sensors=SENSED)
    np.testing.assert_array_equal(np.array(ctrl.seen), res.measured[:, :3])
    assert np.max(np.abs(res.measured[:, 2] - res.w_m)) > 0.1  # quantized speed
    assert np.max(np.abs(res.measured[:, 1] - res.i_q)) < 0.2
    header = res.csv_text().splitlines()[0].split(",")
    assert header[-4:] == ["i_d_meas_A", "i_q_meas_A", "speed_meas_rad_s", "theta_e_meas_rad"]
    assert "sensors" in res.settings
    plain = simulate(_Recorder(), Scenario(name="s", t_end=0.05))
    assert plain.measured is None and "meas" not in plain.csv_text().splitlines()[0]


def test_encoder_in_closed_loop_keeps_the_speed_near_the_reference():
    """PI-1 on the tracking scenario through a 1024-line encoder: the mean speed over the
    last 0.5 s stays within a tenth of the speed quantum of 10 rad/s."""
    res = simulate(make_controller("pi-1"), tracking(), sensors=SensorParams(N_lines=1024))
    last = res.t > 2.5
    assert abs(res.w_m[last].mean() - 10.0) < 0.15


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"N_lines": -1}, "sensors.N_lines"),
        ({"N_lines": 100.5}, "sensors.N_lines"),
        ({"N_lines": True}, "sensors.N_lines"),
        ({"adc_bits": 33}, "sensors.adc_bits"),
        ({"adc_bits": -2}, "sensors.adc_bits"),
        ({"I_range": 0.0}, "sensors.I_range"),
        ({"sigma_i": -0.1}, "sensors.sigma_i"),
        ({"tau_w": -1e-3}, "sensors.tau_w"),
        ({"seed": -1}, "sensors.seed"),
    ],
)
def test_sensor_validation(kwargs, field):
    with pytest.raises(ParameterError) as exc:
        SensorParams(**kwargs)
    assert exc.value.field == field


def test_sensor_toml_and_cli(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text("[sensors]\nN_lines = 2048\nadc_bits = 12\nsigma_i = 0.01\n")
    with pytest.warns(PmsmlabWarning, match=r"an ideal sensor\): tau_w = 0, I_range = 50, seed"):
        s = load_toml(f, SensorParams, "sensors")
    assert s == SensorParams(N_lines=2048, adc_bits=12, sigma_i=0.01)
    out = tmp_path / "run"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "pi-1",
                "--sensors",
                str(f),
                "--seed",
                "3",
                "--t-end",
                "0.05",
                "--no-plot",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    text = (out / "simulation.csv").read_text()
    assert "speed_meas_rad_s" in text.splitlines()[0]
    bad = tmp_path / "bad.toml"
    bad.write_text("[sensors]\nN_lines = 1024\nlines = 3\n")
    capsys.readouterr()
    for argv in (["--sensors", str(bad)], ["--encoder-lines", "-5"]):
        assert main(["simulate", *argv, "--no-plot", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "sensors." in err


def test_the_encoder_sees_the_motor_side_of_a_two_mass_shaft():
    """With an elastic shaft the encoder counts the motor-side angle: the M-method speed
    averages to ω_M over a window, not to ω_L, while the shaft rings."""
    from pmsmlab.control.open_loop import OpenLoop
    from pmsmlab.params import MechanicsParams

    mech = MechanicsParams(J_L=0.15, K_sh=200.0, D_sh=0.05)
    res = simulate(
        OpenLoop(0.0, 100.0),
        Scenario(name="s", t_end=0.3),
        sensors=SensorParams(N_lines=4096),
        mechanics=mech,
    )
    w_hat = res.measured[:, 2]
    # M method: the mean motor-side speed over the previous period
    mean_prev = np.diff(res.theta_e) / (MOTOR.n_p * T_S)
    q = SensorParams(N_lines=4096).speed_quantum(T_S)
    assert np.max(np.abs(w_hat[1:] - mean_prev)) < q * 1.001
    assert np.max(np.abs(res.w_m - res.w_L)) > 5 * q  # the sides differ by far more
