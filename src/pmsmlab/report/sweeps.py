"""Files and figures of a frequency sweep (paper Figs. 6-12).

``stiffness.csv`` / ``bode.csv``: one row per controller and frequency, measured beside
predicted, with the quality figures; ``<kind>.json``: every setting; ``<kind>.png/.svg``:
the paper's form (stiffness in dB on a log frequency axis; gain and phase), measured as
hollow markers, the linear prediction as dashed lines; ``traces/``: time traces at chosen
frequencies (Figs. 6, 7, 9, 10).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.analysis.sweep_settings import SweepPoint, SweepResult
from pmsmlab.files import atomic_write_text, csv_rows_text, csv_text, json_text
from pmsmlab.report.style import color, new_figure, plant_note, save_figure

#: Agreement required between measurement and linear prediction before a point is flagged.
TOL_DB = 0.5
TOL_DEG = 5.0


def db(x: float) -> float:
    """20 log10(x), dB.

    Parameters
    ----------
    x : float
        A magnitude, > 0 (else −inf).
    """
    return 20.0 * math.log10(x) if x > 0 else -math.inf


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def point_row(kind: str, p: SweepPoint) -> dict:
    """The CSV row of one point (see the module docstring for the columns).

    Parameters
    ----------
    kind : str
        ``"stiffness"`` or ``"bode"``.
    p : SweepPoint
        The point.
    """
    row: dict[str, Any]
    if kind == "stiffness":  # stiffness = excitation / response = 1 / H_d
        meas = 1.0 / p.measured if p.measured else complex(math.nan)
        pred = 1.0 / p.predicted
        row = {
            "controller": p.controller,
            "frequency_hz": p.frequency_hz,
            "stiffness_nm_per_rad_s": abs(meas),
            "stiffness_db": db(abs(meas)),
            "phase_deg": math.degrees(np.angle(meas)),
            "predicted_stiffness_nm_per_rad_s": abs(pred),
            "predicted_stiffness_db": db(abs(pred)),
            "predicted_phase_deg": math.degrees(np.angle(pred)),
        }
        d_db = row["stiffness_db"] - row["predicted_stiffness_db"]
        level_db = row["stiffness_db"]
    else:
        meas, pred = p.measured, p.predicted
        row = {
            "controller": p.controller,
            "frequency_hz": p.frequency_hz,
            "gain_db": db(abs(meas)),
            "phase_deg": math.degrees(np.angle(meas)),
            "predicted_gain_db": db(abs(pred)),
            "predicted_phase_deg": math.degrees(np.angle(pred)),
        }
        d_db = row["gain_db"] - row["predicted_gain_db"]
        level_db = row["gain_db"]
    d_deg = _wrap_deg(row["phase_deg"] - row["predicted_phase_deg"])
    row.update(
        thd=p.thd,
        settling=p.settling,
        limiter_active=bool(p.limiters),
        limiters=p.limiters,
        t_settle_s=p.t_settle,
        window_s=p.window_s,
        delta_db=d_db,
        delta_deg=d_deg,
    )
    row["flag"] = flag_reason(p, d_db, d_deg, level_db, kind)
    if p.predicted_load is not None:
        _add_load_side(kind, p, row)
    if p.leaves_out:  # only then: the paper's files keep their columns
        row.update(leaves_out=p.leaves_out, quality=p.quality)
    return row


def _add_load_side(kind: str, p: SweepPoint, row: dict) -> None:
    """Two-mass shaft: the load-side columns, ``T_L/ω_L`` (stiffness) or ``ω_L/ω_ref``
    (Bode), measured and predicted, after the motor side's; a disagreement flags the row."""
    meas = p.measured_load if p.measured_load is not None else complex(math.nan, math.nan)
    pred = p.predicted_load if p.predicted_load is not None else complex(math.nan, math.nan)
    if kind == "stiffness":
        meas = 1.0 / meas if meas else complex(math.nan)
        pred = 1.0 / pred
        name = "load_stiffness"
    else:
        name = "load_gain"
    m_db, p_db = db(abs(meas)), db(abs(pred))
    d_db = m_db - p_db
    d_deg = _wrap_deg(math.degrees(np.angle(meas)) - math.degrees(np.angle(pred)))
    row.update(
        {
            f"{name}_db": m_db,
            "load_phase_deg": math.degrees(np.angle(meas)),
            f"predicted_{name}_db": p_db,
            "predicted_load_phase_deg": math.degrees(np.angle(pred)),
            "load_delta_db": d_db,
            "load_delta_deg": d_deg,
        }
    )
    if not row["flag"]:
        why = flag_reason(p, d_db, d_deg, m_db, kind)
        row["flag"] = f"load side: {why}" if why else ""


#: Level beyond which a measured response is small against the switching ripple (dB): a
#: gain ω_m/ω_ref below −20 dB, a stiffness above +20 dB re 1 N m/(rad/s).
SMALL_RESPONSE_DB = 20.0


def flag_reason(p: SweepPoint, d_db: float, d_deg: float, level_db: float, kind: str) -> str:
    """Why a point's measurement and prediction part, "" if they agree (0.5 dB, 5°); the
    text names the quantity that was measured.

    Parameters
    ----------
    p : SweepPoint
        The point.
    d_db : float
        Measured − predicted (dB).
    d_deg : float
        Measured − predicted phase (deg, wrapped).
    level_db : float
        The measured level: the stiffness (dB re 1 N m/(rad/s)) or the gain ω_m/ω_ref (dB).
    kind : str
        ``"stiffness"`` or ``"bode"``.
    """
    if p.error:
        return f"failed: {p.error}"
    if abs(d_db) <= TOL_DB and abs(d_deg) <= TOL_DEG:
        return ""
    if p.limiters:
        return f"differs from linear prediction: {p.limiters} limiter active (nonlinear)"
    if p.quality:
        return f"differs from linear prediction: {p.quality}"
    if p.settling > 1e-2:
        return "differs from linear prediction: not settled in the window"
    if p.thd > 0.1:
        return "differs from linear prediction: distorted response (thd)"
    if kind == "stiffness" and level_db > SMALL_RESPONSE_DB:
        return (
            f"differs from linear prediction: stiffness above +{SMALL_RESPONSE_DB:g} dB "
            "(a small speed response)"
        )
    if kind != "stiffness" and level_db < -SMALL_RESPONSE_DB:
        return f"differs from linear prediction: gain below -{SMALL_RESPONSE_DB:g} dB"
    if p.leaves_out:
        return f"differs from linear prediction, which leaves out {p.leaves_out}"
    return "differs from linear prediction: unexplained"


def rows(result: SweepResult) -> list[dict]:
    """CSV rows of the sweep points (trace-only points excluded).

    Parameters
    ----------
    result : SweepResult
        The sweep.
    """
    return [point_row(result.settings.kind, p) for p in result.points if not p.trace_only]


def write_sweep(
    result: SweepResult, out_dir: str | Path, formats: tuple[str, ...] = ("png", "svg")
) -> list[Path]:
    """Write the CSV, JSON, figures and traces of ``result`` into ``out_dir``.

    Parameters
    ----------
    result : SweepResult
        The sweep.
    out_dir : str or Path
        The folder.
    formats : tuple of str
        Figure formats (none: CSV and JSON only).
    """
    out = Path(out_dir)
    kind = result.settings.kind
    table = rows(result)
    paths = [atomic_write_text(out / f"{kind}.csv", csv_rows_text(table))]
    meta = dict(
        result.meta,
        tolerance_db=TOL_DB,
        tolerance_deg=TOL_DEG,
        flagged_points=sum(1 for r in table if r["flag"]),
    )
    paths.append(atomic_write_text(out / f"{kind}.json", json_text(meta)))
    paths += plot_sweep(result, table, out / kind, formats)
    for p in result.points:
        if p.trace is not None:
            paths += write_trace(kind, p, out / "traces", formats)
    return paths


def plot_sweep(
    result: SweepResult, table: list[dict], stem: Path, formats: tuple[str, ...]
) -> list[Path]:
    """Stiffness (dB) or gain and phase against log frequency, one colour per controller;
    measured as hollow markers, the linear prediction dashed, flagged points circled; with a
    two-mass shaft the load side (stiffness or gain) as squares and dash-dotted lines.

    Parameters
    ----------
    result : SweepResult
        The sweep.
    table : list of dict
        Its rows (:func:`rows`).
    stem : Path
        Output path without suffix.
    formats : tuple of str
        Figure formats.
    """
    kind = result.settings.kind
    names = list(dict.fromkeys(r["controller"] for r in table))
    two_mass = False
    if kind == "stiffness":
        fig, axes = new_figure(1, 1, figsize=(7, 4.2), layout="constrained")
        ax = axes[0, 0]
        for n in names:
            rs = [r for r in table if r["controller"] == n]
            _plot_pair(ax, n, rs, "stiffness_db")
            _circle_flags(ax, rs, "stiffness_db")
            if "load_stiffness_db" in rs[0]:  # two-mass shaft: the load side too
                _plot_pair(ax, n, rs, "load_stiffness_db", load=True)
        f_all = np.array(sorted({r["frequency_hz"] for r in table}))
        two_mass = bool(table) and "load_stiffness_db" in table[0]
        if f_all.size:
            m = result.meta["motor"]
            J, B, what = m["J"], m["B_m"], "|jωJ + B_m| (inertia)"
            if two_mass:  # at high frequency the load side is its own inertia alone
                sh = result.meta["mechanics"]
                J, B, what = sh["J_L"], sh["B_L"], "|jωJ_L + B_L| (load inertia)"
            inertia = [db(abs(2j * math.pi * f * J + B)) for f in f_all]
            ax.semilogx(f_all, inertia, ":", color="0.4", label=what)
        ax.set_ylabel("dynamic stiffness (dB re 1 N m/(rad/s))")
        title = (
            f"Dynamic stiffness at {result.settings.w_m:g} rad/s, "
            f"{result.settings.T_L:g} N m, {result.settings.amplitude:g} N m sine"
        )
    else:
        fig, axes = new_figure(2, 1, figsize=(7, 6), layout="constrained")
        ax, axp = axes[0, 0], axes[1, 0]
        for n in names:
            rs = [r for r in table if r["controller"] == n]
            f = [r["frequency_hz"] for r in rs]
            _plot_pair(ax, n, rs, "gain_db")
            _circle_flags(ax, rs, "gain_db")
            if "load_gain_db" in rs[0]:  # two-mass shaft: the load side too
                two_mass = True
                _plot_pair(ax, n, rs, "load_gain_db", load=True)
            ph = np.degrees(np.unwrap(np.radians([r["phase_deg"] for r in rs])))
            php = np.degrees(np.unwrap(np.radians([r["predicted_phase_deg"] for r in rs])))
            axp.semilogx(f, ph, "o", ms=4, mfc="none", color=color(n), label=f"{n} measured")
            axp.semilogx(f, php, "--", lw=1.2, color=color(n))
        ax.axhline(-3.0, color="0.5", lw=0.8, ls=":")
        ax.set_ylabel("gain ω_m/ω_ref (dB)")
        axp.set_ylabel("phase (deg)")
        axp.set_xlabel("frequency (Hz)")
        axp.legend(loc="lower left")
        title = (
            f"Closed-loop speed response at {result.settings.w_m:g} rad/s, "
            f"{result.settings.T_L:g} N m, ±{result.settings.amplitude:g} rad/s"
        )
    m = result.meta
    note = plant_note(m.get("motor"), m.get("design_motor"), m.get("mechanics"))
    ax.set_title(f"{title}\n{note}" if note else title, fontsize=10 if note else None)
    ax.set_xlabel("frequency (Hz)")
    if kind == "stiffness" and two_mass:  # twice the curves: no free corner, legend below
        fig.set_size_inches(7, 6)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize="small")
    elif two_mass:
        ax.legend(loc="lower left", ncol=2, fontsize="small")
    else:  # the free corner: below the curves (stiffness rises with f), left of the roll-off
        ax.legend(loc="lower right" if kind == "stiffness" else "lower left", ncol=2)
    return save_figure(fig, stem, formats)


def _plot_pair(ax, n: str, rs: list[dict], key: str, load: bool = False) -> None:
    """Controller ``n``'s measured ``key`` as hollow markers on its prediction
    (``predicted_<key>``) as a dashed line; the load side of a two-mass shaft as squares on
    a dash-dotted line."""
    f = [r["frequency_hz"] for r in rs]
    side = "load side " if load else ""
    ax.semilogx(
        f,
        [r[key] for r in rs],
        "s" if load else "o",
        ms=4,
        mfc="none",
        color=color(n),
        label=f"{n} {side}measured",
    )
    ax.semilogx(
        f,
        [r[f"predicted_{key}"] for r in rs],
        "-." if load else "--",
        lw=1.0 if load else 1.2,
        color=color(n),
        label=f"{n} load side predicted" if load else f"{n} linear prediction",
    )


def _circle_flags(ax, rs: list[dict], key: str) -> None:
    bad = [r for r in rs if r["flag"]]
    if bad:  # a load-side flag (two-mass shaft) circles the load-side point
        y = [r[f"load_{key}"] if r["flag"].startswith("load side") else r[key] for r in bad]
        ax.plot([r["frequency_hz"] for r in bad], y, "o", ms=9, mfc="none", mec="k")


def write_trace(kind: str, p: SweepPoint, out: Path, formats: tuple[str, ...]) -> list[Path]:
    """The time traces of one point as CSV and a figure like the paper's Figs. 6/7/9/10.

    Parameters
    ----------
    kind : str
        ``"stiffness"`` or ``"bode"``.
    p : SweepPoint
        A point with a trace.
    out : Path
        The folder.
    formats : tuple of str
        Figure formats.
    """
    tr = p.trace
    assert tr is not None
    name = p.controller
    stem = out / f"{kind}_{name.lower()}_{p.frequency_hz:g}Hz"
    cols = [
        "time_s",
        "speed_ref_rad_s",
        "speed_rad_s",
        "load_torque_Nm",
        "i_d_A",
        "i_q_A",
        "v_d_V",
        "v_q_V",
    ]
    data = np.column_stack([tr[c] for c in cols])
    paths = [atomic_write_text(stem.with_suffix(".csv"), csv_text(",".join(cols), data))]
    fig, axes = new_figure(3, 1, figsize=(7, 6.5), layout="constrained")
    t = np.asarray(tr["time_s"])
    ax = axes[0, 0]
    ax.plot(t, tr["speed_rad_s"], color=color(name), label=f"{name} ω_m")
    if kind == "bode":
        ax.plot(t, tr["speed_ref_rad_s"], "k:", lw=0.8, label="ω_ref")
    ax.set_ylabel("speed (rad/s)")
    ax2 = axes[1, 0]
    if kind == "stiffness":
        ax2.plot(t, tr["load_torque_Nm"], color="0.3", label="T_L")
        ax2.set_ylabel("load torque (N m)")
    else:
        ax2.plot(t, tr["i_q_A"], color=color(name), label="i_q")
        ax2.plot(t, tr["i_d_A"], color=color(name), ls="--", label="i_d")
        ax2.set_ylabel("current (A)")
    ax3 = axes[2, 0]
    ax3.plot(t, tr["v_q_V"], color=color(name), label="v_q")
    ax3.plot(t, tr["v_d_V"], color=color(name), ls="--", label="v_d")
    ax3.set_ylabel("voltage (V)")
    for a in (ax, ax2, ax3):  # a trace fills its axes: the legends go outside, right
        a.axvline(tr["window_start_s"], color="0.5", ls=":", lw=0.8)
        a.set_xlabel("time since the sine started (s)")
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    what = "load-torque" if kind == "stiffness" else "speed-reference"
    ax.set_title(f"{name}: {what} sine at {p.frequency_hz:g} Hz (window after the dotted line)")
    paths += save_figure(fig, stem, formats)
    return paths
