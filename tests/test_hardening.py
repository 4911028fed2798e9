"""The command line hardened, item by item: the exact command or call, its exit status
and its one line.

(The bad inputs of every item are also rows of docs/errors.md, run by test_errors.py; the
faults are in test_faults.py. This file holds what needs more than one command.)
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pmsmlab.cli.main import build_parser, main
from pmsmlab.errors import ParameterError, PmsmlabError, PmsmlabWarning

ROOT = Path(__file__).resolve().parents[1]
SIM = ["simulate", "--t-end", "0.05"]


def _err_lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


# --- item 1: default folders and reuse of a folder -----------------------------------------


def test_each_command_has_its_own_default_folder():
    parser = build_parser()
    defaults = {
        c: parser.parse_args([c]).out
        for c in ("simulate", "compare", "stiffness", "bode", "reproduce")
    }
    assert defaults["reproduce"] == "out"  # item 10: as the README and `make run` say
    assert len(set(defaults.values())) == 5
    written_by_reproduce = {"out/tracking", "out/stiffness", "out/bode", "out/evidence"}
    assert not written_by_reproduce & set(defaults.values())


def test_no_plot_into_an_earlier_run_refuses_then_replaces_without_a_mix(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(SIM + ["--out", str(out)]) == 0
    assert (out / "simulation.png").exists()
    capsys.readouterr()
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 2
    err = _err_lines(capsys)
    assert len(err) == 1 and "a run with other settings" in err[0] and "--force" in err[0]
    assert (out / "simulation.png").exists()  # refused: nothing touched
    assert main(SIM + ["--no-plot", "--force", "--out", str(out)]) == 0
    assert not (out / "simulation.png").exists()  # the old figure is gone with its run
    manifest = json.loads((out / ".pmsmlab-run.json").read_text())
    files = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert manifest["files"] == files and manifest["settings"]["no_plot"] is True


def test_same_settings_rerun_is_allowed(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 0
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 0


def test_another_command_is_refused_and_force_keeps_the_cache(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 0
    (out / ".cache").mkdir()
    (out / ".cache" / "point.json").write_text("{}")
    capsys.readouterr()
    assert main(["compare", "--controllers", "pi-1", "--t-end", "0.05", "--out", str(out)]) == 2
    assert "holds the results of `pmsmlab simulate`" in _err_lines(capsys)[0]
    assert (
        main(["compare", "--controllers", "pi-1", "--t-end", "0.05", "--out", str(out), "--force"])
        == 0
    )
    assert not (out / "simulation.csv").exists() and (out / "metrics.csv").exists()
    assert (out / ".cache" / "point.json").exists()


def test_api_claims_the_folder_too(tmp_path):
    from pmsmlab.api import run_simulation

    run_simulation("tracking", "pi-1", tmp_path / "a", t_end=0.05, plot=False)
    with pytest.raises(PmsmlabError, match="--force"):
        run_simulation("tracking", "pi-2", tmp_path / "a", t_end=0.05, plot=False)
    run_simulation("tracking", "pi-2", tmp_path / "a", t_end=0.05, plot=False, force=True)


# --- item 7: two runs into one folder --------------------------------------------------------


@pytest.mark.slow
def test_concurrent_bode_runs_one_is_refused(tmp_path):
    out = tmp_path / "bode"
    args = [
        sys.executable,
        "-m",
        "pmsmlab.cli.main",
        "bode",
        "--controllers",
        "pi-1",
        "--points",
        "3",
        "--fmin",
        "2",
        "--fmax",
        "5",
        "--serial",
        "--quiet",
        "--window-periods",
        "8",
        "--settle-max",
        "3",
        "--out",
        str(out),
    ]  # a few s
    first = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + 60
    while not (out / ".pmsmlab.lock").exists() and first.poll() is None:
        assert time.monotonic() < end
        time.sleep(0.02)
    second = subprocess.run(args, capture_output=True, text=True, timeout=60)
    out1, err1 = first.communicate(timeout=120)
    assert first.returncode == 0, err1
    assert second.returncode == 2
    assert f"in use by process {first.pid} (pmsmlab bode" in second.stderr
    assert len(second.stderr.strip().splitlines()) == 1
    rows = (out / "bode.csv").read_text().strip().splitlines()
    assert len(rows) == 4  # header + the first run's three points, whole


def test_stale_lock_of_a_dead_process_is_removed(tmp_path, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "run"
    out.mkdir()
    import socket

    (out / ".pmsmlab.lock").write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname()}))
    assert main(SIM + ["--no-plot", "--out", str(out)]) == 0
    err = _err_lines(capsys)
    assert any(f"removed the stale lock of process {dead.pid}" in e for e in err)
    assert not (out / ".pmsmlab.lock").exists()


# --- item 2: memory and progress --------------------------------------------------------------


def test_memory_refused_before_any_work(monkeypatch):
    from pmsmlab.api import make_controller, simulate, tracking

    monkeypatch.setenv("PMSMLAB_MEMORY_LIMIT", "1M")
    t0 = time.perf_counter()
    with pytest.raises(
        ParameterError,
        match=r"needs about 7.78 MiB of memory, above the "
        r"limit of 1 MiB",
    ):
        simulate(make_controller("pi-1"), tracking(t_end=10.0))
    assert time.perf_counter() - t0 < 1.0


def test_run_bytes_bounds_the_real_allocation():
    import tracemalloc

    from pmsmlab.api import make_controller, simulate, tracking
    from pmsmlab.engine.budget import run_bytes

    simulate(make_controller("pi-1"), tracking(t_end=0.01))  # warm up (compilation)
    tracemalloc.start()
    res = simulate(make_controller("pi-1"), tracking(t_end=2.0))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    est = run_bytes(2000, 7, 0)
    assert res.t.size == 2000
    assert 0.6 * est < peak < 1.5 * est, (peak, est)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_long_simulation_shows_progress(monkeypatch):
    import pmsmlab.engine.chunks as chunks
    from pmsmlab.api import make_controller, simulate, tracking

    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    monkeypatch.setattr(chunks, "PROGRESS_PERIODS", 1000)
    simulate(make_controller("pi-1"), tracking(t_end=10.0))
    assert "simulate" in term.getvalue() and "period" in term.getvalue()


def test_sweep_preparation_shows_progress(monkeypatch):
    import pmsmlab.analysis.sweep as sw

    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sw, "run_simulation_points", stop)
    settings = sw.SweepSettings(kind="stiffness", frequencies=(10.0, 20.0), settle_max=0.2)
    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(settings, ["pi-1"], executor="serial")
    assert "stiffness: " in term.getvalue()


# --- item 3: Dask is checked before the operating points --------------------------------------


def test_dask_is_checked_before_operating_points(monkeypatch):
    import socket

    import pmsmlab.analysis.sweep as sw

    def never(*args, **kwargs):
        raise AssertionError("an operating point was computed")

    monkeypatch.setattr(sw, "reach_operating_point", never)
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    t0 = time.perf_counter()
    with pytest.raises(PmsmlabError, match=f"127.0.0.1:{port}: Connection refused"):
        sw.run_sweep(sw.SweepSettings(kind="bode"), ["pi-1"], executor=f"tcp://127.0.0.1:{port}")
    assert time.perf_counter() - t0 < 5


def test_dask_timeout_default_is_bounded():
    from pmsmlab.analysis.dask_backend import DASK_TIMEOUT, dask_timeout

    assert DASK_TIMEOUT <= 15
    with pytest.raises(ParameterError, match="dask_timeout"), dask_timeout(-1):
        pass


# --- item 4: the Python API names the argument ------------------------------------------------


def test_api_type_errors_name_the_argument():
    from pmsmlab.api import MotorParams, make_controller, simulate, tracking

    with pytest.raises(TypeError, match="controller name must be a str"):
        make_controller(None)
    with pytest.raises(
        TypeError,
        match=r"controller must be a Controller \(build one: "
        r"make_controller\('mpc-1'\)\), got str",
    ):
        simulate("mpc-1", tracking())
    with pytest.raises(TypeError, match=r"scenario must be a Scenario \(get one: "):
        simulate(make_controller("pi-1"), "tracking")
    with pytest.raises(TypeError, match="motor must be a MotorParams"):
        simulate(make_controller("pi-1"), tracking(), motor={"R": 1.0})
    with pytest.raises(TypeError, match="motor must be a MotorParams"):
        make_controller("pi-1", {"R": 1.0})
    with pytest.raises(
        ValueError,
        match=r"x0: must be a plant state from initial_state\(\)"
        r".*got dtype float64 shape \(4,\)",
    ):
        simulate(make_controller("pi-1"), tracking(t_end=0.01), x0=np.zeros(4))
    with pytest.raises(ValueError, match=r"x0: must be a plant state .*got dtype <U4"):
        simulate(make_controller("pi-1"), tracking(t_end=0.01), x0="rest")
    assert MotorParams().R == 15.5


def test_api_sweep_and_compare_name_a_wrong_type(tmp_path):
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep
    from pmsmlab.report.compare import compare

    with pytest.raises(TypeError, match=r"controllers must be a list of names"):
        run_sweep(SweepSettings(kind="bode"), "pi-1", executor="serial")
    with pytest.raises(TypeError, match=r"settings must be a SweepSettings"):
        run_sweep({"kind": "bode"}, ["pi-1"], executor="serial")
    with pytest.raises(ParameterError, match=r"sweep.frequencies: must be a sequence"):
        SweepSettings(kind="bode", frequencies=10.0)
    with pytest.raises(TypeError, match=r"controllers must be a list of names"):
        compare("pi-1", "tracking", tmp_path)


def test_api_sweep_of_open_loop_is_a_user_error():
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep

    with pytest.raises(ParameterError, match="open-loop cannot be swept"):
        run_sweep(SweepSettings(kind="stiffness"), ["open-loop"], executor="serial")


# --- item 5: options a controller does not read -----------------------------------------------


def test_make_controller_refuses_an_option_it_does_not_read():
    from pmsmlab.api import make_controller

    with pytest.raises(ParameterError, match=r"w_ci: does not apply to mpc-1"):
        make_controller("mpc-1", w_ci=100.0)
    with pytest.raises(ParameterError, match=r"v_d: does not apply to pi-1"):
        make_controller("pi-1", v_d=1.0)
    make_controller("mpc-1", w_ci=None)  # None means "not given"


def test_mpc_1d_without_delay_warns():
    from pmsmlab.api import InverterParams, make_controller

    with pytest.warns(PmsmlabWarning, match="mpc-1d compensates one period"):
        make_controller("mpc-1d")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_controller("mpc-1d", inverter=InverterParams(delay=True))


# --- item 6: Nyquist and limiter use ----------------------------------------------------------


def test_every_pi_bandwidth_is_checked_against_nyquist():
    from pmsmlab.control.pi_design import check_bandwidths

    with pytest.raises(ParameterError, match="design.w_cw: must be below the Nyquist"):
        check_bandwidths(628.0, 1e5, 1e-3)
    with pytest.raises(ParameterError, match="design.w_ci: must be below the Nyquist"):
        check_bandwidths(3200.0, 62.8, 1e-3)
    check_bandwidths(628.0, 62.8, 1e-3)


def test_limiter_summary_counts_exactly():
    from pmsmlab.analysis.limiters import limiter_summary, limiter_usage
    from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE

    flags = np.zeros(200, dtype=np.int64)
    flags[:150] |= LIMIT_CURRENT
    flags[:3] |= LIMIT_VOLTAGE
    assert limiter_usage(flags) == {"voltage": 0.015, "current": 0.75}
    line, mostly = limiter_summary("PI-1", flags)
    assert mostly and line.startswith("PI-1: limiters active: voltage 1.5 %, current 75 %")
    assert limiter_summary("X", np.zeros(5, dtype=np.int64)) == (
        "X: no limiter active in 5 periods",
        False,
    )


def test_simulate_prints_the_limiter_summary_on_stderr(tmp_path, capsys):
    assert (
        main(
            [
                "simulate",
                "--controller",
                "pi-1",
                "--t-end",
                "0.5",
                "--no-plot",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    cap = capsys.readouterr()
    assert "pmsmlab: PI-1: limiters active: voltage 0.4 % of 500 periods" in cap.err
    assert "limiters" not in cap.out


# --- item 8: exit statuses and streams ---------------------------------------------------------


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


# --- item 9: messages that mislead ---------------------------------------------------------------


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


def test_hessian_message_names_the_weight_to_change():
    from pmsmlab.api import make_controller

    with pytest.raises(ParameterError, match="ill-conditioned.*lower lam_w or raise gam_vd"):
        make_controller("mpc-1", lam_w=1e12)


# --- item 10: partial TOML and replay length ------------------------------------------------------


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


# --- item 11: packaging metadata ------------------------------------------------------------------


def test_license_is_an_spdx_string_and_setuptools_knows_it():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "MIT"
    req = [r for r in meta["build-system"]["requires"] if r.startswith("setuptools")][0]
    assert int(req.split(">=")[1].split(".")[0]) >= 77  # SPDX strings: setuptools 77


def test_a_folder_of_an_earlier_pmsmlab_reproduce_is_recognised(tmp_path):
    from pmsmlab.outdir import claim

    out = tmp_path / "out"
    (out / "bode").mkdir(parents=True)
    (out / "bode" / "bode.csv").write_text("x\n")
    (out / "report.html").write_text("<html>")
    (out / "notes.txt").write_text("mine\n")  # not listed by run.json: not ours to delete
    (out / "run.json").write_text(
        json.dumps(
            {
                "command": ["pmsmlab", "reproduce", "--out", "out"],
                "quick": False,
                "started": "2026-01-01T00:00:00+0000",
                "files": ["bode/bode.csv", "report.html", "run.json"],
            }
        )
    )
    with claim(out, "reproduce", {"command": "reproduce", "quick": False}):
        pass  # the same run (`make run` again): allowed, nothing removed
    assert (out / "bode" / "bode.csv").exists()
    (out / ".pmsmlab-run.json").unlink()
    with pytest.raises(PmsmlabError, match="holds the results of `pmsmlab reproduce`.*--force"):
        with claim(out, "reproduce", {"command": "reproduce", "quick": True}):
            pass
    with claim(out, "reproduce", {"command": "reproduce", "quick": True}, force=True):
        assert not (out / "bode").exists() and not (out / "report.html").exists()
        assert (out / "notes.txt").exists()


def test_a_forced_run_that_fails_before_writing_gives_the_old_results_back(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(SIM + ["--out", str(out)]) == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    code = main(SIM + ["--controller", "pi-1", "--w-ci", "1e5", "--force", "--out", str(out)])
    assert code == 2 and "design.w_ci" in capsys.readouterr().err
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before  # the earlier run, its figure and its manifest, untouched


def test_an_http_server_is_not_taken_for_a_dask_scheduler():
    import http.server
    import threading

    from pmsmlab.analysis.dask_backend import check_dask_scheduler

    server = http.server.HTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    address = f"tcp://127.0.0.1:{server.server_address[1]}"
    try:
        t0 = time.perf_counter()
        with pytest.raises(
            PmsmlabError,
            match=f"cannot connect to the Dask scheduler at "
            f"{address}: (not a Dask scheduler|the handsh)",
        ):
            check_dask_scheduler(address, 2.0)
        assert time.perf_counter() - t0 < 5
    finally:
        server.shutdown()
        server.server_close()
