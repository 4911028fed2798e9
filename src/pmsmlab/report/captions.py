"""The figures of the reproduction report with their captions, and the data files it lists."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pmsmlab.report import layout
from pmsmlab.report.document import Figure

_TRACK = (
    "speed reference step 0 → 10 rad/s at t = 0, load torque 20 N m from 1 s and 30 N m "
    "from 2 s; switched SVM at 1 kHz, V_dc = 540 V. Top to bottom: speed and reference, "
    "i_q and i_d (dashed), v_q and v_d (dashed), phase currents around the first load "
    "step (switching ripple)."
)

#: The data files the report lists, with what they hold.
FILES: tuple[tuple[Path, str], ...] = (
    (layout.RUN_JSON, "what was run: version, settings, executor, stage times, every file"),
    (layout.CLAIMS_CSV, "one row per statement of the paper with its verdict"),
    (layout.CLAIMS_JSON, "the same with the numbers and the criteria constants"),
    (layout.TABLE2_CSV, "Table II computed against the printed values"),
    (layout.TRACKING_METRICS, "tracking figures of merit (definitions in metrics.json)"),
    (layout.TRACKING_LOAD_STEPS, "per load step: dip, rebound past the reference, recovery, peaks"),
    (layout.STIFFNESS_CSV, "stiffness sweep, measured beside predicted"),
    (layout.BODE_CSV, "reference sweep, measured beside predicted"),
    (layout.STIFFNESS_TRACES_CSV, "the 10 Hz stiffness trace points"),
    (layout.BODE_TRACES_CSV, "the 15 Hz Bode trace points"),
    (layout.PEAK_JSON, "the PI-1 peak analysis"),
    (layout.AMPLITUDE_CSV, "PI-1 at 5 rad/s amplitude around its peak"),
    (layout.HIGH_SPEED_CSV, "PI-1 at 10 rad/s operating point, 10-25 Hz"),
)


def _band(s: Mapping) -> str:
    fs = s.get("frequencies") or []
    return (
        f"{len(fs)} log-spaced frequencies {min(fs):g}-{max(fs):g} Hz" if fs else "no frequencies"
    )


def figures(meta: Mapping[str, Any]) -> list[Figure]:
    """The report's figures in the paper's order, then the evidence figures.

    Parameters
    ----------
    meta : mapping
        The content of ``run.json`` (the sweep settings name the captions' numbers).
    """
    sw = meta.get("sweeps", {})
    st, bo = sw.get("stiffness", {}), sw.get("bode", {})
    tr = layout.TRACKING_DIR
    return [
        Figure(
            "fig2",
            layout.FIG2,
            "PI-1 reference tracking with load torque steps: " + _TRACK,
            "Fig. 2",
            (tr / "pi-1.csv", layout.TRACKING_METRICS),
        ),
        Figure(
            "fig3",
            layout.FIG3,
            "PI-2 reference tracking with load torque steps: " + _TRACK,
            "Fig. 3",
            (tr / "pi-2.csv", layout.TRACKING_METRICS),
        ),
        Figure(
            "fig5",
            layout.FIG5,
            "MPC reference tracking with load torque steps (MPC-1; "
            "MPC-2 is identical here, the reference being constant after t = 0): " + _TRACK,
            "Fig. 5",
            (tr / "mpc-1.csv", layout.TRACKING_METRICS),
        ),
        Figure(
            "overlay",
            layout.TRACKING_OVERLAY,
            "PI-1, PI-2 and MPC-1 overlaid (the three "
            "runs of Figs. 2, 3 and 5 on one set of axes).",
            "Figs. 2, 3, 5",
            (layout.TRACKING_METRICS, layout.TRACKING_LOAD_STEPS),
        ),
        Figure(
            "fig6",
            layout.FIG6,
            f"AC torque sweep procedure with PI-1 at 10 Hz: "
            f"{st.get('amplitude', 5):g} N m sine on {st.get('T_L', 20):g} N m at "
            f"{st.get('w_m', 10):g} rad/s; speed, load torque, voltages; the estimation "
            "window starts at the dotted line.",
            "Fig. 6",
            (layout.csv_of(layout.FIG6), layout.STIFFNESS_TRACES_CSV),
        ),
        Figure(
            "fig7",
            layout.FIG7,
            "AC torque sweep procedure with MPC-1 at 10 Hz (same test as Fig. 6).",
            "Fig. 7",
            (layout.csv_of(layout.FIG7), layout.STIFFNESS_TRACES_CSV),
        ),
        Figure(
            "fig8",
            layout.FIG8,
            f"Dynamic stiffness of MPC-1, PI-1 and PI-2 ({_band(st)}): "
            "measured (hollow markers) and the sampled-data linear prediction (dashed); "
            "dotted: the bare inertia |jωJ + B_m|; circled: points where measurement and "
            "prediction part by more than 0.5 dB / 5°.",
            "Fig. 8",
            (layout.STIFFNESS_CSV,),
        ),
        Figure(
            "fig9",
            layout.FIG9,
            f"AC reference sweep procedure with MPC-1 at 15 Hz: "
            f"ω_ref = {bo.get('w_m', 5):g} ± {bo.get('amplitude', 1):g} rad/s on "
            f"{bo.get('T_L', 20):g} N m (the paper's caption says 15 Hz, its text 10 Hz; "
            "the caption is followed).",
            "Fig. 9",
            (layout.csv_of(layout.FIG9), layout.BODE_TRACES_CSV),
        ),
        Figure(
            "fig10",
            layout.FIG10,
            "AC reference sweep procedure with PI-1 at 15 Hz (same test as Fig. 9).",
            "Fig. 10",
            (layout.csv_of(layout.FIG10), layout.BODE_TRACES_CSV),
        ),
        Figure(
            "fig11",
            layout.FIG11,
            f"Closed-loop speed response ω_m/ω_ref of MPC-1, MPC-2, "
            f"PI-1 and PI-2 ({_band(bo)}): gain (top, the paper's Fig. 11) and phase "
            "(bottom, Fig. 12); measured as hollow markers, linear prediction dashed; "
            "dotted: −3 dB.",
            "Figs. 11, 12",
            (layout.BODE_CSV,),
        ),
        Figure(
            "peak",
            layout.PEAK_FIGURE,
            "Evidence for claim C18: PI-1's closed-loop gain "
            "measured at two amplitudes, the sampled-data linear prediction, the "
            "continuous-time loop of the paper's design with an ideal current loop, and "
            "the two changes that would give the paper's 7.88 dB.",
            "",
            (layout.PEAK_CSV, layout.PEAK_JSON, layout.AMPLITUDE_CSV),
        ),
        Figure(
            "highspeed",
            layout.HIGH_SPEED_FIGURE,
            "Evidence for claim C24: PI-1's "
            "reference sweep at a 10 rad/s operating point between 10 and 25 Hz.",
            "",
            (layout.HIGH_SPEED_CSV,),
        ),
    ]


# ---------------------------------------------------------------- tables
