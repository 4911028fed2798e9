"""IMC design of section III: Table II is reproduced from the formulas, bad input is refused."""

from __future__ import annotations

import math

import pytest

from pmsmlab.control.pi_design import (
    PI_PRESETS,
    CascadeDesign,
    PIGains,
    design_imc,
    design_table,
)
from pmsmlab.errors import ParameterError
from pmsmlab.params.motor import MotorParams

# Table II as printed: (K_p, K_i) per row.
TABLE_II = {
    "PI-1_w": (1.171, 43.973),
    "PI-2_w": (1.171, 2.198),
    "PI_i": (23.88, 9734.0),
}

# The printed digits do not come from one choice of bandwidths. With the paper's text values
# (ω_cω = 62.8, ω_ci = 628 rad/s) the formulas give 1.1708 / 43.960 / 2.1980 and
# 23.864 / 9734.0; with 2π·10 and 2π·100 they give 1.1714 / 43.982 / 2.1991 and
# 23.876 / 9738.9. So 2.198 and 9734 match 62.8 and 628 exactly, 23.88 needs 2π·100, and
# 43.973 lies between the two. 62.8 and 2π·10 differ by 5.1e-4 relative (628 and 2π·100
# likewise), so every printed value is checked to a relative 1e-3: the 2π rounding plus
# half a unit of the last printed digit, for either choice of bandwidths.
REL_TOL = 1e-3
BANDWIDTHS = {
    "text values 62.8/628": (62.8, 628.0),
    "2*pi*10 / 2*pi*100": (2 * math.pi * 10, 2 * math.pi * 100),
}


@pytest.mark.parametrize("w_cw, w_ci", BANDWIDTHS.values(), ids=BANDWIDTHS.keys())
def test_table_ii_reproduced(w_cw: float, w_ci: float) -> None:
    motor = MotorParams()
    pi1 = design_imc(motor, w_ci=w_ci, w_cw=w_cw, w_z_factor=PI_PRESETS["pi-1"])
    pi2 = design_imc(motor, w_ci=w_ci, w_cw=w_cw, w_z_factor=PI_PRESETS["pi-2"])
    got = {"PI-1_w": pi1.speed, "PI-2_w": pi2.speed, "PI_i": pi1.current}
    for row, (K_p, K_i) in TABLE_II.items():
        assert got[row].K_p == pytest.approx(K_p, rel=REL_TOL), row
        assert got[row].K_i == pytest.approx(K_i, rel=REL_TOL), row
    assert pi1.current == pi2.current  # the same current PI serves both tunings


def test_table_ii_exact_digits_with_text_bandwidths() -> None:
    """The rows that the text bandwidths reproduce to every printed digit."""
    motor = MotorParams()
    pi1 = design_imc(motor)  # defaults: 628, 62.8, PI-1
    pi2 = design_imc(motor, w_z_factor=300.0)
    assert round(pi1.speed.K_p, 3) == 1.171
    assert round(pi2.speed.K_p, 3) == 1.171
    assert round(pi2.speed.K_i, 3) == 2.198
    assert round(pi1.current.K_i) == 9734
    # The zeros of Table II's first column.
    assert pi1.w_z == pytest.approx(6000 * motor.B_m / motor.J)
    assert pi2.w_z == pytest.approx(300 * motor.B_m / motor.J)
    assert pi1.current.w_z == pytest.approx(motor.R / motor.L_e)


def test_design_formulas_on_another_motor() -> None:
    motor = MotorParams(R=2.0, L=10e-3, L_m=2e-3, J=0.01, B_m=1e-3, P=8, k_e=0.5)
    d = design_imc(motor, w_ci=1000.0, w_cw=50.0, w_z_factor=10.0, T_s=1e-4)
    assert d.current == PIGains(K_p=1000.0 * 8e-3, K_i=1000.0 * 2.0)
    assert d.speed.K_p == pytest.approx(50.0 * 0.01 / 0.75)
    assert d.w_z == pytest.approx(10.0 * 1e-3 / 0.01)
    assert d.speed.K_i == pytest.approx(d.speed.K_p * d.w_z)
    assert isinstance(d, CascadeDesign)


def test_design_table_rows() -> None:
    d = design_imc(MotorParams())
    rows = design_table(d)
    assert [r["loop"] for r in rows] == ["speed", "current"]
    for r in rows:
        assert set(r) == {"loop", "w_z_rad_s", "K_p", "K_i", "w_c_rad_s"}
    assert rows[0]["K_p"] == d.speed.K_p and rows[0]["K_i"] == d.speed.K_i
    assert rows[0]["w_c_rad_s"] == 62.8 and rows[1]["w_c_rad_s"] == 628.0
    assert rows[1]["w_z_rad_s"] == pytest.approx(15.5 / 38e-3)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"w_ci": 0.0}, "design.w_ci"),
        ({"w_ci": -628.0}, "design.w_ci"),
        ({"w_cw": 0.0}, "design.w_cw"),
        ({"w_cw": float("nan")}, "design.w_cw"),
        ({"w_z_factor": -1.0}, "design.w_z_factor"),
        ({"T_s": 0.0}, "design.T_s"),
        ({"w_ci": math.pi / 1e-3}, "design.w_ci"),  # exactly Nyquist at 1 ms
        ({"w_ci": 5000.0}, "design.w_ci"),  # above Nyquist at 1 ms
    ],
)
def test_bad_design_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as exc:
        design_imc(MotorParams(), **kwargs)
    assert exc.value.field == field
    assert field in str(exc.value)


def test_nyquist_limit_follows_the_period() -> None:
    # At T_s = 5 ms the Nyquist rate is pi/5e-3 = 628.3 rad/s: 628 passes, 629 does not.
    design_imc(MotorParams(), w_ci=628.0, T_s=5e-3)
    with pytest.raises(ParameterError, match=r"design\.w_ci") as exc:
        design_imc(MotorParams(), w_ci=629.0, T_s=5e-3)
    assert "Nyquist" in str(exc.value)


def test_nonpositive_bandwidth_message() -> None:
    with pytest.raises(ParameterError, match=r"design\.w_ci: must be > 0, got -1"):
        design_imc(MotorParams(), w_ci=-1.0)


def test_every_pi_bandwidth_is_checked_against_nyquist():
    from pmsmlab.control.pi_design import check_bandwidths

    with pytest.raises(ParameterError, match="design.w_cw: must be below the Nyquist"):
        check_bandwidths(628.0, 1e5, 1e-3)
    with pytest.raises(ParameterError, match="design.w_ci: must be below the Nyquist"):
        check_bandwidths(3200.0, 62.8, 1e-3)
    check_bandwidths(628.0, 62.8, 1e-3)
