"""The switching-frequency study: designs, figures, ripple, claims, CLI."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pmsmlab.analysis import switching as sw
from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.ripple import current_ripple, window_periods
from pmsmlab.cli.main import main
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.svm import switching_intervals
from pmsmlab.plant.transforms import inverse_clarke, inverse_park
from pmsmlab.report import switching_claims as claims
from pmsmlab.report.study import FAILS, HOLDS, NOT_COMPARABLE

DATA = Path(__file__).parents[1] / "data" / "baseline_predictions_1khz.csv"
FSW = (500.0, 1000.0, 2000.0, 4000.0, 8000.0, 16000.0)


@pytest.fixture(scope="module")
def study():
    s = sw.StudySettings(f_sw=FSW, controllers=("pi-1", "mpc-1"))
    return sw.run_study(s, executor="serial", progress=False)


def _row(study, f, name, tuning):
    (r,) = [
        r
        for r in study.rows
        if r["f_sw_hz"] == f and r["controller"] == name and r["tuning"] == tuning
    ]
    return r


def _baseline(kind, controller):
    with DATA.open() as fh:
        rows = [
            r
            for r in csv.DictReader(line for line in fh if not line.startswith("#"))
            if r["kind"] == kind and r["controller"] == controller
        ]
    return (
        np.array([float(r["frequency_hz"]) for r in rows]),
        np.array([float(r["predicted_db"]) for r in rows]),
    )


# ------------------------------------------------------------------ designs
def test_mpc_same_horizon_time_at_2khz_has_N_16():
    o = sw.design_options("mpc-1", "redesigned", 2000.0)
    assert (o["N"], o["M"]) == (16, 4)
    assert sw.design_options("mpc-1", "held", 2000.0) == {"N": 8, "M": 2}
    row = sw.design_columns("mpc-1", o, 2000.0, MotorParams())
    assert row["horizon_s"] == pytest.approx(8e-3)


def test_pi_redesign_scales_with_the_rate():
    o = sw.design_options("pi-1", "redesigned", 4000.0)
    assert o == pytest.approx({"w_ci": 2512.0, "w_cw": 251.2, "w_z_factor": 24000.0})
    assert sw.design_options("pi-2", "held", 4000.0) == {
        "w_ci": 628.0,
        "w_cw": 62.8,
        "w_z_factor": 300.0,
    }


def test_held_pi_above_nyquist_is_flagged_not_a_crash():
    m = {k: getattr(MotorParams(), k) for k in ("R", "L", "L_m", "J", "B_m", "P", "k_e", "T_L_nom")}
    point = {
        "f_sw": 100.0,
        "controller": "pi-1",
        "tuning": "held",
        "motor": m,
        "V_dc": 540.0,
        "t_end": 1.0,
        "w_m": 10.0,
        "T_L": 20.0,
        "fundamentals": 4,
        "integrator": "exact",
    }
    row = sw.study_point(point)
    assert row["status"].startswith("invalid: w_ci = 628 rad/s is at or above the Nyquist")
    assert math.isnan(row["bandwidth_hz"]) and math.isnan(row["ripple_rms_a"])
    assert sw.nyquist_violation("pi-1", "redesigned", 100.0) == ""
    assert sw.nyquist_violation("pi-1", "held", 200.0) == ""  # 628 < 628.3


@pytest.mark.slow
def test_unstable_design_is_a_row(study):
    r = _row(study, 16000.0, "MPC-1", "held")
    assert r["status"].startswith("unstable: spectral radius") and r["spectral_radius"] >= 1
    assert _row(study, 16000.0, "MPC-1", "redesigned")["status"] == "ok"


# ------------------------------------------------------------------ against the sweeps
@pytest.mark.parametrize("name", ["PI-1", "PI-2", "MPC-1"])
def test_1khz_paper_gains_equal_the_bode_and_stiffness_predictions(name):
    r = sw.study_point(_point(1000.0, name.lower(), "held"))
    # stiffness: the 2 Hz point is on the sweep grid; 20 Hz between two of its points
    f, k_db = _baseline("stiffness", name)
    assert r["stiffness_2hz_db"] == pytest.approx(k_db[f == 2.0][0], abs=1e-6)
    ctrl = make_controller(name.lower(), MotorParams(), InverterParams())
    cl = linear_closed_loop(ctrl, MotorParams(), InverterParams(), 10.0, 20.0)
    pred = [20 * math.log10(1 / abs(cl.speed_per_load(x))) for x in f]
    np.testing.assert_allclose(pred, k_db, atol=1e-6)
    i = np.searchsorted(f, 20.0)
    assert min(k_db[i - 1 : i + 1]) - 1e-9 <= r["stiffness_20hz_db"] <= max(k_db[i - 1 : i + 1])
    # bandwidth: the study's root against the -3 dB crossing of the printed gains
    # interpolated in log f (the 30-point grid is 17 % wide per step: 1 % agreement)
    fb, g_db = _baseline("bode", name)
    j = int(np.argmax(g_db < -3.0))
    a = (-3.0 - g_db[j - 1]) / (g_db[j] - g_db[j - 1])
    f_bw = math.exp(math.log(fb[j - 1]) + a * math.log(fb[j] / fb[j - 1]))
    assert r["bandwidth_hz"] == pytest.approx(f_bw, rel=0.01)
    clb = linear_closed_loop(ctrl, MotorParams(), InverterParams(), 5.0, 20.0)
    assert 20 * math.log10(abs(clb.speed_per_reference(r["bandwidth_hz"]))) == pytest.approx(
        -3.0, abs=1e-8
    )


def _point(f_sw, controller, tuning):
    m = {k: getattr(MotorParams(), k) for k in ("R", "L", "L_m", "J", "B_m", "P", "k_e", "T_L_nom")}
    return {
        "f_sw": f_sw,
        "controller": controller,
        "tuning": tuning,
        "motor": m,
        "V_dc": 540.0,
        "t_end": 1.0,
        "w_m": 10.0,
        "T_L": 20.0,
        "fundamentals": 4,
        "integrator": "exact",
    }


@pytest.mark.parametrize(
    "f_sw, controller, tuning",
    [(4000.0, "pi-1", "redesigned"), (2000.0, "mpc-1", "redesigned"), (8000.0, "pi-2", "held")],
)
def test_stiffness_and_bandwidth_spot_checked_by_simulated_sweeps(f_sw, controller, tuning):
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep
    from pmsmlab.report.sweeps import rows

    row = sw.study_point(_point(f_sw, controller, tuning))
    assert row["status"] == "ok"
    args = (
        [controller],
        MotorParams(),
        InverterParams(f_sw=f_sw),
        sw.design_options(controller, tuning, f_sw),
    )
    res = run_sweep(
        SweepSettings(kind="stiffness", frequencies=(2.0, 20.0)),
        *args,
        executor="serial",
        progress=False,
    )
    meas = {r["frequency_hz"]: r["stiffness_db"] for r in rows(res)}
    assert meas[2.0] == pytest.approx(row["stiffness_2hz_db"], abs=0.5)
    assert meas[20.0] == pytest.approx(row["stiffness_20hz_db"], abs=0.5)
    # a simulated Bode point at the study's bandwidth measures -3 dB
    res = run_sweep(
        SweepSettings(kind="bode", frequencies=(row["bandwidth_hz"],)),
        *args,
        executor="serial",
        progress=False,
    )
    (b,) = rows(res)
    assert b["gain_db"] == pytest.approx(-3.0, abs=0.5) and not b["limiter_active"]


# ------------------------------------------------------------------ ripple
@pytest.mark.slow
def test_ripple_falls_as_one_over_f_sw(study):
    for name in ("PI-1", "MPC-1"):
        e = claims.ripple_exponent(study.rows, name, "redesigned")
        assert -1.1 <= e <= -0.9, (name, e)
    r = [_row(study, f, "PI-1", "redesigned")["ripple_rms_a"] for f in FSW]
    assert r[0] > 0.3 and r[-1] < 0.02  # 0.39 A at 500 Hz, 0.012 A at 16 kHz
    assert all(a > b for a, b in zip(r[:-1], r[1:], strict=True))


def _steady_run(f_sw):
    m, inv, sim = MotorParams(), InverterParams(f_sw=f_sw), SimulationParams()
    sc = Scenario(
        name="steady", t_end=0.5, speed_ref=SpeedReference(w_0=10.0), load=LoadTorque.constant(20.0)
    )
    return simulate(make_controller("mpc-1", m, inv), sc, m, inv, sim), m, inv, sim


def _ripple_by_solve_ivp(res, m, inv, n_periods, points=41):
    """Independent: each switching interval integrated by solve_ivp (DOP853), Simpson's
    rule on a dense grid, the fundamental fitted by least squares."""
    from scipy.integrate import simpson, solve_ivp

    T_s, n_p = inv.T_s, m.n_p

    def rhs(t, x, v_al, v_be):
        i_d, i_q, w, th = x
        s, c = math.sin(th), math.cos(th)
        v_d, v_q = v_al * s - v_be * c, v_al * c + v_be * s
        w_r = n_p * w
        return [
            (v_d - m.R * i_d + w_r * m.L_e * i_q) / m.L_e,
            (v_q - m.R * i_q - w_r * m.L_e * i_d - m.k_e * w) / m.L_e,
            (1.5 * m.k_e * i_q - m.B_m * w - 20.0) / m.J,
            w_r,
        ]

    k1 = res.t.size - 1
    acc = np.zeros((3, 6))
    abs_int, T_w = 0.0, 0.0
    dt, v_ab = np.empty(7), np.empty((7, 2))
    for k in range(k1 - n_periods, k1):
        x = [res.i_d[k], res.i_q[k], res.w_m[k], res.theta_e[k]]
        th_mod = x[3] + 0.5 * n_p * x[2] * T_s
        switching_intervals(*inverse_park(res.v_d[k], res.v_q[k], th_mod), inv.V_dc, T_s, dt, v_ab)
        for i in range(7):
            if dt[i] <= 0:
                continue
            tt = np.linspace(0.0, dt[i], points)
            sol = solve_ivp(
                rhs,
                (0.0, dt[i]),
                x,
                method="DOP853",
                t_eval=tt,
                rtol=1e-12,
                atol=1e-12,
                args=tuple(v_ab[i]),
            )
            x = list(sol.y[:, -1])
            i_abc = np.array(
                [
                    inverse_clarke(*inverse_park(a, b, th))
                    for a, b, th in zip(sol.y[0], sol.y[1], sol.y[3], strict=True)
                ]
            )
            for ph in range(3):
                cph = np.cos(sol.y[3] - 2 * np.pi * ph / 3)
                sph = np.sin(sol.y[3] - 2 * np.pi * ph / 3)
                cur = i_abc[:, ph]
                for j, f in enumerate(
                    (cur * cur, cur * cph, cur * sph, cph * cph, sph * sph, sph * cph)
                ):
                    acc[ph, j] += simpson(f, x=tt)
            abs_int += simpson(np.abs(i_abc).sum(axis=1), x=tt)
        T_w += T_s
    rip = 0.0
    for ph in range(3):
        s = acc[ph]
        G = np.array([[s[3], s[5]], [s[5], s[4]]])
        c = np.array([s[1], s[2]])
        rip += s[0] - c @ np.linalg.solve(G, c)
    return math.sqrt(rip / (3 * T_w)), abs_int / T_w


@pytest.mark.parametrize("f_sw", [500.0, 2000.0])
def test_ripple_against_an_independent_integration(f_sw):
    res, m, inv, sim = _steady_run(f_sw)
    n = window_periods(inv.T_s, 10.0, m.n_p, 1)
    rp = current_ripple(res, m, inv, sim, n)
    assert rp.max_mismatch_A < 1e-7  # the replay lands on the engine's next samples
    ripple, mean_abs = _ripple_by_solve_ivp(res, m, inv, n)
    assert rp.ripple_rms_A == pytest.approx(ripple, rel=1e-6)
    assert rp.mean_abs_A == pytest.approx(mean_abs, rel=1e-4)


def test_ripple_refuses_a_window_longer_than_the_run():
    res, m, inv, sim = _steady_run(1000.0)
    with pytest.raises(ParameterError, match="ripple.n_periods"):
        current_ripple(res, m, inv, sim, res.t.size)


# ------------------------------------------------------------------ budget, loss
@pytest.mark.slow
def test_budget_and_loss_proxy(study):
    r = _row(study, 16000.0, "MPC-1", "redesigned")
    assert r["N"] == 128 and r["step_median_us"] > 0
    assert r["budget_fraction"] == pytest.approx(r["step_median_us"] * 1e-6 * 16000.0)
    for f in FSW:
        q = _row(study, f, "PI-1", "redesigned")
        assert q["loss_proxy_w_per_s"] == pytest.approx(f * 540.0 * q["mean_abs_a"])
        assert q["loss_relative_1khz"] == pytest.approx(f / 1000.0, rel=0.02)


# ------------------------------------------------------------------ claims
def _rows(pi_bw, pi_k, f=(1000.0, 2000.0, 4000.0)):
    out = [
        {
            "f_sw_hz": 1000.0,
            "controller": "MPC-1",
            "tuning": "held",
            "status": "ok",
            "bandwidth_hz": 40.0,
            "resonance_peak_db": 0.5,
            "resonance_hz": 5.0,
            "stiffness_2hz_db": 60.0,
            "ripple_rms_a": 0.2,
        }
    ]
    for fi, b, k in zip(f, pi_bw, pi_k, strict=True):
        out.append(
            {
                "f_sw_hz": fi,
                "controller": "PI-1",
                "tuning": "redesigned",
                "status": "ok",
                "bandwidth_hz": b,
                "resonance_peak_db": 2.0,
                "resonance_hz": b / 3,
                "stiffness_2hz_db": k,
                "ripple_rms_a": 0.2 * 1000 / fi,
            }
        )
    return out


def test_claim_pi_matches_mpc():
    v = claims.check_pi_matches_mpc(_rows((20, 45, 90), (40, 58, 70)), "PI-1", "redesigned")
    assert v.verdict == HOLDS and v.values["f_sw_match_hz"] == 4000.0
    # bandwidth crosses 40 between 1 and 2 kHz at 45: log-interpolated
    assert 1000 < v.values["bandwidth_crossing_f_sw_hz"] < 2000
    v = claims.check_pi_matches_mpc(_rows((20, 45, 90), (40, 50, 59.9)), "PI-1", "redesigned")
    assert v.verdict == FAILS and math.isnan(v.values["f_sw_match_hz"])
    no_mpc = [r for r in _rows((20, 45, 90), (40, 58, 70)) if r["controller"] != "MPC-1"]
    assert claims.check_pi_matches_mpc(no_mpc, "PI-1", "redesigned").verdict == NOT_COMPARABLE
    assert (
        claims.check_ripple_scaling(_rows((1, 1, 1), (1, 1, 1)), "PI-1", "redesigned").verdict
        == HOLDS
    )


@pytest.mark.slow
def test_study_answer_from_the_data(study):
    by = {c.claim.statement.split(" matches")[0]: c for c in claims.switching_claims(study.rows)}
    assert by["PI-1 (redesigned)"].verdict.verdict == HOLDS
    assert by["PI-1 (redesigned)"].verdict.values["f_sw_match_hz"] == 8000.0
    assert by["PI-1 (held)"].verdict.verdict == FAILS
    # (the step times are this machine's: only their presence is checked here, the
    # criterion on synthetic rows in test_claim_budget)
    results = claims.switching_claims(study.rows)
    budget = [c for c in results if "fits in the period" in c.claim.statement]
    assert len(budget) == 4 and all(c.verdict.verdict in (HOLDS, FAILS) for c in budget)


def test_claim_budget():
    rows = [
        {
            "f_sw_hz": f,
            "controller": "MPC-1",
            "tuning": "redesigned",
            "status": "ok",
            "budget_fraction": b,
            "step_median_us": b * 1e6 / f,
        }
        for f, b in ((1000.0, 0.002), (8000.0, 0.2), (16000.0, 2.7))
    ]
    v = claims.check_budget(rows, "MPC-1", "redesigned")
    assert v.verdict == FAILS and v.reason == "over the period at 16000 Hz"
    assert claims.check_budget(rows[:2], "MPC-1", "redesigned").verdict == HOLDS
    assert claims.check_budget([], "MPC-1", "redesigned").verdict == NOT_COMPARABLE


# ------------------------------------------------------------------ command line
@pytest.mark.parametrize(
    "args, option",
    [
        (["--fsw", "333.3"], "--fsw"),  # period does not divide the 1 s run
        (["--fsw", "100", "--tunings", "held"], "--fsw"),  # held PI above Nyquist
        (["--fsw", "0"], "--fsw"),
        (["--fsw", "-1000"], "--fsw"),
        (["--fsw", ","], "--fsw"),
        (["--controllers", ","], "--controllers"),
        (["--tunings", "fast"], "--tunings"),
        (["--t-end", "0.2"], "--t-end"),  # not twice the 0.105 s ripple window
        (["--t-end", "-1"], "--t-end"),
    ],
)
def test_bad_input_one_line_exit_2_before_any_work(tmp_path, capsys, args, option):
    out = tmp_path / "o"
    assert main(["study", "switching-frequency", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"pmsmlab: error: {option}:")
    assert not out.exists()


@pytest.mark.slow
def test_command_writes_csv_json_figures_and_report(study, tmp_path, capsys):
    """The command writes the study's table (the numbers the Python API gives, compared here
    row by row with the module's ``study``; the tests above check those numbers against the
    linear predictions, simulated sweeps and an independent ripple integration), its
    claims, figures and the report."""
    out = tmp_path / "sw"
    assert (
        main(
            [
                "study",
                "switching-frequency",
                "--fsw",
                "1000,4000",
                "--controllers",
                "pi-1,mpc-1",
                "--out",
                str(out),
                "--report",
                "--quiet",
            ]
        )
        == 0
    )
    with (out / "switching.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 2 * 2 * 2
    for r in table:
        api = _row(study, float(r["f_sw_hz"]), r["controller"], r["tuning"])
        for key in ("bandwidth_hz", "ripple_rms_a", "stiffness_2hz_db"):
            if math.isnan(api[key]):
                assert r[key] in ("", "nan"), (key, r)
            else:
                assert float(r[key]) == pytest.approx(api[key], rel=1e-6), (key, r)
    meta = json.loads((out / "switching.json").read_text())
    assert {c["id"] for c in meta["claims"]} >= {"S1", "S2"}
    for key in ("bandwidth_hz", "ripple_rms_a", "budget_fraction"):
        assert (out / f"switching_{key}.png").stat().st_size > 0
        assert (out / f"switching_{key}.svg").exists()
    html = (out / "report.html").read_text()
    assert "Switching-frequency study" in html and "PI-1 (redesigned)" in html
    assert (out / "report.md").exists()


@pytest.mark.slow
def test_held_pi_above_nyquist_recorded_when_both_tunings_asked(tmp_path, capsys):
    out = tmp_path / "sw100"
    assert (
        main(
            [
                "study",
                "switching-frequency",
                "--fsw",
                "100",
                "--controllers",
                "pi-1",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    with (out / "switching.csv").open() as fh:
        rows = {r["tuning"]: r for r in csv.DictReader(fh)}
    assert rows["held"]["status"].startswith("invalid: w_ci = 628 rad/s is at or above")
    # the scaled IMC rule fails at 100 Hz too: T_s = 10 ms is four electrical time
    # constants, the discrete current loop no longer cancels the plant's pole
    assert rows["redesigned"]["status"].startswith("unstable: spectral radius")
    assert float(rows["redesigned"]["w_ci_rad_s"]) == pytest.approx(62.8)
    assert (out / "switching_bandwidth_hz.png").exists()
    assert "100 Hz PI-1   held       invalid: w_ci" in capsys.readouterr().out


def test_process_pool_gives_the_same_rows_but_the_timings():
    s = sw.StudySettings(f_sw=(1000.0, 2000.0), controllers=("pi-1",), tunings=("held",))
    a = sw.run_study(s, executor="serial", progress=False).rows
    b = sw.run_study(s, executor="process", workers=2, progress=False).rows
    timed = {"step_median_us", "budget_fraction"}

    def text(rows):  # JSON text: NaN equals NaN there
        return json.dumps([{k: v for k, v in r.items() if k not in timed} for r in rows])

    assert text(a) == text(b)


@pytest.mark.slow
def test_python_loop_flag_gives_the_same_rows_but_the_timings(tmp_path, monkeypatch):
    """``--python-loop`` reaches the study (the option every simulating command takes):
    the same table as the compiled loop, apart from the measured step timings."""
    from pmsmlab.engine.loop import ENGINE_ENV

    monkeypatch.setenv(ENGINE_ENV, "")  # restored after the test
    timed = {"step_median_us", "budget_fraction"}
    tables = []
    for flag in ([], ["--python-loop"]):
        out = tmp_path / ("py" if flag else "c")
        args = ["study", "switching-frequency", "--fsw", "2000", "--controllers", "mpc-1"]
        assert main([*args, "--tunings", "held", "--out", str(out), "--quiet", *flag]) == 0
        with (out / "switching.csv").open() as fh:
            tables.append(
                [{k: v for k, v in r.items() if k not in timed} for r in csv.DictReader(fh)]
            )
    assert tables[0] and tables[0] == tables[1]


# ------------------------------------------------------------------ bandwidth with its peak
@pytest.mark.slow
def test_4khz_mpc_held_row_shows_its_resonance_and_the_bench_check(study):
    """The small-signal bandwidth of MPC-1 with the paper's gains at 4 kHz (122.5 Hz) sits
    above a resonance near 86 Hz; at the bench's ±1 rad/s the voltage limiter acts around
    it and the measured −3 dB point is lower."""
    r = _row(study, 4000.0, "MPC-1", "held")
    assert r["bandwidth_hz"] == pytest.approx(122.546, rel=1e-4)
    assert r["resonance_peak_db"] > 10.0 and 80.0 < r["resonance_hz"] < 95.0
    assert "voltage" in r["bench_limiters"]
    assert r["bench_limiter_from_hz"] < r["resonance_hz"] < r["bench_limiter_to_hz"]
    assert 85.0 < r["bench_bandwidth_hz"] < 100.0
    from pmsmlab.report.switching import switching_report

    study_report, _ = switching_report(study, "pmsmlab study switching-frequency")
    table = next(s for s in study_report.sections if s.id == "table").blocks[1]
    cell = next(
        c for c in table.rows if c[0] == ("4000",) and c[1] == ("MPC-1",) and c[2] == ("held",)
    )
    assert cell[3][0].startswith("122.5 Hz (peak +") and "dB at" in cell[3][0]
    assert "voltage limiter acts at" in cell[4][0]


@pytest.mark.slow
def test_bench_check_agrees_with_the_small_signal_bandwidth_where_no_limiter_acts(study):
    for r in study.rows:
        if r["status"] == "ok" and not r["bench_limiters"]:
            assert r["bench_bandwidth_hz"] == pytest.approx(r["bandwidth_hz"], rel=0.02), r


def _resonant_bandwidths_named(text: str, rows) -> None:
    """Every place ``text`` prints the bandwidth of a resonant curve names its peak."""
    for r in rows:
        if r["status"] == "ok" and r["resonance_peak_db"] > 3.0:
            shown = f"{r['bandwidth_hz']:.1f} Hz"
            at = [i for i in range(len(text)) if text.startswith(shown, i)]
            assert at, shown
            for i in at:
                assert text[i + len(shown) :].startswith(" (peak +"), text[i - 80 : i + 40]


@pytest.mark.slow
def test_no_bandwidth_of_a_resonant_curve_without_its_peak(study, tmp_path, capsys):
    from pmsmlab.report.builder import build_document
    from pmsmlab.report.render import render_markdown
    from pmsmlab.report.switching import switching_report, terminal_summary

    report, results = switching_report(study, "cmd")
    assert any(r["resonance_peak_db"] > 3.0 for r in study.rows)  # the guard has work
    _resonant_bandwidths_named(render_markdown(build_document(report)), study.rows)
    _resonant_bandwidths_named(terminal_summary(study, results, tmp_path), study.rows)


def test_the_guard_catches_a_bandwidth_printed_without_its_peak():
    row = {"status": "ok", "bandwidth_hz": 122.5, "resonance_peak_db": 11.8}
    with pytest.raises(AssertionError):
        _resonant_bandwidths_named("MPC-1: 122.5 Hz bandwidth", [row])
    _resonant_bandwidths_named("MPC-1: 122.5 Hz (peak +11.8 dB at 86 Hz)", [row])


def test_estimate_refuses_a_study_past_the_memory_limit(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PMSMLAB_MEMORY_LIMIT", "50M")
    out = tmp_path / "o"
    args = ["study", "switching-frequency", "--fsw", "16000", "--t-end", "100", "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pmsmlab: error: --t-end: the switching-frequency study (")
    assert "needs about" in err and "above the limit of 50 MiB" in err and err.count("\n") == 0
    assert not out.exists()
