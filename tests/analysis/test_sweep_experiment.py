"""Sweeps with a plant that differs from the design model, and with a scenario as the
operating point."""

import dataclasses
import json
import math

import pytest

from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.cli.main import main
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario_refs import resolve_scenario
from pmsmlab.params import InverterParams, MotorParams

NOMINAL = MotorParams()
PLANT = dataclasses.replace(NOMINAL, J=2 * NOMINAL.J, R=1.3 * NOMINAL.R)
FAST = dict(window_periods=2, settle_max=0.5, modulation="average")


def test_mismatched_plant_sweep_measures_the_plant_and_predicts_with_both():
    s = SweepSettings(kind="stiffness", frequencies=(5.0, 150.0), **FAST)
    res = run_sweep(s, ["pi-1"], NOMINAL, plant_motor=PLANT, executor="serial", progress=False)
    assert res.meta["motor"]["J"] == PLANT.J and res.meta["design_motor"]["J"] == NOMINAL.J
    inv = InverterParams()
    right = linear_closed_loop(make_controller("pi-1", NOMINAL), PLANT, inv, 10.0, 20.0)
    wrong = linear_closed_loop(make_controller("pi-1", PLANT), PLANT, inv, 10.0, 20.0)
    for p in res.points:
        assert p.predicted == right.speed_per_load(p.frequency_hz)
        assert abs(p.predicted - wrong.speed_per_load(p.frequency_hz)) > 1e-3 * abs(p.predicted)
        assert abs(p.measured / p.predicted - 1) < 0.02  # measured on the plant it predicts
    # at 150 Hz the stiffness is the plant's inertia |jωJ + B_m|, not the nominal one
    hf = res.points[1]
    assert (
        abs(
            20 * math.log10(abs(1 / hf.measured))
            - 20 * math.log10(abs(2j * math.pi * 150.0 * PLANT.J + PLANT.B_m))
        )
        < 0.5
    )


def test_scenario_as_operating_point(tmp_path, capsys):
    f = tmp_path / "op.toml"
    f.write_text(
        '[scenario]\nname = "op"\nt_end = 0.5\n[speed_ref]\n'
        "ramps = [[0.0, 0.3, 0.0, 8.0]]\n[load]\nsteps = [[0.2, 15.0]]\n"
    )
    out = tmp_path / "st"
    assert (
        main(
            [
                "stiffness",
                "--controllers",
                "mpc-1",
                "--scenario",
                str(f),
                "--fmin",
                "10",
                "--points",
                "1",
                "--serial",
                "--quiet",
                "--no-cache",
                "--out",
                str(out),
                "--modulation",
                "average",
                "--settle-max",
                "0.3",
            ]
        )
        == 0
    )
    meta = json.loads((out / "stiffness.json").read_text())
    settings = meta["meta"]["settings"] if "meta" in meta else meta["settings"]
    assert settings["w_m"] == 8.0 and settings["T_L"] == 15.0
    text = json.dumps(meta)
    assert '"op"' in text and "ramps" in text
    s = SweepSettings(kind="stiffness", frequencies=(10.0,), **FAST)
    res = run_sweep(s, ["mpc-1"], scenario=resolve_scenario(f), executor="serial", progress=False)
    op = res.operating["mpc-1"]
    assert abs(op["w_m_rad_s"] - 8.0) < 1e-3 and op["t_s"] > 0.5


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--speed", "5"], "give either --scenario or --speed/--load"),
        (["--scenario", "nope"], "scenario: unknown 'nope'"),
    ],
)
def test_sweep_scenario_errors(tmp_path, capsys, extra, needle):
    argv = ["bode", "--controllers", "pi-1", "--out", str(tmp_path), "--serial", "--quiet"]
    if extra[0] != "--scenario":
        argv += ["--scenario", "tracking"]
    assert main(argv + extra) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_sine_scenario_is_refused_as_operating_point(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(
        '[scenario]\nname = "s"\nt_end = 1.0\n[load]\nsine = { amplitude = 1.0, frequency = 2.0 }\n'
    )
    assert main(["stiffness", "--scenario", str(f), "--out", str(tmp_path), "--serial"]) == 2
    assert "must be constant from t_end on" in capsys.readouterr().err
