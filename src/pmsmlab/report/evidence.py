"""Evidence of claim C18: PI-1's closed-loop peak three ways (measured, the sampled-data
linear prediction on a dense grid, continuous time with an ideal current loop) and what
zero or loop delay would give the paper's 7.88 dB; files ``evidence/pi1_peak.*``."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.analysis.cache import array_digest
from pmsmlab.analysis.design import ct_closed_loop, peak_analysis
from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.control.registry import make_controller
from pmsmlab.files import csv_rows_text, json_text
from pmsmlab.params import InverterParams, MotorParams
from pmsmlab.report import layout
from pmsmlab.report.claims import PAPER_PEAK_DB
from pmsmlab.report.stages import Run, figure_files
from pmsmlab.report.style import color, new_figure, save_figure


def dense_linear(
    controller: str,
    motor: MotorParams,
    inverter: InverterParams,
    w_m: float,
    T_L: float,
    freqs: np.ndarray,
) -> np.ndarray:
    """The sampled-data linear prediction ω_m/ω_ref of one controller on a dense grid.

    Parameters
    ----------
    controller : str
        Registry name.
    motor, inverter : MotorParams, InverterParams
        The plant.
    w_m, T_L : float
        Operating point (rad/s, N m).
    freqs : numpy.ndarray
        Frequencies (Hz).

    Returns
    -------
    numpy.ndarray
        Complex responses.
    """

    loop = linear_closed_loop(
        make_controller(controller, motor, inverter), motor, inverter, w_m, T_L
    )
    return np.array([loop.speed_per_reference(float(f)) for f in freqs])


def continuous_time(
    J: float, B_m: float, k_e: float, w_ci: float, w_cw: float, w_z_factor: float, f_hz: list[float]
) -> dict[str, Any]:
    """The continuous-time evidence: the peak analysis and its curves on ``f_hz``.

    Parameters
    ----------
    J, B_m, k_e : float
        The motor (kg m², N m s/rad, N m/A per 1.5).
    w_ci, w_cw, w_z_factor : float
        The PI-1 design (rad/s, rad/s, ω_z in units of B_m/J).
    f_hz : list of float
        Frequencies of the curves (Hz).

    Returns
    -------
    dict
        ``{"analysis": peak_analysis(...), "curves": [[name, gains_db], ...]}``: the gain of
        the design as printed, and with the zero or the delay that give the paper's peak
        (when found), in this order.
    """
    analysis = peak_analysis(J, B_m, k_e, w_ci, w_cw, w_z_factor)
    args = (J, B_m, k_e, w_ci, w_cw)

    def db(factor: float, delay_s: float = 0.0) -> list[float]:
        return (20 * np.log10(np.abs(ct_closed_loop(f_hz, *args, factor, delay_s)))).tolist()

    curves = [["ct_gain_db", db(w_z_factor)]]
    if math.isfinite(analysis["zero_factor_for_target"]):
        curves.append(["ct_zero_for_target_gain_db", db(analysis["zero_factor_for_target"])])
    if math.isfinite(analysis["delay_for_target_s"]):
        curves.append(
            ["ct_delay_for_target_gain_db", db(w_z_factor, analysis["delay_for_target_s"])]
        )
    return {"analysis": analysis, "curves": curves}


#: The cache key of the continuous-time evidence.
CT_KEY = "evidence/continuous_time"


def ct_inputs(
    motor: MotorParams, w_ci: float, w_cw: float, w_z_factor: float, dense_f: np.ndarray
) -> dict[str, Any]:
    """Everything :func:`continuous_time` depends on, as its keyword arguments.

    Parameters
    ----------
    motor : MotorParams
        The motor.
    w_ci, w_cw, w_z_factor : float
        The PI-1 design.
    dense_f : numpy.ndarray
        Frequencies of the curves (Hz).
    """
    return {
        "J": motor.J,
        "B_m": motor.B_m,
        "k_e": motor.k_e,
        "w_ci": w_ci,
        "w_cw": w_cw,
        "w_z_factor": w_z_factor,
        "f_hz": dense_f.tolist(),
    }


def ct_evidence(run: Run, inputs: dict[str, Any]) -> tuple[dict, dict[str, np.ndarray]]:
    """:func:`continuous_time`, from the run's cache when it holds it (python-control is then
    not even imported: its import costs about a second).

    Parameters
    ----------
    run : Run
        The run.
    inputs : dict
        :func:`ct_inputs`.

    Returns
    -------
    (dict, dict)
        The peak analysis and the curves (name → gains, dB).
    """

    def compute() -> dict[str, Any]:  # key order kept as pairs (the cache sorts keys)
        ct = continuous_time(**inputs)
        return {"analysis": list(ct["analysis"].items()), "curves": ct["curves"]}

    ct = run.memo(CT_KEY, inputs, compute)
    return dict(ct["analysis"]), {name: np.asarray(v, dtype=float) for name, v in ct["curves"]}


def peak_curves(
    dense_f: np.ndarray, dense_lin: np.ndarray, ct_curves: dict[str, np.ndarray]
) -> dict[str, np.ndarray]:
    """The columns of ``evidence/pi1_peak.csv``, in order.

    Parameters
    ----------
    dense_f : numpy.ndarray
        Frequencies (Hz).
    dense_lin : numpy.ndarray
        :func:`dense_linear` of PI-1 there.
    ct_curves : dict
        The continuous-time curves of :func:`ct_evidence`.

    Returns
    -------
    dict
        Column name → values (dB; ``frequency_hz`` in Hz).
    """
    return {
        "frequency_hz": dense_f,
        "linear_gain_db": 20 * np.log10(np.abs(dense_lin)),
        **ct_curves,
    }


def peak_evidence(
    run: Run,
    motor: MotorParams,
    bode_rows: list[dict],
    amp_rows: list[dict],
    curves: dict[str, np.ndarray],
    analysis: dict,
) -> dict:
    """Write ``evidence/pi1_peak.csv/.json`` and draw its figure if stale.

    Parameters
    ----------
    run : Run
        The run.
    motor : MotorParams
        The motor.
    bode_rows : list of dict
        The Bode sweep rows.
    amp_rows : list of dict
        PI-1's rows at the larger amplitude.
    curves : dict
        :func:`peak_curves`.
    analysis : dict
        :func:`pmsmlab.analysis.design.peak_analysis` of PI-1.

    Returns
    -------
    dict
        The content of ``pi1_peak.json`` (the claims' ``peak`` table).
    """
    lin_db, dense_f = curves["linear_gain_db"], curves["frequency_hz"]
    i = int(np.argmax(lin_db))
    cols = list(curves)
    run.write(
        layout.PEAK_CSV,
        csv_rows_text([{c: float(curves[c][k]) for c in cols} for k in range(dense_f.size)], cols),
    )
    pi1 = [r for r in bode_rows if r["controller"] == "PI-1"]
    peak = dict(analysis, linear_peak_db=float(lin_db[i]), linear_peak_hz=float(dense_f[i]))
    peak["limiters_at_1_rad_s"] = sorted({r["limiters"] for r in pi1 if r["limiters"]})
    peak["limiters_at_check_amplitude"] = sorted({r["limiters"] for r in amp_rows if r["limiters"]})
    peak["check_amplitude_rows"] = [
        {k: r[k] for k in ("frequency_hz", "gain_db", "predicted_gain_db", "limiters", "flag")}
        for r in amp_rows
    ]
    run.write(layout.PEAK_JSON, json_text(peak))
    stem = run.out / layout.PEAK_FIGURE.with_suffix("")
    run.figure(
        "evidence/pi1_peak",
        {"curves": array_digest(*curves.values()), "peak": peak, "bode": pi1},
        figure_files(stem),
        lambda: _draw_peak(stem, curves, analysis, pi1, amp_rows),
    )
    return peak


def _draw_peak(
    stem: Path, curves: dict[str, np.ndarray], analysis: dict, pi1: list[dict], amp_rows: list[dict]
) -> list[Path]:
    dense_f, lin_db = curves["frequency_hz"], curves["linear_gain_db"]
    fig, axes = new_figure(1, 1, figsize=(7.5, 4.5), layout="constrained")
    ax = axes[0, 0]
    ax.semilogx(
        [r["frequency_hz"] for r in pi1],
        [r["gain_db"] for r in pi1],
        "o",
        ms=4,
        color=color("PI-1"),
        label="PI-1 measured, ±1 rad/s (switched SVM)",
    )
    if amp_rows:
        ax.semilogx(
            [r["frequency_hz"] for r in amp_rows],
            [r["gain_db"] for r in amp_rows],
            "s",
            ms=5,
            mfc="none",
            color=color("PI-1"),
            label=f"PI-1 measured, ±{amp_rows[0].get('amplitude_rad_s', 5):g} rad/s",
        )
    ax.semilogx(
        dense_f,
        lin_db,
        "-",
        color=color("PI-1"),
        lw=1.2,
        label=f"linear prediction (sampled data), peak {np.max(lin_db):.2f} dB",
    )
    ax.semilogx(
        dense_f,
        curves["ct_gain_db"],
        "--",
        color="0.3",
        lw=1,
        label=f"continuous time, ideal 100 Hz current loop, peak {analysis['ct_peak_db']:.2f} dB",
    )
    if "ct_zero_for_target_gain_db" in curves:
        ax.semilogx(
            dense_f,
            curves["ct_zero_for_target_gain_db"],
            ":",
            color="#9467bd",
            label=f"same with ω_z = {analysis['zero_factor_for_target']:.0f} B_m/J",
        )
    if "ct_delay_for_target_gain_db" in curves:
        ax.semilogx(
            dense_f,
            curves["ct_delay_for_target_gain_db"],
            "-.",
            color="#8c564b",
            label=f"same with {1e3 * analysis['delay_for_target_s']:.1f} ms extra delay",
        )
    ax.axhline(PAPER_PEAK_DB, color="k", lw=0.8, ls=":")
    ax.annotate(
        f"paper: {PAPER_PEAK_DB:g} dB",
        (dense_f[0], PAPER_PEAK_DB),
        xytext=(3, 3),
        textcoords="offset points",
        fontsize=8,
    )
    ax.set_ylim(-15, max(12.0, PAPER_PEAK_DB + 3))
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("gain ω_m/ω_ref (dB)")
    ax.set_title("PI-1 closed-loop gain: why the peak is not 7.88 dB")
    ax.legend(loc="lower left", fontsize=7)
    return save_figure(fig, stem, [p.suffix.lstrip(".") for p in figure_files(stem)])
