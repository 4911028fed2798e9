"""pmsmlab robustness: drawn plants, per-draw figures, executors, physics, bad input."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest

from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.metrics import tracking_metrics
from pmsmlab.analysis.robustness import (
    RobustnessSettings,
    bands,
    robustness_point,
    run_robustness,
    stable_fractions,
)
from pmsmlab.analysis.robustness_draws import (
    PARAMETERS,
    DrawSettings,
    check_subset,
    delayed_inverter,
    draw_factors,
    grid_levels,
    perturbed_motor,
)
from pmsmlab.analysis.robustness_points import linear_figures, plant_models, sim_settles
from pmsmlab.cli.main import main
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario_refs import resolve_scenario
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, PmsmlabWarning
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.report.robustness import robustness_claims

OPS = {"stiffness": [10.0, 20.0], "bode": [5.0, 20.0]}
FREQS = [2.0, 10.0, 50.0]


def _point(
    factors, controllers=("pi-1", "mpc-1"), delays=(0,), modulation="switched", integrator="exact"
):
    return {
        "motor": dataclasses.asdict(MotorParams()),
        "inverter": dataclasses.asdict(InverterParams()),
        "factors": dict(factors),
        "delays": list(delays),
        "controllers": list(controllers),
        "options": {},
        "modulation": modulation,
        "integrator": integrator,
        "scenario": "tracking",
        "frequencies": FREQS,
        "ops": OPS,
    }


def _linear(name, factors, delay, freqs=(2.0,)):
    m = MotorParams()
    inv = delayed_inverter(InverterParams(), delay)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PmsmlabWarning)
        ctrl = make_controller(name, m, inv)
    plants = plant_models(perturbed_motor(m, factors), InverterParams(), OPS)
    return linear_figures(ctrl, plants, delay, list(freqs))


# -- draws -------------------------------------------------------------------------------


def test_hypercube_is_seeded_stratified_and_starts_with_the_nominal_plant():
    s = DrawSettings(draws=50, seed=3)
    a, b = draw_factors(s), draw_factors(s)
    assert a == b
    assert a[0] == {p: 1.0 for p in PARAMETERS}
    assert draw_factors(dataclasses.replace(s, seed=4))[1:] != a[1:]
    for p in PARAMETERS:
        lo, hi = s.ranges[p]
        v = np.array([f[p] for f in a[1:]])
        assert np.all((v >= lo) & (v <= hi))
        # Latin hypercube: exactly one draw in each of the 50 strata of every parameter
        strata = np.floor((v - lo) / (hi - lo) * 50).astype(int)
        assert sorted(strata) == list(range(50))


def test_grid_is_the_largest_full_grid_within_the_draws():
    assert grid_levels(1000, 4) == 5
    assert grid_levels(16, 4) == 2
    s = DrawSettings(draws=20, grid=True, ranges={"k_e": (1.0, 1.0)})
    f = draw_factors(s)
    assert len(f) == 1 + 2**3  # k_e fixed: 3 free parameters, 2 levels each
    assert {d["k_e"] for d in f} == {1.0}
    assert {d["J"] for d in f[1:]} == {0.5, 3.0}


def test_perturbed_motor_scales_each_parameter_and_the_dq_inductance():
    m = MotorParams()
    p = perturbed_motor(m, {"R": 1.3, "L": 0.8, "k_e": 1.1, "J": 2.0})
    assert p.R == pytest.approx(1.3 * m.R)
    assert p.L_e == pytest.approx(0.8 * m.L_e)
    assert p.k_e == pytest.approx(1.1 * m.k_e)
    assert p.J == pytest.approx(2.0 * m.J)
    assert (p.B_m, p.P) == (m.B_m, m.P)
    assert perturbed_motor(m, {p_: 1.0 for p_ in PARAMETERS}) == m
    with pytest.raises(ParameterError, match="B_m"):
        perturbed_motor(m, {"B_m": 2.0})


def test_check_subset_is_seeded_and_within_the_draws():
    a = check_subset(100, 20, 1)
    assert a == check_subset(100, 20, 1) and len(set(a)) == 20
    assert all(1 <= i <= 100 for i in a)
    assert check_subset(5, 20, 1) == [1, 2, 3, 4, 5]


# -- correctness -------------------------------------------------------------------------


def test_nominal_draw_equals_the_nominal_run():
    out = robustness_point(_point({p: 1.0 for p in PARAMETERS}))
    m, inv = MotorParams(), InverterParams()
    sc = resolve_scenario("tracking")
    for row, name in zip(out["rows"], ("pi-1", "mpc-1"), strict=True):
        sim = SimulationParams(integrator="exact")  # the study's default
        res = simulate(make_controller(name, m, inv), sc, m, inv, sim)
        ref = tracking_metrics(res, sc.events).as_dict()
        for k in (
            "rise_time_s",
            "overshoot_pct",
            "settling_time_s",
            "dip_1_rad_s",
            "recovery_2_s",
            "peak_i_q_A",
            "rms_i_d_A",
        ):
            assert row[k] == ref[k], k  # the same run, to the bit
        cl = linear_closed_loop(make_controller(name, m, inv), m, inv, 10.0, 20.0)
        cl_b = linear_closed_loop(make_controller(name, m, inv), m, inv, 5.0, 20.0)
        rho = max(np.max(np.abs(cl.poles())), np.max(np.abs(cl_b.poles())))
        assert row["rho"] == pytest.approx(rho, rel=1e-12)
        assert row["stiffness_db"][0] == pytest.approx(
            -20 * math.log10(abs(cl.speed_per_load(2.0))), rel=1e-12
        )


def test_linear_verdict_agrees_with_simulation_and_prediction_with_measurement():
    s = RobustnessSettings(
        controllers=("pi-1", "mpc-1", "mpc-1d"),
        draws=DrawSettings(draws=3, seed=2),
        frequencies=tuple(FREQS),
        check_draws=1,
        check_frequencies=(5.0, 20.0),
        modulation="average",
    )
    r = run_robustness(s, executor="serial", progress=False)
    stable = [row for row in r.rows if row["stable"]]
    unstable = [row for row in r.rows if not row["stable"]]
    assert stable and unstable  # both verdicts are exercised
    for row in stable:
        assert row["sim_settles"], row
    for row in unstable:  # diverges, trips, or ends in a limit cycle on a limiter
        assert not row["sim_settles"], row
        assert row["sim_status"] != "ok" or row["limiter_last_s"] > 2.7
    assert r.checks and {c["draw"] for c in r.checks} == set(r.meta["check_subset"])
    for c in r.checks:
        assert abs(c["delta_db"]) < 0.5 and abs(c["delta_deg"]) < 5.0, c
    claims = {c.claim.id: c.verdict.verdict for c in robustness_claims(r)}
    assert claims["R-agree"] == "holds" and claims["R-prediction"] == "holds"


def test_sim_settles_rejects_a_growing_error_and_a_limit_cycle():
    t = np.arange(3000) * 1e-3
    ref = np.full_like(t, 10.0)
    flags = np.zeros(t.size, dtype=int)
    assert sim_settles(t, ref + 0.001 * np.sin(t), ref, flags, "ok")
    grow = ref + 0.01 * np.exp(t) * np.sin(300 * t)
    assert not sim_settles(t, grow, ref, flags, "ok")
    cycle = flags.copy()
    cycle[-10:] = 1
    assert not sim_settles(t, ref, ref, cycle, "ok")
    assert not sim_settles(t, ref, ref, flags, "tripped")


def test_no_mismatch_collapses_the_bands_onto_the_nominal_curve():
    s = RobustnessSettings(
        controllers=("pi-1",),
        frequencies=tuple(FREQS),
        check_draws=0,
        draws=DrawSettings(draws=2, delays=(0,), ranges={p: (1.0, 1.0) for p in PARAMETERS}),
        modulation="average",
    )
    r = run_robustness(s, executor="serial", progress=False)
    for key in ("stiffness_db", "bode_gain_db", "bode_phase_deg"):
        g = bands(r.rows, key, FREQS)[("PI-1", 0)]
        assert g["n"] == 2
        for q in ("p5", "p50", "p95", "worst"):
            assert g[q] == g["nominal"], (key, q)
    # and a real range does not collapse
    s2 = dataclasses.replace(s, draws=DrawSettings(draws=2, delays=(0,)))
    g2 = bands(run_robustness(s2, executor="serial", progress=False).rows, "stiffness_db", FREQS)[
        ("PI-1", 0)
    ]
    assert g2["p95"][0] - g2["p5"][0] > 0.1


# -- physics -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["pi-1", "pi-2"])
def test_larger_plant_inertia_lowers_the_pi_bandwidth(name):
    bw = [_linear(name, {"J": j}, 0)["bandwidth_hz"] for j in (0.5, 1.0, 2.0, 3.0)]
    assert all(np.isfinite(bw))
    assert all(b > a for a, b in zip(bw[1:], bw[:-1], strict=True)), bw


def test_one_period_delay_destabilizes_mpc1_on_every_draw_and_mpc1d_compensates():
    factors = draw_factors(DrawSettings(draws=24, seed=1))
    mpc1 = [_linear("mpc-1", f, 1)["rho"] for f in factors]
    mpc1d = [_linear("mpc-1d", f, 1)["rho"] for f in factors]
    assert min(mpc1) > 1.0
    # MPC-1d: stable on the nominal plant and on every one of these drawn plants except the
    # marginal ones the study reports (rho just above 1, see docs/results.md)
    assert mpc1d[0] < 0.9
    assert sum(r < 1.0 for r in mpc1d) >= 0.9 * len(mpc1d)
    assert max(mpc1d) < 1.05
    assert _linear("mpc-1", factors[0], 0)["rho"] < 1.0


# -- executors ---------------------------------------------------------------------------


@pytest.mark.slow
def test_same_seed_same_csv_on_every_executor(tmp_path):
    args = [
        "robustness",
        "--controllers",
        "pi-1,mpc-1",
        "--draws",
        "2",
        "--seed",
        "5",
        "--check-draws",
        "1",
        "--check-points",
        "2",
        "--points",
        "3",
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
        out[name] = ((d / "robustness.csv").read_bytes(), (d / "checks.csv").read_bytes())
    assert out["serial"] == out["process"] == out["local"]
    doc = json.loads((tmp_path / "serial" / "robustness.json").read_text())
    assert doc["stable_fractions"] == stable_fractions(
        [dict(r) for r in doc_rows(tmp_path / "serial" / "robustness.csv")]
    )


def doc_rows(path):
    import csv

    def cell(v):
        return {"true": True, "false": False}.get(v, v)

    with open(path, newline="") as fh:
        rows = [{k: cell(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    for r in rows:
        r["draw"], r["delay_periods"] = int(r["draw"]), int(r["delay_periods"])
    return rows


# -- command line ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--R", "1.3:0.7"], "--R: range 1.3:0.7 is inverted"),
        (["--draws", "0"], "--draws: must be a whole number >= 1"),
        (["--R", "0:1.3"], "--R: range 0:1.3 makes the parameter non-physical"),
        (["--J=-1:2"], "--J: range -1:2 makes the parameter non-physical"),
        (["--k-e", "a:b"], "--k-e: expected LO:HI"),
        (["--delay", "2"], "--delay: must be 0 or 1"),
        (["--controllers", "pi-1,nope"], "controller: unknown 'nope'"),
        (["--controllers", "open-loop"], "controllers: open-loop cannot be swept"),
        (["--fmax", "600"], "sweep.frequency: 600 Hz is at or above half the control rate"),
    ],
)
def test_bad_input_is_one_line_exit_2_before_any_work(tmp_path, capsys, argv, flag):
    out = tmp_path / "out"
    assert main(["robustness", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and flag in err, err
    assert not out.exists()


@pytest.mark.slow
def test_command_writes_csv_json_figures_and_report(tmp_path, capsys):
    out = tmp_path / "r"
    assert (
        main(
            [
                "robustness",
                "--controllers",
                "pi-1,mpc-1",
                "--draws",
                "2",
                "--delay",
                "0,1",
                "--check-draws",
                "0",
                "--points",
                "3",
                "--modulation",
                "average",
                "--serial",
                "--report",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert text.startswith("pmsmlab robustness: 2 drawn plants + the nominal one")
    assert "12 rows (3 plants x 4 loops)" in text
    assert "MPC-1    delay 1: stable on 0 of 2 (0.0 %)" in text
    statement = "With a one-period delay, the paper's MPC (MPC-1) is unstable on every drawn plant."
    line = next(x for x in text.splitlines() if x.startswith("R-mpc1-delay "))
    assert line.split()[1] == "holds" and line.endswith(statement)
    assert "bandwidth of the nominal plant, small signal and at the bench amplitude" in text
    for name in (
        "robustness.csv",
        "robustness.json",
        "bench.csv",
        "report.html",
        "report.md",
        "bands_delay0.png",
        "bands_delay1.svg",
        "scatter_delay0.png",
        "stable_fraction.png",
    ):
        assert (out / name).stat().st_size > 0, name
    rows = doc_rows(out / "robustness.csv")
    assert len(rows) == 3 * 2 * 2  # (nominal + 2 draws) x delays x controllers
    md = (out / "report.md").read_text()
    assert "R-mpc1-delay" in md and "holds" in md


@pytest.mark.parametrize("command", [["robustness"], ["study", "switching-frequency"]])
def test_studies_refuse_an_unknown_integrator_in_one_line(tmp_path, capsys, command):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as stop:
        main([*command, "--integrator", "euler", "--out", str(out)])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--integrator: invalid choice: 'euler'" in err
    assert not out.exists()


def test_study_integrator_reaches_every_simulation():
    """The robustness study runs its tracking simulations with its integrator (exact by
    default): a draw's figures equal those of the same run simulated with that integrator,
    and differ (slightly) from RK4's."""
    point = _point({p: 1.0 for p in PARAMETERS}, controllers=("mpc-1",))
    m, inv = MotorParams(), InverterParams()
    sc = resolve_scenario("tracking")
    rows = {}
    for integrator in ("exact", "rk4"):
        row = robustness_point(dict(point, integrator=integrator))["rows"][0]
        sim = SimulationParams(integrator=integrator)
        res = simulate(make_controller("mpc-1", m, inv), sc, m, inv, sim)
        assert row["rms_i_d_A"] == tracking_metrics(res, sc.events).as_dict()["rms_i_d_A"]
        rows[integrator] = row
    assert rows["exact"]["rms_i_d_A"] != rows["rk4"]["rms_i_d_A"]
    assert rows["exact"]["rms_i_d_A"] == pytest.approx(rows["rk4"]["rms_i_d_A"], rel=1e-6)
    assert RobustnessSettings().integrator == "exact"
