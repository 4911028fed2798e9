"""``pmsmlab envelope``: its CSVs' columns and numbers against independent derivations (the
envelope by brute force over the current disc; the dynamometer's two estimates of the steady
torque), the executor and cache path, a small real run with its figures and
report, and the default speeds and base speed."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pmsmlab.analysis.envelope import torque_envelope
from pmsmlab.analysis.envelope_study import (
    EnvelopeSettings,
    base_speed,
    checked_subset,
    default_speeds,
    envelope_budget,
    run_envelope,
)
from pmsmlab.params import InverterParams
from pmsmlab.params.library import load_motor

ROOT = Path(__file__).resolve().parents[2]
MOTOR = "motulator-ipmsm-2kw"


def _rows(path: Path) -> list[dict]:
    with path.open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


def brute_force_torque(motor, U_max: float, w_m: float, n: int = 801) -> float:
    """The largest torque over a polar grid of the current disc with |v| <= U_max (R
    included), refined once around the best cell."""
    psi, w_r = motor.lambda_m, motor.n_p * w_m

    def best(r_lo, r_hi, g_lo, g_hi):
        r, g = np.meshgrid(np.linspace(r_lo, r_hi, n), np.linspace(g_lo, g_hi, n))
        i_d, i_q = r * np.cos(g), r * np.sin(g)
        v_d = motor.R * i_d - w_r * motor.L_q * i_q
        v_q = motor.R * i_q + w_r * (motor.L_d * i_d + psi)
        T = 1.5 * motor.n_p * i_q * (psi + (motor.L_d - motor.L_q) * i_d)
        T = np.where(np.hypot(v_d, v_q) <= U_max, T, -np.inf)
        k = np.unravel_index(np.argmax(T), T.shape)
        return T[k], r[k], g[k]

    T, r, g = best(0.0, motor.I_max, 0.0, math.pi)
    dr, dg = motor.I_max / (n - 1), math.pi / (n - 1)
    T2, _, _ = best(max(r - dr, 0.0), min(r + dr, motor.I_max), g - dg, g + dg)
    return float(max(T, T2))


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """A small real run through the command line: two controllers, three speeds, two
    dynamics points, one checked, the report."""
    out = tmp_path_factory.mktemp("env") / "out"
    cmd = [
        sys.executable,
        "-m",
        "pmsmlab.cli.main",
        "envelope",
        "--motor",
        MOTOR,
        "--k-u",
        "0.9",
        "--controllers",
        "pi-1,mpc-1c",
        "--speeds",
        "0,100,200",
        "--per-unit",
        "0.5,1.5",
        "--t-end",
        "0.6",
        "--check-points",
        "1",
        "--serial",
        "--quiet",
        "--report",
        "--out",
        str(out),
    ]
    env = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=1500, env=env)
    assert p.returncode == 0, p.stderr
    return out, p.stdout


@pytest.mark.slow
def test_envelope_csv_against_brute_force(small_run):
    out, _ = small_run
    rows = _rows(out / "envelope.csv")
    assert list(rows[0]) == [
        "speed_rad_s",
        "torque_max_nm",
        "region",
        "i_d_A",
        "i_q_A",
        "v_d_V",
        "v_q_V",
    ]
    motor = load_motor(MOTOR)
    U_max = InverterParams(k_u=0.9).U_max
    assert [float(r["speed_rad_s"]) for r in rows] == [0.0, 100.0, 200.0]
    for r in rows:
        T = brute_force_torque(motor, U_max, float(r["speed_rad_s"]))
        assert float(r["torque_max_nm"]) == pytest.approx(T, rel=1e-3)
        i_d, i_q = float(r["i_d_A"]), float(r["i_q_A"])
        assert math.hypot(i_d, i_q) <= motor.I_max * (1 + 1e-9)
    # 200 rad/s is above the corner (128.5 rad/s at k_u 0.9): field weakening
    assert [r["region"] for r in rows] == ["MTPA", "MTPA", "FW"]
    meta = json.loads((out / "envelope.json").read_text(encoding="utf-8"))
    env = torque_envelope(motor, InverterParams(k_u=0.9), [0.0])
    assert meta["corner_speed_rad_s"] == pytest.approx(env.corner_speed_rad_s, rel=1e-12)
    assert meta["max_speed_rad_s"] == pytest.approx(env.max_speed_rad_s, rel=1e-12)


@pytest.mark.slow
def test_measured_csv_columns_and_its_two_torque_estimates(small_run):
    out, _ = small_run
    rows = _rows(out / "envelope_measured.csv")
    assert list(rows[0])[:5] == [
        "controller",
        "speed_rad_s",
        "torque_nm",
        "fraction",
        "peak_current_A",
    ]
    assert [r["controller"] for r in rows] == ["PI-1"] * 3 + ["MPC-1c"] * 3
    env = {float(r["speed_rad_s"]): float(r["torque_max_nm"]) for r in _rows(out / "envelope.csv")}
    for r in rows:
        T, w = float(r["torque_nm"]), float(r["speed_rad_s"])
        assert float(r["torque_max_nm"]) == env[w]
        assert float(r["fraction"]) == pytest.approx(T / env[w], rel=1e-8)
        # the absorbed power over the speed and the mean torque of the sampled currents:
        # two estimates of the same steady torque (they differ by the switching ripple's
        # correlation with the sampling)
        assert T == pytest.approx(float(r["sampled_torque_nm"]), rel=0.03, abs=0.05)
        assert float(r["peak_current_A"]) > 0.0


@pytest.mark.slow
def test_dynamics_csv_and_claims(small_run):
    out, stdout = small_run
    rows = _rows(out / "envelope_dynamics.csv")
    for key in ("bandwidth_hz", "resonance_peak_db", "stiffness_2hz_db", "stiffness_20hz_db"):
        assert key in rows[0]
    motor = load_motor(MOTOR)
    w_c = torque_envelope(motor, InverterParams(k_u=0.9), [0.0]).corner_speed_rad_s
    assert [float(r["speed_rad_s"]) for r in rows] == pytest.approx([0.5 * w_c, 1.5 * w_c] * 2)
    T = torque_envelope(motor, InverterParams(k_u=0.9), [0.5 * w_c]).torque_max_nm[0]
    assert float(rows[0]["load_nm"]) == pytest.approx(0.5 * T, rel=1e-8)
    # stiffness in dB is 20 log10 of the N m s/rad column
    assert any(math.isfinite(float(r["stiffness_2hz_db"] or "nan")) for r in rows)
    for r in rows:
        k = float(r["stiffness_2hz_nm_per_rad_s"] or "nan")
        if math.isfinite(k):
            assert float(r["stiffness_2hz_db"]) == pytest.approx(20 * math.log10(k), rel=1e-8)
    checked = [r for r in rows if r["checked"] == "true"]
    assert len(checked) == 1 and checked[0]["status"] == "ok"
    assert math.isfinite(float(checked[0]["check_max_dev_db"]))
    # where no limiter acts the sweeps measure the linear loop
    free = float(checked[0]["check_linear_max_dev_db"] or "nan")
    assert math.isfinite(free) and free < 0.3, checked[0]["check_note"]
    meta = json.loads((out / "envelope.json").read_text(encoding="utf-8"))
    assert {c["id"] for c in meta["claims"]} >= {"F1", "I1", "D1", "L1"}
    assert "claims:" in stdout and (out / "report.html").is_file()


@pytest.mark.slow
def test_figures_are_wide_enough(small_run):
    out, _ = small_run
    from PIL import Image

    for stem in ("envelope_torque", "envelope_dynamics"):
        with Image.open(out / f"{stem}.png") as im:
            assert im.size[0] >= 1400


def test_process_executor_and_cache_give_the_serial_rows(tmp_path):
    motor = load_motor(MOTOR)
    inv = InverterParams(k_u=0.9)
    s = EnvelopeSettings(
        controllers=("pi-1",), speeds=(50.0, 150.0), per_unit=(0.5,), t_end=0.6, check_points=0
    )
    serial = run_envelope(s, motor, inv, executor="serial", progress=False)
    cache = tmp_path / "cache"
    procs = run_envelope(
        s, motor, inv, executor="process", workers=2, cache_dir=cache, progress=False
    )
    assert procs.measured == serial.measured
    assert json.dumps(procs.dynamics) == json.dumps(serial.dynamics)
    assert len(list(cache.rglob("*.json"))) == 3
    again = run_envelope(s, motor, inv, executor="serial", cache_dir=cache, progress=False)
    assert again.measured == serial.measured


def test_default_speeds_and_base_speed():
    inv = InverterParams()
    ipm = load_motor(MOTOR)
    env = torque_envelope(ipm, inv, [0.0])
    w = default_speeds(env, ipm)
    assert len(w) == 12 and w[0] == 0.0
    assert w[-1] == pytest.approx(0.95 * env.max_speed_rad_s)
    assert base_speed(env, ipm) == env.corner_speed_rad_s
    paper = load_motor("paper")  # R I_max = 310 V > U_max: the corner is at standstill
    env_p = torque_envelope(paper, inv, [0.0])
    assert env_p.corner_speed_rad_s == 0.0
    assert base_speed(env_p, paper) == pytest.approx(inv.U_max / paper.k_e)


def test_checked_subset_is_seeded_among_stable_ok_rows():
    rows = [
        {"status": "ok", "spectral_radius": 0.9},
        {"status": "limited: voltage acts in steady state", "spectral_radius": 0.9},
        {"status": "ok", "spectral_radius": 1.0},
        {"status": "ok", "spectral_radius": 0.5},
        {"status": "ok", "spectral_radius": 0.7},
    ]
    a = checked_subset(rows, 2, seed=3)
    assert a == checked_subset(rows, 2, seed=3) and len(a) == 2
    assert set(a) <= {0, 3, 4}
    assert checked_subset(rows, 10, seed=3) == [0, 3, 4]


def test_budget_counts_points_and_refuses_past_the_limit(monkeypatch):
    from pmsmlab.errors import ParameterError

    s = EnvelopeSettings(check_points=2)
    b = envelope_budget(s, InverterParams(), 12, "serial")
    assert b.points == 3 * (12 + 4) + 2 and b.workers == 1
    monkeypatch.setenv("PMSMLAB_MEMORY_LIMIT", "1000")
    with pytest.raises(ParameterError, match="--speeds"):
        b.check()


@pytest.mark.slow
def test_serial_process_and_dask_write_the_same_csvs(tmp_path):
    from pmsmlab.cli.main import main

    args = [
        "envelope",
        "--motor",
        MOTOR,
        "--controllers",
        "pi-1,mpc-1",
        "--speeds",
        "20,150",
        "--per-unit",
        "0.5",
        "--t-end",
        "0.6",
        "--check-points",
        "1",
        "--modulation",
        "average",
        "--no-cache",
        "--quiet",
    ]
    out = {}
    for name, extra in (
        ("serial", ["--serial"]),
        ("process", ["--workers", "2"]),
        ("local", ["--dask", "local", "--workers", "2"]),
    ):
        d = tmp_path / name
        assert main([*args, *extra, "--out", str(d)]) == 0
        out[name] = tuple(
            (d / f).read_bytes()
            for f in ("envelope.csv", "envelope_measured.csv", "envelope_dynamics.csv")
        )
    assert out["serial"] == out["process"] == out["local"]
