"""Every figure type a study draws: PNGs at least 1400 px wide, plain numbers on log axes,
and legends that cover no plotted point (checked on the drawn figure, after the legend
placement of ``save_figure``)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import pmsmlab.report.figures as figures_mod
import pmsmlab.report.robustness as robustness_mod
import pmsmlab.report.sweeps as sweeps_mod
import pmsmlab.report.switching as switching_mod
from pmsmlab.analysis.robustness import RobustnessResult, RobustnessSettings
from pmsmlab.analysis.robustness_draws import DrawSettings
from pmsmlab.analysis.sweep_settings import SweepPoint, SweepResult, SweepSettings
from pmsmlab.report import style
from pmsmlab.report.style import MIN_WIDTH_PX, legend_overlaps, new_figure, save_figure

DATA = Path(__file__).parents[1] / "data" / "baseline_predictions_1khz.csv"


@pytest.fixture
def drawn(monkeypatch):
    """The figures saved through ``save_figure`` while a test runs, by module."""
    saved = []

    def record(fig, stem, formats=("png", "svg"), **options):
        paths = style.save_figure(fig, stem, formats, **options)
        saved.append((fig, paths))
        return paths

    for mod in (figures_mod, robustness_mod, sweeps_mod, switching_mod):
        monkeypatch.setattr(mod, "save_figure", record)
    return saved


def _check(saved) -> None:
    assert saved
    for fig, paths in saved:
        fig.draw_without_rendering()
        assert legend_overlaps(fig) == [], paths
        png = next(p for p in paths if p.suffix == ".png")
        assert Image.open(png).size[0] >= MIN_WIDTH_PX, png
        for ax in fig.axes:
            for axis in (ax.xaxis, ax.yaxis):
                if axis.get_scale() == "log":
                    labels = [t.get_text() for t in axis.get_ticklabels(which="both")]
                    assert all("×" not in t and "e" not in t and "$" not in t for t in labels)


def test_a_legend_on_the_data_is_moved_off_it(tmp_path):
    fig, axes = new_figure(1, 1, figsize=(6, 4), layout="constrained")
    ax = axes[0, 0]
    x = np.linspace(0, 1, 200)
    ax.plot(x, x, "o", label="rising")
    ax.plot(x, 1 - x, "o", label="falling")
    ax.legend(loc="upper left")  # on the falling points
    fig.draw_without_rendering()
    assert legend_overlaps(fig)
    save_figure(fig, tmp_path / "moved", ("png",))
    fig.draw_without_rendering()
    assert legend_overlaps(fig) == []
    assert Image.open(tmp_path / "moved.png").size[0] >= MIN_WIDTH_PX


def _sweep(kind: str) -> tuple[SweepResult, list[dict]]:
    with DATA.open() as fh:
        base = [r for r in csv.DictReader(x for x in fh if not x.startswith("#"))]
    key = "gain_db" if kind == "bode" else "stiffness_db"
    rows = []
    for r in base:
        if r["kind"] != kind:
            continue
        db = float(r["predicted_db"])
        f = float(r["frequency_hz"])
        phase = -math.degrees(math.atan(f / 15.0))
        rows.append(
            {
                "controller": r["controller"],
                "frequency_hz": f,
                key: db,
                f"predicted_{key}": db,
                "phase_deg": phase,
                "predicted_phase_deg": phase,
                "flag": "",
            }
        )
    meta = {"motor": {"J": 0.01, "B_m": 0.001}}
    return SweepResult(SweepSettings(kind=kind), [], {}, meta), rows


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["stiffness", "bode"])
def test_sweep_figures(drawn, tmp_path, kind):
    result, rows = _sweep(kind)
    sweeps_mod.plot_sweep(result, rows, tmp_path / kind, ("png",))
    _check(drawn)


@pytest.mark.slow
def test_trace_figure(drawn, tmp_path):
    t = np.arange(0, 0.6, 1e-3)
    s = np.sin(2 * np.pi * 10 * t)
    trace = {
        "time_s": t,
        "speed_ref_rad_s": 5 + s,
        "speed_rad_s": 5 + 0.9 * s,
        "load_torque_Nm": 20 + 0 * t,
        "i_d_A": 0.01 * s,
        "i_q_A": 3 + s,
        "v_d_V": -20 + 5 * s,
        "v_q_V": 90 + 10 * s,
        "window_start_s": 0.2,
    }
    p = SweepPoint("PI-1", 10.0, 1.0, 1.0, 0.0, 0.0, "", 0.2, 0.4, trace=trace)
    sweeps_mod.write_trace("bode", p, tmp_path, ("png",))
    _check(drawn)


def _robustness() -> RobustnessResult:
    settings = RobustnessSettings(
        controllers=("pi-1", "mpc-1"), draws=DrawSettings(draws=30), frequencies=(2.0, 20.0, 200.0)
    )
    rng = np.random.default_rng(1)
    rows = []
    for draw in range(31):
        f = {p: float(rng.uniform(0.5, 2.0)) for p in ("R", "L", "k_e", "J")}
        for delay in (0, 1):
            for c, dip in (("PI-1", 1.3), ("MPC-1", 0.25)):
                stable = not (c == "MPC-1" and delay == 1)
                row = {
                    "draw": draw,
                    "delay_periods": delay,
                    "controller": c,
                    "stable": stable,
                    "sim_settles": stable,
                    "verdicts_agree": True,
                    "dip_1_rad_s": dip * f["J"] ** 0.5,
                    **{f"{p}_factor": v for p, v in f.items()},
                }
                for k, base in (
                    ("stiffness_db", 30.0),
                    ("bode_gain_db", 0.0),
                    ("bode_phase_deg", 0.0),
                ):
                    for i, fr in enumerate(settings.frequencies):
                        row[f"{k}@{fr:.4g}Hz"] = base - 5 * i * f["J"] if stable else math.nan
                rows.append(row)
    return RobustnessResult(settings, [{}] * 31, rows, [], {})


@pytest.mark.slow
def test_robustness_figures(drawn, tmp_path):
    result = _robustness()
    robustness_mod.band_figure(result, 0, tmp_path / "bands")
    robustness_mod.scatter_figure(result, 0, tmp_path / "scatter")
    robustness_mod.stable_figure(result, tmp_path / "stable")
    _check(drawn)


@pytest.mark.slow
def test_switching_figures(drawn, tmp_path):
    rows = []
    for f in (500.0, 1000.0, 2000.0, 4000.0, 8000.0):
        for c, bw in (("PI-1", 16.3), ("MPC-1", 39.6)):
            for t in ("held", "redesigned"):
                scale = f / 1000 if t == "redesigned" else 1.0
                rows.append(
                    {
                        "f_sw_hz": f,
                        "controller": c,
                        "tuning": t,
                        "status": "ok",
                        "bandwidth_hz": bw * scale,
                        "resonance_peak_db": 11.0 if f == 4000 else 1.0,
                        "resonance_hz": bw,
                        "ripple_rms_a": 0.2 * 1000 / f,
                    }
                )
    ref = rows[2]
    for key, label, logy, _ in switching_mod.FIGURES[:1] + switching_mod.FIGURES[4:5]:
        switching_mod.plot_figure(rows, key, label, logy, ref, "", tmp_path / key)
    _check(drawn)


def test_tracking_figure_names_a_drifted_plant(drawn, tmp_path):
    from pmsmlab.control.registry import make_controller
    from pmsmlab.engine.scenario_refs import resolve_scenario
    from pmsmlab.engine.simulate import simulate
    from pmsmlab.params import InverterParams, MotorParams, SimulationParams

    plant = MotorParams(J=2 * MotorParams().J)
    sc = resolve_scenario("tracking")
    ctrl = make_controller("pi-1", MotorParams(), InverterParams())
    r = simulate(ctrl, sc, plant, InverterParams(), SimulationParams(modulation="average"))
    r.settings["run"] = {"design_motor": MotorParams().__dict__}
    figures_mod.plot_tracking([r], tmp_path / "run", ("png",), title="PI-1", events=sc.events)
    _check(drawn)
    assert "drifted plant: J x2 of the design motor" in drawn[0][0].get_suptitle()
