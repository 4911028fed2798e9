"""The command line: files written, one-line errors with exit status 2, no traceback."""

import json
import subprocess
import sys

import pytest

from pmsmlab.cli.main import main

HEADER = "time_s,speed_ref_rad_s,speed_rad_s,i_d_A,i_q_A,v_d_V,v_q_V,load_torque_Nm"


@pytest.mark.slow
def test_simulate_writes_csv_json_png(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(
            [
                "simulate",
                "--scenario",
                "tracking",
                "--controller",
                "open-loop",
                "--out",
                str(out),
                "--t-end",
                "0.2",
            ]
        )
        == 0
    )
    csv = (out / "simulation.csv").read_text().splitlines()
    assert csv[0].startswith(HEADER)
    assert len(csv) == 201
    meta = json.loads((out / "simulation.json").read_text())
    assert meta["pmsmlab_version"] and meta["motor"]["R"] == 15.5
    assert meta["scenario"]["t_end"] == 0.2 and meta["status"] == "ok"
    assert (out / "simulation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "simulation_phase_currents.csv").exists()
    assert not list(out.glob(".*.tmp"))


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["simulate", "--controller", "nope"], "controller: unknown 'nope' (valid: open-loop"),
        (["simulate", "--scenario", "nope"], "scenario: unknown 'nope'"),
        (["simulate", "--t-end", "0.0005"], "scenario.t_end: must be a whole number"),
        (["simulate", "--t-end", "-1"], "t_end: must be > 0"),
        (["simulate", "--modulation", "pwm"], "invalid choice: 'pwm'"),
        (["simulate", "--v-dc", "0"], "inverter.V_dc: must be > 0"),
        (
            ["simulate", "--controller", "open-loop", "--v-q", "nan"],
            "open_loop.v_q: must be finite",
        ),
        (["simulate", "--motor", "/nonexistent.toml"], "cannot read"),
    ],
)
def test_user_errors_are_one_line_exit_2(argv, needle, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        code = main(argv + ["--out", str(tmp_path), "--no-plot"])
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert needle in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_bad_motor_file(tmp_path, capsys):
    f = tmp_path / "m.toml"
    f.write_text("[motor]\nR = 1.0\nLm = 0.01\n")
    assert main(["simulate", "--motor", str(f), "--out", str(tmp_path), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "motor.Lm: unknown key" in err and str(f) in err


def test_divergence_exit_3_keeps_results(tmp_path, capsys):
    code = main(["simulate", "--i-trip", "1", "--out", str(tmp_path), "--no-plot"])
    assert code == 3
    assert "current trip at t = 0.001 s" in capsys.readouterr().err
    meta = json.loads((tmp_path / "simulation.json").read_text())
    assert meta["status"].startswith("current trip")


@pytest.mark.slow
def test_console_script_runs_without_traceback(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pmsmlab.cli.main",
            "simulate",
            "--controller",
            "bad",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


def test_tune_reproduces_table2_as_json(capsys):
    assert main(["tune", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["PI-1_speed"]["K_p"] == pytest.approx(1.171, abs=5e-4)
    assert d["PI-1_speed"]["K_i"] == pytest.approx(43.973, rel=1e-3)
    assert d["PI-2_speed"]["K_i"] == pytest.approx(2.198, abs=5e-4)
    assert d["PI_current"]["K_p"] == pytest.approx(23.88, rel=1e-3)
    assert d["PI_current"]["K_i"] == pytest.approx(9734, abs=0.5)


def test_tune_table_and_bad_bandwidth(capsys):
    assert main(["tune"]) == 0
    out = capsys.readouterr().out
    assert "PI-1_speed" in out and "PI_current" in out
    assert main(["tune", "--w-ci", "3200"]) == 2
    assert "design.w_ci" in capsys.readouterr().err
    assert main(["tune", "--w-cw", "0"]) == 2
    assert "design.w_cw: must be > 0" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["simulate", "--controller", "mpc-1", "--horizon-m", "9"], "mpc.M"),
        (["simulate", "--controller", "mpc-1", "--lam-w", "-1"], "mpc.lam_w"),
        (["simulate", "--controller", "pi-1", "--w-ci", "-5"], "pi.w_ci: must be > 0"),
        (["compare", "--controllers", "pi-1,foo"], "valid: open-loop, pi-1, pi-2, mpc-1, mpc-2"),
    ],
)
def test_controller_setting_errors(argv, needle, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_compare_writes_overlay_and_metrics(tmp_path, capsys):
    """A smoke test of the command: its files and table rows. The figures of merit it writes
    are checked in ``tests/analysis/test_tracking.py`` (synthetic runs with known rise, overshoot,
    dip and recovery; the paper's controllers on the tracking run)."""
    assert (
        main(["compare", "--controllers", "pi-1,mpc-1", "--t-end", "1.2", "--out", str(tmp_path)])
        == 0
    )
    assert "PI-1" in capsys.readouterr().out
    head = (tmp_path / "metrics.csv").read_text().splitlines()
    assert head[0].startswith("controller") and len(head) == 3
    assert (tmp_path / "compare.png").exists() and (tmp_path / "compare.svg").exists()


def test_replay_inverter_file_and_controller_options_reach_the_run(tmp_path, capsys):
    """--replay, --inverter and the PI settings arrive in the run (and in its JSON)."""
    base = tmp_path / "base"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "open-loop",
                "--v-q",
                "80",
                "--t-end",
                "0.05",
                "--out",
                str(base),
                "--no-plot",
            ]
        )
        == 0
    )
    rep = tmp_path / "rep"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "open-loop",
                "--replay",
                str(base / "simulation.csv"),
                "--t-end",
                "0.05",
                "--out",
                str(rep),
                "--no-plot",
            ]
        )
        == 0
    )
    a = (base / "simulation.csv").read_text().splitlines()
    b = (rep / "simulation.csv").read_text().splitlines()
    assert a[1:] == b[1:]
    inv = tmp_path / "inv.toml"
    inv.write_text("[inverter]\nV_dc = 600.0\ndelay = true\n")
    pi = tmp_path / "pi"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "pi-1",
                "--inverter",
                str(inv),
                "--t-end",
                "0.1",
                "--discretization",
                "tustin",
                "--feedforward",
                "--i-q-max",
                "15",
                "--out",
                str(pi),
                "--no-plot",
            ]
        )
        == 0
    )
    meta = json.loads((pi / "simulation.json").read_text())
    assert meta["inverter"] == {
        "V_dc": 600.0,
        "f_sw": 1000.0,
        "delay": 1,
        "dead_time": 0.0,
        "V_0": 0.0,
        "r_on": 0.0,
        "k_u": 0.95,
    }  # delay = true means one period
    ctrl = meta["controller"]
    assert ctrl["discretization"] == "tustin" and ctrl["feedforward"] is True
    assert ctrl["i_q_max"] == 15.0
    inv.write_text("[inverter]\nVdc = 600.0\n")
    assert main(["simulate", "--inverter", str(inv), "--out", str(pi), "--no-plot"]) == 2
    assert "inverter.Vdc: unknown key" in capsys.readouterr().err


def _err_lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


def test_sweep_with_a_failed_point_exits_3_on_stderr(tmp_path, capsys, monkeypatch):
    import pmsmlab.analysis.sweep as sw

    real = sw.measure_point

    def flaky(point):
        if point["f"] > 150:
            raise RuntimeError("boom")
        return real(point)

    monkeypatch.setattr(sw, "measure_point", flaky)
    # flaky lives in this file, which counts as the user's code: say it is not
    monkeypatch.setattr("pmsmlab.analysis.point_call.location", lambda exc: "")
    code = main(
        [
            "stiffness",
            "--controllers",
            "pi-1",
            "--points",
            "2",
            "--fmin",
            "100",
            "--fmax",
            "200",
            "--serial",
            "--quiet",
            "--window-periods",
            "1",
            "--settle-max",
            "0.1",
            "--out",
            str(tmp_path / "s"),
        ]
    )
    cap = capsys.readouterr()
    assert code == 3
    assert "pmsmlab: failed: PI-1 200 Hz: RuntimeError: boom" in cap.err
    assert "boom" not in cap.out
    assert "(2 run: 1 computed, 0 from cache, 1 failed)" in cap.out


def test_compare_labels_a_trip_tripped(tmp_path, capsys):
    assert (
        main(
            [
                "compare",
                "--controllers",
                "pi-1",
                "--t-end",
                "0.01",
                "--i-trip",
                "1",
                "--out",
                str(tmp_path),
            ]
        )
        == 3
    )
    cap = capsys.readouterr()
    assert "TRIPPED" in cap.out and "DIVERGED" not in cap.out


def test_internal_errors_are_one_line_exit_1(capsys, monkeypatch):
    import functools
    import operator

    import pmsmlab.cli.main as cli

    parser = cli.build_parser()
    args = parser.parse_args(["tune"])
    args.func = functools.partial(operator.truediv, 1)  # 1 / args: raised in no user's code
    monkeypatch.delenv("PMSMLAB_DEBUG", raising=False)
    assert cli._run(args) == 1
    err = _err_lines(capsys)
    assert err == [
        "pmsmlab: internal error: TypeError: unsupported operand type(s) for /: 'int' and "
        "'Namespace' (a bug; PMSMLAB_DEBUG=1 shows the traceback)"
    ]


def test_recovery_is_na_for_load_steps_after_the_end(tmp_path, capsys):
    from pmsmlab.report.study import NOT_AVAILABLE

    assert main(["compare", "--controllers", "pi-1", "--t-end", "0.5", "--out", str(tmp_path)]) == 0
    row = [r for r in capsys.readouterr().out.splitlines() if r.startswith("PI-1")][0]
    assert row.split().count(NOT_AVAILABLE) == 4  # dip and recovery of both load steps


@pytest.mark.slow
def test_cached_count_never_exceeds_the_points(tmp_path, capsys):
    args = [
        "stiffness",
        "--controllers",
        "pi-1",
        "--points",
        "2",
        "--fmin",
        "100",
        "--fmax",
        "200",
        "--serial",
        "--quiet",
        "--window-periods",
        "1",
        "--settle-max",
        "0.1",
        "--save-traces",
        "150",
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 0
    capsys.readouterr()
    assert main(args) == 0
    assert "2 points -> " in (out := capsys.readouterr().out)
    assert "(3 run, 1 for traces: 0 computed, 3 from cache, 0 failed)" in out
