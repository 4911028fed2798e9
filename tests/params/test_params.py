"""Parameter dataclasses: paper defaults, validation naming field and reason, TOML."""

import math

import pytest

from pmsmlab.errors import ParameterError, PmsmlabError, PmsmlabWarning
from pmsmlab.params import InverterParams, MotorParams, SimulationParams, check_duration, load_toml


def test_paper_defaults():
    m = MotorParams()
    assert (m.R, m.L, m.L_m, m.J, m.B_m, m.P, m.k_e) == (
        15.5,
        76e-3,
        38e-3,
        0.1566,
        0.98e-3,
        48,
        5.6,
    )
    assert m.L_e == pytest.approx(38e-3)
    assert m.n_p == 24
    assert InverterParams().T_s == 1e-3
    # the ±200 V corner lies inside the linear range of SVM
    assert math.hypot(200, 200) < InverterParams().v_linear_max


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"R": 0.0}, "motor.R"),
        ({"R": -1.0}, "motor.R"),
        ({"L": 0.03}, "motor.L"),
        ({"L": 0.038}, "motor.L"),
        ({"J": 0.0}, "motor.J"),
        ({"B_m": -1e-3}, "motor.B_m"),
        ({"P": 47}, "motor.P"),
        ({"P": 0}, "motor.P"),
        ({"P": -4}, "motor.P"),
        ({"P": 4.5}, "motor.P"),
        ({"R": math.nan}, "motor.R"),
        ({"J": math.inf}, "motor.J"),
        ({"k_e": "5.6"}, "motor.k_e"),
    ],
)
def test_motor_validation(kwargs, field):
    with pytest.raises(ParameterError) as exc:
        MotorParams(**kwargs)
    assert exc.value.field == field
    assert str(exc.value).startswith(field + ":")


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"V_dc": 0.0}, "inverter.V_dc"),
        ({"V_dc": -540.0}, "inverter.V_dc"),
        ({"f_sw": 0.0}, "inverter.f_sw"),
        ({"f_sw": math.nan}, "inverter.f_sw"),
    ],
)
def test_inverter_validation(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        InverterParams(**kwargs)


def test_simulation_validation():
    with pytest.raises(ParameterError, match="simulation.modulation"):
        SimulationParams(modulation="pwm")
    with pytest.raises(ParameterError, match="simulation.h_max"):
        SimulationParams(h_max=0.0)


def test_duration_must_be_whole_periods():
    assert check_duration(3.0, 1e-3) == 3000
    with pytest.raises(ParameterError, match="whole number of switching periods"):
        check_duration(3.0005, 1e-3)
    with pytest.raises(ParameterError, match="t_end"):
        check_duration(0.0, 1e-3)


def test_toml_roundtrip_and_unknown_key(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text("[motor]\nR = 1.2\nP = 8\n")
    with pytest.warns(PmsmlabWarning, match=r"L = 0.076, L_m = 0.038, J = 0.1566"):
        m = load_toml(f, MotorParams, "motor")
    assert m.R == 1.2 and m.P == 8 and m.J == MotorParams().J
    f.write_text("R = 1.2\nJj = 3\n")
    with pytest.raises(ParameterError, match=r"motor.Jj: unknown key"):
        load_toml(f, MotorParams, "motor")
    f.write_text("R = -1\n")
    with pytest.raises(ParameterError, match=r"motor.R: must be > 0"):
        load_toml(f, MotorParams, "motor")
    f.write_text("R = = 1\n")
    with pytest.raises(PmsmlabError, match="not valid TOML"):
        load_toml(f, MotorParams, "motor")
    with pytest.raises(PmsmlabError, match="cannot read"):
        load_toml(tmp_path / "missing.toml", MotorParams, "motor")


def test_partial_motor_toml_names_the_defaults_or_says_base(tmp_path):
    from pmsmlab.params import MotorParams, load_toml

    f = tmp_path / "m.toml"
    f.write_text("[motor]\nR = 12.0\n")
    with pytest.warns(PmsmlabWarning, match=r"take the paper's values \(Table I\): L = 0.076, L_m"):
        assert load_toml(f, MotorParams, "motor").R == 12.0
    f.write_text('base = "paper"\n[motor]\nR = 12.0\n')
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_toml(f, MotorParams, "motor").L == MotorParams().L
