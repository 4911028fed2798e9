"""Sweeps with the effects beyond the paper: the linear ones (delay of N
periods, device on-resistance) are in the prediction and measured = predicted; the nonlinear
ones (dead time, sensors) are named, and a point they dominate carries a quality note."""

import json

import numpy as np
import pytest

from pmsmlab.analysis.sweep import SweepSettings, prediction_leaves_out, run_sweep
from pmsmlab.params import InverterParams, SensorParams
from pmsmlab.report.sweeps import TOL_DB, TOL_DEG, rows, write_sweep

SETTINGS = SweepSettings(kind="stiffness", frequencies=(5.0, 50.0))


def _sweep(inv, sensors=None, options=None):
    return run_sweep(
        SETTINGS,
        ["pi-1"],
        inverter=inv,
        options=options,
        sensors=sensors,
        executor="serial",
        progress=False,
    )


def test_two_period_delay_and_on_resistance_are_predicted():
    """A two-period delay (PI current loop slowed to 250 rad/s to stay stable with it) and
    0.5 Ω of device resistance: the linear model carries both, measured = predicted."""
    res = _sweep(InverterParams(delay=2, r_on=0.5), options={"w_ci": 250.0})
    assert "prediction_leaves_out" not in res.meta
    for r in rows(res):
        assert abs(r["delta_db"]) < TOL_DB and abs(r["delta_deg"]) < TOL_DEG, r
        assert r["flag"] == "" and "quality" not in r
    ideal = rows(_sweep(InverterParams(), options={"w_ci": 250.0}))
    assert abs(ideal[1]["stiffness_db"] - rows(res)[1]["stiffness_db"]) > 0.05


def test_nonlinear_effects_are_named_and_a_dominated_point_is_noted(tmp_path):
    """A 1024-line encoder: its speed quantum (1.53 rad/s) is far above the speed response
    (≈ 0.1 rad/s at 50 Hz), the fit residual is 15 % of the fundamental there: noted."""
    sens = SensorParams(N_lines=1024)
    res = _sweep(InverterParams(dead_time=5e-6), sens)
    named = ["dead time 5e-06 s", "encoder quantization (1024 lines)"]
    assert res.meta["prediction_leaves_out"] == named
    table = rows(res)
    assert all(r["leaves_out"] == ", ".join(named) for r in table)
    assert table[0]["quality"] == ""  # 5 Hz: the residual is small
    assert table[1]["quality"].startswith("nonlinear: residual")
    assert table[1]["thd"] > 0.1
    write_sweep(res, tmp_path, formats=())
    head = (tmp_path / "stiffness.csv").read_text().splitlines()[0].split(",")
    assert head[-2:] == ["leaves_out", "quality"]
    meta = json.loads((tmp_path / "stiffness.json").read_text())
    assert meta["sensors"]["N_lines"] == 1024


def test_what_the_prediction_leaves_out():
    assert prediction_leaves_out(InverterParams(delay=3, r_on=1.0), SensorParams()) == ()
    got = prediction_leaves_out(
        InverterParams(V_0=1.0), SensorParams(tau_w=1e-3, adc_bits=12, sigma_i=0.1)
    )
    assert got == ("device drop 1 V", "ADC 12 bits", "current noise 0.1 A")
    assert prediction_leaves_out(InverterParams(), SensorParams(tau_w=1e-3)) == ()


def test_m_method_and_speed_filter_are_predicted():
    """A very fine encoder (2^22 lines: quantization negligible) and a 3 ms speed filter:
    the M method's averaging and the lag are in the prediction, measured = predicted,
    and the prediction differs from the ideal sensor's (the model matters)."""
    sens = SensorParams(N_lines=2**22, tau_w=3e-3)
    res = _sweep(InverterParams(), sens)
    assert res.meta["prediction_leaves_out"] == ["encoder quantization (4194304 lines)"]
    table = rows(res)
    ideal = rows(_sweep(InverterParams()))
    for r in table:
        assert abs(r["delta_db"]) < TOL_DB and abs(r["delta_deg"]) < TOL_DEG, r
        assert r["flag"] == ""
    moved = [
        abs(r["predicted_stiffness_db"] - r0["predicted_stiffness_db"])
        + abs(r["predicted_phase_deg"] - r0["predicted_phase_deg"]) / 10
        for r, r0 in zip(table, ideal, strict=True)
    ]
    assert max(moved) > 0.5
    # the MPC reads the filtered speed too: its 50 Hz stiffness falls by about 13 dB, and
    # the prediction follows
    s50 = SweepSettings(kind="stiffness", frequencies=(50.0,))
    mpc, mpc0 = (
        rows(run_sweep(s50, ["mpc-1"], sensors=x, executor="serial", progress=False))[0]
        for x in (sens, None)
    )
    assert abs(mpc["delta_db"]) < TOL_DB and abs(mpc["delta_deg"]) < TOL_DEG
    assert mpc0["stiffness_db"] - mpc["stiffness_db"] > 10.0


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_sensor_closed_loop_reduces_to_the_plain_one(delay):
    """With the sampled speed as the source and no filter, the sensor state is the next
    sample's speed: the closed loop is the plain one plus a pole at z = 0, and the
    frequency responses are the same."""
    from pmsmlab.analysis.linear import (
        ClosedLoop,
        closed_loop,
        linearize_plant,
        operating_point,
    )
    from pmsmlab.analysis.sensor_linear import SpeedSensorModel, closed_loop_with_sensor
    from pmsmlab.control.registry import make_controller
    from pmsmlab.params import MotorParams

    motor, inv = MotorParams(), InverterParams(delay=delay)
    op = operating_point(motor, inv, 10.0, 20.0)
    plant = linearize_plant(motor, inv, op)
    ctrl = make_controller("pi-1", motor, inv, w_ci=250.0).linearize(op.i_d, op.i_q, op.w_m)
    plain = closed_loop(plant, ctrl, delay)
    sensor = SpeedSensorModel(plant, 0.0, False, plant.Phi[2].copy(), plant.Gamma[2].copy())
    A, B, _ = closed_loop_with_sensor(plant, ctrl, delay, sensor)
    with_s = ClosedLoop(A=A, B_ref=B, plant=plant, delay=delay, T_s=plant.T_s, sensor=sensor)
    p0 = np.sort_complex(np.append(plain.poles(), 0.0))
    np.testing.assert_allclose(np.sort_complex(with_s.poles()), p0, atol=1e-9)
    for f in (3.0, 30.0, 300.0):
        assert with_s.speed_per_load(f) == pytest.approx(plain.speed_per_load(f), rel=1e-9)
        assert with_s.speed_per_reference(f) == pytest.approx(
            plain.speed_per_reference(f), rel=1e-9
        )


def test_sweep_cli_with_sensors_and_dead_time(tmp_path, capsys):
    from pmsmlab.cli.main import main

    out = tmp_path / "st"
    code = main(
        [
            "stiffness",
            "--controllers",
            "pi-1",
            "--points",
            "1",
            "--fmin",
            "50",
            "--fmax",
            "50",
            "--encoder-lines",
            "1024",
            "--dead-time",
            "5e-6",
            "--serial",
            "--no-cache",
            "--quiet",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "the prediction leaves out dead time 5e-06 s, encoder quantization" in printed
    assert "1 point(s) dominated by it" in printed
    head = (out / "stiffness.csv").read_text().splitlines()[0].split(",")
    assert head[-2:] == ["leaves_out", "quality"]
    assert main(["stiffness", "--adc-bits", "40", "--out", str(out)]) == 2
    assert "sensors.adc_bits" in capsys.readouterr().err
