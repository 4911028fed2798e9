"""Scenario files: the shipped built-ins give today's runs to the bit, every part evaluates
as written, bad files are one-line errors, and a run repeats from its own JSON."""

import bisect
import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from pmsmlab.api import make_controller, simulate
from pmsmlab.cli.main import main
from pmsmlab.engine.scenario import SCENARIOS, tracking
from pmsmlab.engine.scenario_file import load_scenario_file, parse
from pmsmlab.engine.scenario_refs import (
    builtin_scenarios,
    resolve_scenario,
    sweep_operating_point,
)
from pmsmlab.errors import PmsmlabError
from pmsmlab.params import MotorParams, SimulationParams

FIELDS = ("t", "w_ref", "w_m", "i_d", "i_q", "v_d", "v_q", "T_L", "theta_e", "flags")

FULL = """
[scenario]
name = "every-part"
t_end = 0.6
[speed_ref]
steps = [[0.0, 5.0], [0.3, 8.0]]
ramps = [[0.1, 0.25, 0.0, 4.0], [0.4, 0.5, 1.0, -1.0]]
sine = { amplitude = 0.5, frequency = 7.0, phase = 0.3 }
table = "speed.csv"
[load]
steps = [[0.2, 10.0], [0.45, 15.0]]
ramps = [[0.05, 0.35, 0.0, 6.0]]
sine = { amplitude = 2.0, frequency = 3.0, phase = -0.2 }
table = "data/load.csv"
b_1 = 0.05
b_2 = 0.001
"""
SPEED_CSV = "time_s,value\n0.0,0.0\n0.15,1.5\n0.35,-0.5\n0.5,0.25\n"
LOAD_CSV = "time_s,value\n0.1,2.0\n0.3,4.0\n0.55,-1.0\n"


def _write_full(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "speed.csv").write_text(SPEED_CSV)
    (tmp_path / "data" / "load.csv").write_text(LOAD_CSV)
    f = tmp_path / "full.toml"
    f.write_text(FULL)
    return f


def _interp(rows, t):
    ts = [r[0] for r in rows]
    vs = [r[1] for r in rows]
    if t <= ts[0]:
        return vs[0]
    if t >= ts[-1]:
        return vs[-1]
    i = bisect.bisect_right(ts, t)
    return vs[i - 1] + (vs[i] - vs[i - 1]) * (t - ts[i - 1]) / (ts[i] - ts[i - 1])


def _ramp(t, t0, t1, a, b):
    if t < t0:
        return 0.0
    return a + (b - a) * min(1.0, (t - t0) / (t1 - t0))


def speed_by_hand(t):
    step = 8.0 if t >= 0.3 else 5.0
    table = _interp([(0.0, 0.0), (0.15, 1.5), (0.35, -0.5), (0.5, 0.25)], t)
    return (
        step
        + _ramp(t, 0.1, 0.25, 0.0, 4.0)
        + _ramp(t, 0.4, 0.5, 1.0, -1.0)
        + 0.5 * math.sin(2 * math.pi * 7.0 * t + 0.3)
        + table
    )


def load_by_hand(t, w):
    step = 15.0 if t >= 0.45 else 10.0 if t >= 0.2 else 0.0
    table = _interp([(0.1, 2.0), (0.3, 4.0), (0.55, -1.0)], t)
    return (
        step
        + _ramp(t, 0.05, 0.35, 0.0, 6.0)
        + 2.0 * math.sin(2 * math.pi * 3.0 * t - 0.2)
        + table
        + 0.05 * w
        + 0.001 * w * abs(w)
    )


def test_tracking_file_gives_todays_run_to_the_bit():
    sc = resolve_scenario("tracking")
    assert sc.source == "built-in tracking" and sc.events == (1.0, 2.0) and sc.t_end == 3.0
    for name in ("pi-1", "mpc-2"):  # mpc-2 reads the reference beyond t_end
        a = simulate(make_controller(name), tracking())
        b = simulate(make_controller(name), sc)
        for f in FIELDS:
            assert np.array_equal(getattr(a, f), getattr(b, f)), (name, f)


def test_cli_tracking_writes_the_csv_of_the_python_scenario(tmp_path):
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "tracking",
                "--controller",
                "mpc-1",
                "--out",
                str(tmp_path / "cli"),
                "--no-plot",
            ]
        )
        == 0
    )
    simulate(make_controller("mpc-1"), tracking()).write(tmp_path / "py")
    for name in ("simulation.csv", "simulation_phase_currents.csv"):
        assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "py" / name).read_bytes()


def test_builtin_files_agree_with_the_python_scenarios():
    shipped = builtin_scenarios()
    assert {"tracking", "startup", "large-step"} <= set(shipped)
    t = np.arange(0.0, 4.0, 1e-3)
    w = np.linspace(-5, 30, t.size)
    for name in sorted(set(shipped) & set(SCENARIOS)):
        a, b = SCENARIOS[name](), resolve_scenario(name)
        assert (a.t_end, a.events) == (b.t_end, b.events), name
        assert np.array_equal(a.speed_ref(t), b.speed_ref(t)), name
        assert np.array_equal(a.load(t, w), b.load(t, w)), name


def test_every_part_evaluates_as_written_by_hand(tmp_path):
    sc = load_scenario_file(_write_full(tmp_path))
    t = np.concatenate([np.linspace(0, 0.7, 1401), [0.1, 0.25, 0.3, 0.35, 0.45, 0.55]])
    w = np.linspace(-3.0, 12.0, t.size)
    ref = np.array([speed_by_hand(x) for x in t])
    load = np.array([load_by_hand(x, y) for x, y in zip(t, w, strict=True)])
    assert np.max(np.abs(sc.speed_ref(t) - ref)) < 1e-12
    assert np.max(np.abs(sc.load(t, w) - load)) < 1e-12
    assert sc.events == (0.05, 0.2, 0.45)


@pytest.mark.slow
def test_the_load_reaches_the_plant(tmp_path):
    """Rotor free, no torque from the motor (k_e → 0, no friction): J dω/dt = −T_L(t), so
    ω(t_k) = −∫T_L/J, integrated here by adaptive quadrature between the samples with every
    breakpoint of the profile given (error ~1e-12)."""
    sc = load_scenario_file(_write_full(tmp_path))
    data = sc.data
    data["load"].pop("b_1")
    data["load"].pop("b_2")
    sc = parse(data)
    motor = MotorParams(k_e=1e-12, B_m=0.0)
    res = simulate(
        make_controller("open-loop", v_d=0.0, v_q=0.0),
        sc,
        motor,
        sim=SimulationParams(modulation="average", h_max=1e-5),
    )
    breaks = [0.05, 0.1, 0.2, 0.3, 0.35, 0.45, 0.55]
    pieces = [
        quad(
            load_by_hand, a, b, args=(0.0,), points=[x for x in breaks if a < x < b], epsabs=1e-13
        )[0]
        for a, b in zip(res.t[:-1], res.t[1:], strict=True)
    ]
    w = -np.concatenate([[0.0], np.cumsum(pieces)]) / motor.J
    assert np.max(np.abs(res.w_m - w)) < 1e-9  # measured 6e-13


def _err(argv, capsys):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize(
    "edit, needle",
    [
        (("[load]\n", "[load]\nstep = [[1.0, 2.0]]\n"), "load.step: unknown key"),
        (("[speed_ref]\n", "[speed_ref]\nspeed = 1\n"), "speed_ref.speed: unknown key"),
        (("name = ", "nmae = 1\nname = "), "scenario.nmae: unknown key"),
        (("[[0.1, 0.25, 0.0, 4.0]", "[[0.3, 0.25, 0.0, 4.0]"), "t_end must be > t_start"),
        (("[0.45, 15.0]", "[0.75, 15.0]"), "after the scenario's t_end = 0.6 s"),
        (('"data/load.csv"', '"data/nope.csv"'), "cannot read table file"),
        (("sine = { amplitude = 2.0", "sine = { amp = 2.0"), "load.sine.amp: unknown key"),
    ],
)
def test_bad_scenario_files(tmp_path, capsys, edit, needle):
    f = _write_full(tmp_path)
    f.write_text(FULL.replace(*edit, 1))
    err = _err(
        ["simulate", "--scenario", str(f), "--out", str(tmp_path / "o"), "--no-plot"], capsys
    )
    assert needle in err and str(f) in err


def test_non_monotone_table(tmp_path, capsys):
    f = _write_full(tmp_path)
    (tmp_path / "speed.csv").write_text("time_s,value\n0.0,0.0\n0.2,1.0\n0.1,2.0\n")
    err = _err(
        ["simulate", "--scenario", str(f), "--out", str(tmp_path / "o"), "--no-plot"], capsys
    )
    assert "speed_ref.table: times must increase strictly" in err and str(f) in err


def test_unknown_name_and_missing_file(tmp_path, capsys):
    assert "scenario: unknown 'nope'" in _err(["simulate", "--scenario", "nope"], capsys)
    err = _err(["simulate", "--scenario", str(tmp_path / "x.toml")], capsys)
    assert "x.toml: cannot read scenario file" in err


def test_scenarios_command_lists_the_shipped_files(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("tracking", "startup", "large-step"):
        assert name in out
    assert "tracking.toml" in out


@pytest.mark.slow
def test_from_result_repeats_the_run_to_the_bit(tmp_path, capsys):
    f = _write_full(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                str(f),
                "--controller",
                "pi-2",
                "--w-cw",
                "50",
                "--modulation",
                "average",
                "--out",
                str(a),
                "--no-plot",
            ]
        )
        == 0
    )
    meta = json.loads((a / "simulation.json").read_text())
    assert meta["scenario"]["data"]["speed_ref"]["table"]["time_s"] == [0.0, 0.15, 0.35, 0.5]
    assert meta["run"]["controller"] == "pi-2"
    assert meta["run"]["controller_options"] == {"w_cw": 50.0}
    assert meta["run"]["design_motor"] == meta["motor"]
    (tmp_path / "speed.csv").unlink()  # the result holds the table: no file needed
    assert (
        main(
            ["simulate", "--from-result", str(a / "simulation.json"), "--out", str(b), "--no-plot"]
        )
        == 0
    )
    assert (a / "simulation.csv").read_bytes() == (b / "simulation.csv").read_bytes()
    assert (a / "simulation_phase_currents.csv").exists() is False
    capsys.readouterr()  # the two runs' limiter summaries
    err = _err(
        [
            "simulate",
            "--from-result",
            str(a / "simulation.json"),
            "--controller",
            "pi-1",
            "--out",
            str(b),
        ],
        capsys,
    )
    assert "--controller cannot be given with it" in err


def test_t_end_override_keeps_the_parts():
    sc = resolve_scenario("tracking", t_end=0.5)
    assert sc.t_end == 0.5 and sc.data["scenario"]["t_end"] == 3.0  # data: the file's
    assert sc.events == (1.0, 2.0)


def test_sweep_operating_point(tmp_path):
    assert sweep_operating_point(resolve_scenario("tracking")) == (10.0, 30.0)
    f = _write_full(tmp_path)
    with pytest.raises(PmsmlabError, match="must be constant from t_end on"):
        sweep_operating_point(load_scenario_file(f))
