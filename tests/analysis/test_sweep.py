"""Sinestream sweeps: the machinery on an LTI stand-in, measurement against prediction,
physics at high frequency, executors, resume, refusals."""

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.signal import dlsim

from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.analysis.sweep_point import sinestream_point
from pmsmlab.analysis.sweep_settings import log_frequencies
from pmsmlab.cli.main import main
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, MotorParams
from pmsmlab.report.sweeps import TOL_DB, TOL_DEG, rows

FREQS = (2.0, 3.5, 10.0, 30.0, 80.0, 200.0)


def test_machinery_on_an_lti_stand_in_matches_the_closed_form():
    """A discrete second-order system through the same settle/window/estimation code."""
    T_s = 1e-3
    a1, a2, b0, b1 = -1.6, 0.7, 0.05, 0.04
    num, den = [b0, b1, 0.0], [1.0, a1, a2]
    for f in (2.0, 17.3, 120.0, 333.0):

        def run(t_end, f=f):
            n = round(t_end / T_s)
            t = np.arange(n) * T_s
            _, y = dlsim((num, den, T_s), 2.5 * np.sin(2 * np.pi * f * t))
            return t, y[:, 0], np.zeros(n, dtype=int)

        r = sinestream_point(run, f, 2.5, t_settle=0.2, window_s=max(4 / f, 0.1), T_s=T_s)
        z = np.exp(2j * np.pi * f * T_s)
        exact = (b0 + b1 / z) / (1 + a1 / z + a2 / z**2)
        got = complex(r["re"], r["im"])
        assert abs(got) == pytest.approx(abs(exact), rel=1e-3)
        assert np.angle(got / exact) == pytest.approx(0.0, abs=1e-3)
        assert r["thd"] < 1e-3 and r["flags"] == 0


@pytest.fixture(scope="module")
def stiffness():
    s = SweepSettings(kind="stiffness", frequencies=FREQS)
    return rows(run_sweep(s, ["pi-1", "pi-2", "mpc-1"], executor="process", progress=False))


@pytest.fixture(scope="module")
def bode():
    s = SweepSettings(kind="bode", frequencies=log_frequencies(2, 200, 12))
    return rows(
        run_sweep(s, ["pi-1", "pi-2", "mpc-1", "mpc-2"], executor="process", progress=False)
    )


def _check_agreement(table):
    """Every point: no limiter, measurement within TOL_DB / TOL_DEG of the linear prediction,
    not flagged. Returns the number of points checked."""
    for r in table:
        assert not r["limiter_active"], r
        assert abs(r["delta_db"]) < TOL_DB, r
        assert abs(r["delta_deg"]) < TOL_DEG, r
        assert r["flag"] == "", r
    return len(table)


def test_stiffness_measured_equals_predicted(stiffness):
    assert _check_agreement(stiffness) == 3 * len(FREQS)


def test_bode_measured_equals_predicted(bode):
    # every point, the ones below -20 dB included (down to -37 dB at 200 Hz for MPC-2): the
    # sinestream estimate stays within 0.01 dB and 0.4° of the prediction there too
    assert _check_agreement(bode) == 4 * 12
    assert min(r["gain_db"] for r in bode) < -30.0


def test_high_frequency_stiffness_is_inertia_alone(stiffness):
    m = MotorParams()
    inertia_db = 20 * math.log10(abs(2j * math.pi * 200.0 * m.J + m.B_m))
    at_200 = {
        r["controller"]: r["stiffness_db"]
        for r in stiffness
        if r["frequency_hz"] == 200.0 and r["controller"] in ("PI-1", "PI-2")
    }
    assert set(at_200) == {"PI-1", "PI-2"}, "the sweep has no 200 Hz point of a PI"
    for name, db in at_200.items():
        assert abs(db - inertia_db) < 1.0, (name, db, inertia_db)


def test_paper_claims_on_the_measured_sweeps(stiffness, bode):
    def st(name, f):
        return next(
            r["stiffness_db"]
            for r in stiffness
            if r["controller"] == name and r["frequency_hz"] == f
        )

    for f in (2.0, 3.5):  # low frequency: MPC stiffest, PI-1 over PI-2
        assert st("MPC-1", f) > st("PI-1", f) > st("PI-2", f)

    def bandwidth(name):
        rs = [r for r in bode if r["controller"] == name]
        above = [r["frequency_hz"] for r in rs if r["gain_db"] >= -3.0]
        return max(above)

    assert min(bandwidth("MPC-1"), bandwidth("MPC-2")) > max(bandwidth("PI-1"), bandwidth("PI-2"))

    def lag(name, f):
        r = next(r for r in bode if r["controller"] == name and r["frequency_hz"] == f)
        return -r["phase_deg"]

    for f in sorted({r["frequency_hz"] for r in bode}):
        if f <= 50.0:
            assert lag("MPC-2", f) < lag("MPC-1", f)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_numbers():
    s = SweepSettings(kind="bode", frequencies=(5.0, 40.0))
    a = rows(run_sweep(s, ["mpc-1"], executor="serial", progress=False))
    b = rows(run_sweep(s, ["mpc-1"], executor="local", workers=2, progress=False))
    for ra, rb in zip(a, b, strict=True):
        assert ra["gain_db"] == rb["gain_db"] and ra["phase_deg"] == rb["phase_deg"]


@pytest.mark.slow
def test_sweep_killed_half_way_resumes(tmp_path):
    out = tmp_path / "st"
    n = 30  # enough points (a few seconds) that the kill lands half-way even on a busy machine
    cmd = [
        sys.executable,
        "-m",
        "pmsmlab.cli.main",
        "stiffness",
        "--controllers",
        "pi-1",
        "--points",
        str(n),
        "--fmin",
        "2",
        "--serial",
        "--quiet",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(cmd)
    cache = out / ".cache"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(cache.glob("*.json"))) < 3:
        time.sleep(0.01)
    proc.kill()
    proc.wait()
    done = len(list(cache.glob("*.json")))
    assert 3 <= done < n
    s = SweepSettings(kind="stiffness", frequencies=tuple(log_frequencies(2, 200, n)))
    res = run_sweep(s, ["pi-1"], executor="serial", cache_dir=cache, progress=False)
    assert res.meta["cached_points"] == done
    fresh = run_sweep(s, ["pi-1"], executor="serial", progress=False)
    assert [p.measured for p in res.points] == [p.measured for p in fresh.points]


def test_frequencies_at_or_above_nyquist_are_refused():
    with pytest.raises(ParameterError, match="half the control rate"):
        run_sweep(SweepSettings(kind="bode", frequencies=(500.0,)), ["pi-1"], progress=False)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["bode", "--fmax", "600"], "at or above half the control rate (500 Hz)"),
        (["stiffness", "--controllers", "pi-9"], "controller: unknown 'pi-9'"),
        (["stiffness", "--points", "0"], "points: must be a whole number >= 1"),
        (["bode", "--fmin", "-1"], "fmin: must be > 0"),
        (["bode", "--amplitude", "0"], "sweep.amplitude: must be > 0"),
        (["bode", "--save-traces", "ten"], "save-traces: expected comma-separated numbers"),
    ],
)
def test_sweep_user_errors(argv, needle, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path), "--quiet", "--serial"]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_cli_writes_files_and_traces(tmp_path, capsys):
    assert (
        main(
            [
                "bode",
                "--controllers",
                "mpc-1",
                "--points",
                "2",
                "--fmin",
                "10",
                "--fmax",
                "20",
                "--save-traces",
                "15",
                "--out",
                str(tmp_path),
                "--quiet",
                "--serial",
            ]
        )
        == 0
    )
    head = (tmp_path / "bode.csv").read_text().splitlines()[0].split(",")
    for col in (
        "controller",
        "frequency_hz",
        "gain_db",
        "phase_deg",
        "predicted_gain_db",
        "thd",
        "settling",
        "limiter_active",
        "flag",
    ):
        assert col in head
    meta = json.loads((tmp_path / "bode.json").read_text())
    assert meta["settings"]["kind"] == "bode" and meta["settings"]["amplitude"] == 1.0
    assert (tmp_path / "bode.svg").read_text().lstrip().startswith("<?xml")
    assert (tmp_path / "traces" / "bode_mpc-1_15Hz.csv").exists()


def test_delay_option_measured_equals_predicted():
    """The one-period computation delay enters the linear model as a state."""
    s = SweepSettings(kind="bode", frequencies=(6.3, 63.0))
    inv = InverterParams(delay=True)
    table = rows(run_sweep(s, ["pi-1"], inverter=inv, executor="serial", progress=False))
    for r in table:
        assert abs(r["delta_db"]) < TOL_DB and abs(r["delta_deg"]) < TOL_DEG
    no_delay = rows(run_sweep(s, ["pi-1"], executor="serial", progress=False))
    assert table[1]["phase_deg"] < no_delay[1]["phase_deg"] - 2.0  # the delay costs phase


def test_unstable_closed_loop_is_refused_with_its_pole():
    """The paper's MPC does not model a computation delay; with one it is unstable."""
    s = SweepSettings(kind="bode", frequencies=(5.0,))
    with pytest.raises(
        ParameterError,
        match=r"controller MPC-1: its linear closed loop is "
        r"unstable at 5 rad/s \(pole \|z\| = 1\.1",
    ):
        run_sweep(s, ["mpc-1"], inverter=InverterParams(delay=True), progress=False)


def test_cache_version_follows_the_source(tmp_path):
    """A cached point computed by other code is not served: the version hashes the source."""
    from pmsmlab.analysis.cache import code_version

    (tmp_path / "a.py").write_text("x = 1\n")
    v1 = code_version(tmp_path)
    assert v1 == code_version(tmp_path) and v1.startswith("0.1.0+")
    (tmp_path / "a.py").write_text("x = 2\n")
    assert code_version(tmp_path) != v1
    assert code_version() != v1  # the real package


def test_sweep_integrator_reaches_the_points_and_moves_only_last_digits(monkeypatch, tmp_path):
    """``SweepSettings.integrator`` (default exact, or $PMSMLAB_INTEGRATOR) is what the points
    simulate with and part of their cache key: with one cache folder, the exact run is not
    served RK4's point, and its gain differs from RK4's by far less than the sweep's
    tolerance; an unknown integrator is refused by name."""
    from pmsmlab.params.simulation import INTEGRATOR_ENV

    monkeypatch.delenv(INTEGRATOR_ENV, raising=False)
    assert SweepSettings(kind="bode").integrator == "exact"
    monkeypatch.setenv(INTEGRATOR_ENV, "rk4")
    assert SweepSettings(kind="bode").integrator == "rk4"
    with pytest.raises(ParameterError, match="simulation.integrator"):
        SweepSettings(kind="bode", integrator="euler")
    gains = {}
    for integrator in ("rk4", "exact"):
        s = SweepSettings(kind="bode", frequencies=(40.0,), integrator=integrator)
        res = run_sweep(s, ["pi-1"], executor="serial", progress=False, cache_dir=tmp_path)
        gains[integrator] = rows(res)[0]["gain_db"]
    assert gains["rk4"] != gains["exact"]
    assert gains["rk4"] == pytest.approx(gains["exact"], abs=1e-4)


def test_flag_text_names_the_quantity_measured():
    """A stiffness point at +25 dB that departs from its prediction is a small speed
    response: the flag says "stiffness above", never "response below"."""
    from pmsmlab.analysis.sweep_settings import SweepPoint
    from pmsmlab.report.sweeps import point_row

    def point(measured: complex) -> SweepPoint:
        return SweepPoint("PI-1", 100.0, measured, 1.0 / 17.78, 0.01, 1e-4, "", 1.0, 0.1)

    stiff = point_row("stiffness", point(1.0 / 20.0))  # 26.0 dB measured, 25.0 predicted
    assert stiff["stiffness_db"] == pytest.approx(26.02, abs=0.01)
    assert (
        stiff["flag"]
        == "differs from linear prediction: stiffness above +20 dB (a small speed response)"
    )
    gain = point_row("bode", point(0.05))  # -26 dB against -25 dB
    assert gain["flag"] == "differs from linear prediction: gain below -20 dB"
    assert point_row("bode", point(1.0 / 17.78))["flag"] == ""


def test_sweep_preparation_shows_progress(monkeypatch, terminal):
    import pmsmlab.analysis.sweep as sw

    term = terminal()

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sw, "run_simulation_points", stop)
    settings = sw.SweepSettings(kind="stiffness", frequencies=(10.0, 20.0), settle_max=0.2)
    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(settings, ["pi-1"], executor="serial")
    assert "stiffness: " in term.getvalue()
