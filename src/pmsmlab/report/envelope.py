"""The envelope study's report section on the study model: its claims, figures, files and
terminal summary (:mod:`pmsmlab.analysis.envelope_study`).

Files: ``envelope.csv`` (the physical envelope per speed), ``envelope_measured.csv`` (per
controller and speed on the dynamometer), ``envelope_dynamics.csv`` (per controller and
operating point), ``envelope.json`` (settings, corner and maximum speed, the three tables,
the claims).

Figures: ``envelope_torque`` (the envelope with each controller's measured curve, the
dynamics points marked, and the peak current against ``I_max``; a run that tripped or
diverged is a cross in its controller's colour in a band below the data) and
``envelope_dynamics`` (bandwidth and stiffness at 2 and 20 Hz against the speed, per unit
of the base speed; rings: the points checked by sweeps; a point a controller does not hold
is a cross in its colour in the band below the data).

Claims: :mod:`pmsmlab.report.envelope_claims`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pmsmlab.analysis.envelope_study import DYNAMICS_COLUMNS, MEASURED_COLUMNS, EnvelopeResult
from pmsmlab.files import csv_rows_text, json_text
from pmsmlab.report.builder import DataFile, StudyFigure, StudyReport, cells
from pmsmlab.report.document import Paragraph, Section, Styled, Table
from pmsmlab.report.envelope_claims import Tables, controllers_of, envelope_claims
from pmsmlab.report.study import ClaimResult, format_claims, number
from pmsmlab.report.style import color, new_figure, plant_note, save_figure

ENVELOPE_COLUMNS = ("speed_rad_s", "torque_max_nm", "region", "i_d_A", "i_q_A", "v_d_V", "v_q_V")
CSV, MEASURED_CSV, DYNAMICS_CSV = (
    Path("envelope.csv"),
    Path("envelope_measured.csv"),
    Path("envelope_dynamics.csv"),
)
JSON = Path("envelope.json")
FIG_TORQUE, FIG_DYNAMICS = "envelope_torque", "envelope_dynamics"
#: Marker and line style per controller, in order (coinciding curves stay visible).
MARKERS = (("o", "-"), ("^", "--"), ("v", "-."), ("D", ":"), ("P", "-"))


def _style(k: int) -> tuple[str, str]:
    return MARKERS[k % len(MARKERS)]


#: The band below the data where the crosses of failed runs go (fraction of the axes).
BAND = 0.12


def _failed_marks(ax: Any, xs_by_name: dict[str, list[float]], label: str, dx: float) -> None:
    """Crosses in a band below the data (:data:`BAND` of the axes, the y limits widened to
    make room), one colour per controller, shifted by ``dx`` per controller so that
    coinciding crosses stay apart; one legend entry."""
    if not any(xs_by_name.values()):
        return
    lo, hi = ax.get_ylim()
    if ax.get_yscale() == "log":
        ax.set_ylim(lo / (hi / lo) ** (BAND / (1 - BAND)), hi)
    else:
        ax.set_ylim(lo - (hi - lo) * BAND / (1 - BAND), hi)
    n = len(xs_by_name)
    for k, (name, xs) in enumerate(xs_by_name.items()):
        shift = (k - 0.5 * (n - 1)) * dx
        ax.plot(
            [x + shift for x in xs],
            [0.5 * BAND] * len(xs),
            "x",
            ms=7,
            mew=1.5,
            color=color(name),
            transform=ax.get_xaxis_transform(),
        )
    ax.plot([], [], "x", ms=7, mew=1.5, color="0.2", label=label)


def plot_torque(result: EnvelopeResult, note: str, stem: Path) -> list[Path]:
    """The envelope with each controller's measured torque, the dynamics points, and the
    peak current against ``I_max`` (module docstring).

    Parameters
    ----------
    result : EnvelopeResult
        The study.
    note : str
        The plant (:func:`~pmsmlab.report.style.plant_note`).
    stem : Path
        Output path without suffix.
    """
    m = result.meta
    fig, axes = new_figure(2, 1, figsize=(9.0, 7.0), layout="constrained", sharex=True)
    ax, ax_i = axes[0, 0], axes[1, 0]
    c = m["curve"]
    ax.plot(c["speed_rad_s"], c["torque_max_nm"], color="k", lw=2.0, label="envelope T_max")
    for w, what, ls in (
        (m["corner_speed_rad_s"], "corner", ":"),
        (m["max_speed_rad_s"], "maximum", "--"),
    ):
        if w is not None and math.isfinite(w) and w > 0.0:
            ax.axvline(w, color="0.5", ls=ls, lw=1.0, label=f"{what} speed {w:.4g} rad/s")
    for k, name in enumerate(controllers_of(result.measured)):
        rs = [r for r in result.measured if r["controller"] == name]
        x = [r["speed_rad_s"] for r in rs]
        mk, ls = _style(k)
        for a, key in ((ax, "torque_nm"), (ax_i, "peak_current_A")):
            a.plot(x, [r[key] for r in rs], ls, marker=mk, ms=5, color=color(name), label=name)
    span = max((r["speed_rad_s"] for r in result.measured), default=1.0) or 1.0
    _failed_marks(
        ax,
        {
            n: [
                r["speed_rad_s"]
                for r in result.measured
                if r["controller"] == n and r["status"] != "ok"
            ]
            for n in controllers_of(result.measured)
        },
        "run tripped or diverged (see CSV)",
        0.006 * span,
    )
    dyn = [r for r in result.dynamics if r["controller"] == controllers_of(result.dynamics)[0]]
    ax.plot(
        [r["speed_rad_s"] for r in dyn],
        [r["load_nm"] for r in dyn],
        "D",
        ms=6,
        mfc="none",
        color="0.3",
        label="dynamics points (½ T_max)",
    )
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_ylabel("steady torque (N m)")
    ax.set_title("on the dynamometer, the speed reference above the shaft's", fontsize=9)
    if note:
        fig.suptitle(note, fontsize=9)
    ax_i.axhline(m["I_max_A"], color="k", lw=1.0, ls="--", label="I_max")
    ax_i.set_ylabel("peak |i_dq| (A)")
    ax_i.set_xlabel("shaft speed (rad/s)")
    for a in (ax, ax_i):
        a.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    return save_figure(fig, stem)


DYN_PANELS = (
    ("bandwidth_hz", "speed bandwidth −3 dB (Hz)", True),
    ("stiffness_2hz_db", "stiffness 2 Hz (dB)", False),
    ("stiffness_20hz_db", "stiffness 20 Hz (dB)", False),
)


def plot_dynamics(result: EnvelopeResult, note: str, stem: Path) -> list[Path]:
    """Bandwidth and stiffness at 2 and 20 Hz against the speed (module docstring).

    Parameters
    ----------
    result : EnvelopeResult
        The study.
    note : str
        The plant.
    stem : Path
        Output path without suffix.
    """
    fig, axes = new_figure(3, 1, figsize=(8.5, 8.0), layout="constrained", sharex=True)
    rows = result.dynamics
    for (key, label, logy), ax in zip(DYN_PANELS, axes[:, 0], strict=True):
        plotted = False
        for k, name in enumerate(controllers_of(rows)):
            rs = [r for r in rows if r["controller"] == name and r["status"] == "ok"]
            rs = [r for r in rs if math.isfinite(r[key])]
            mk, ls = _style(k)
            if not rs:  # in the legend all the same: its crosses below carry its colour
                ax.plot([], [], ls, marker=mk, ms=6, color=color(name), label=name)
            if rs:
                plotted = True
                ax.plot(
                    [r["per_unit"] for r in rs],
                    [r[key] for r in rs],
                    ls,
                    marker=mk,
                    ms=6,
                    color=color(name),
                    label=name,
                )
                ax.plot(
                    [r["per_unit"] for r in rs if r["checked"]],
                    [r[key] for r in rs if r["checked"]],
                    "o",
                    ms=14,
                    mfc="none",
                    color=color(name),
                )
        if logy and plotted:
            ax.set_yscale("log")
        if not plotted:
            ax.text(
                0.5,
                0.55,
                "no controller holds any point",
                ha="center",
                color="0.4",
                transform=ax.transAxes,
            )
            ax.set_yticks([])
        _failed_marks(
            ax,
            {
                n: [r["per_unit"] for r in rows if r["controller"] == n and r["status"] != "ok"]
                for n in controllers_of(rows)
            },
            "not held (see CSV)",
            0.025,
        )
        ax.plot([], [], "o", ms=10, mfc="none", color="0.3", label="checked by sweeps")
        ax.set_ylabel(label)
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    axes[-1, 0].set_xlabel(
        f"speed (per unit of the base speed {result.meta['base_speed_rad_s']:.4g} rad/s), "
        "load ½ T_max"
    )
    if note:
        fig.suptitle(note, fontsize=9)
    return save_figure(fig, stem)


def _dynamics_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    head = (
        "controller",
        "p.u.",
        "speed (rad/s)",
        "load (N m)",
        "region",
        "bandwidth (Hz)",
        "peak (dB)",
        "stiffness 2 Hz (dB)",
        "stiffness 20 Hz (dB)",
        "check (dB)",
        "status",
    )
    body = tuple(
        cells(
            r["controller"],
            f"{r['per_unit']:g}",
            number(r["speed_rad_s"], ".4g"),
            number(r["load_nm"], ".4g"),
            r["region"],
            number(r["bandwidth_hz"], ".3g"),
            number(r["resonance_peak_db"], ".2f"),
            number(r["stiffness_2hz_db"], ".1f"),
            number(r["stiffness_20hz_db"], ".1f"),
            number(r["check_max_dev_db"], ".3f") if r["checked"] else "-",
            r["status"],
        )
        for r in rows
    )
    return Table(head, body, id="dynamics")


def _measured_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    head = (
        "controller",
        "speed (rad/s)",
        "T_max (N m)",
        "torque (N m)",
        "fraction",
        "peak |i| (A)",
        "status",
    )
    body = tuple(
        cells(
            r["controller"],
            number(r["speed_rad_s"], ".4g"),
            number(r["torque_max_nm"], ".4g"),
            number(r["torque_nm"], ".4g"),
            number(r["fraction"], ".3f"),
            number(r["peak_current_A"], ".4g"),
            r["status"],
        )
        for r in rows
    )
    return Table(head, body, id="measured")


def envelope_rows(result: EnvelopeResult) -> list[dict[str, Any]]:
    """The envelope table as rows (``envelope.csv``).

    Parameters
    ----------
    result : EnvelopeResult
        The study.
    """
    cols = result.envelope.columns()
    return [{k: cols[k][i] for k in ENVELOPE_COLUMNS} for i in range(len(cols["speed_rad_s"]))]


def envelope_report(result: EnvelopeResult, command: str) -> tuple[StudyReport, list[ClaimResult]]:
    """The study on the study model: its report and its evaluated claims.

    Parameters
    ----------
    result : EnvelopeResult
        The study.
    command : str
        The command that made it.
    """
    m = result.meta
    claims = envelope_claims(Tables(result))
    note = plant_note(m.get("motor"))
    figures = (
        StudyFigure(
            FIG_TORQUE,
            "The physical envelope T_max against the shaft speed with each controller's steady "
            "torque on the dynamometer (speed reference above the shaft's); below, the peak "
            "current against I_max.",
            functools.partial(plot_torque, result, note),
        ),
        StudyFigure(
            FIG_DYNAMICS,
            "Speed bandwidth and dynamic stiffness |δT_L/δω_m| (dB re 1 N m s/rad) at 2 and "
            "20 Hz, at half the envelope torque, against the speed; rings: checked by "
            "simulated sweeps; crosses: points a controller does not "
            "hold.",
            functools.partial(plot_dynamics, result, note),
        ),
    )
    env_rows = envelope_rows(result)
    meta = dict(
        m,
        envelope=env_rows,
        measured=result.measured,
        dynamics=result.dynamics,
        claims=[c.record() for c in claims],
    )
    files = (
        DataFile(
            CSV,
            "the physical envelope, one row per speed",
            csv_rows_text(env_rows, ENVELOPE_COLUMNS),
        ),
        DataFile(
            MEASURED_CSV,
            "per controller and speed: steady shaft torque on the dynamometer",
            csv_rows_text(result.measured, MEASURED_COLUMNS),
        ),
        DataFile(
            DYNAMICS_CSV,
            "per controller and operating point: bandwidth, stiffness, checks",
            csv_rows_text(result.dynamics, DYNAMICS_COLUMNS),
        ),
        DataFile(JSON, "settings, corner and maximum speed, the tables, claims", json_text(meta)),
    )
    w_max = m["max_speed_rad_s"]
    intro = (
        f"Envelope within I_max = {m['I_max_A']:.4g} A and U_max = {m['U_max_V']:.4g} V "
        f"(R included): T_MTPA(I_max) = {m['torque_mtpa_nm']:.4g} N m, corner speed "
        f"{m['corner_speed_rad_s']:.4g} rad/s, maximum speed "
        + (f"{w_max:.4g} rad/s" if w_max is not None and math.isfinite(w_max) else "none (MTPV)")
        + f"; base speed of the dynamics table {m['base_speed_rad_s']:.4g} rad/s. Measured "
        "torque: the shaft ramped to each speed by a dynamometer and held, the speed "
        f"reference {1 + m['reference_margin'][0]:g} ω_m + {m['reference_margin'][1]:g} rad/s. "
        + (f"Plant: {note}. " if note else "")
        + "Command: ",
        Styled(command, "code"),
        ".",
    )
    sections = (
        Section(
            "measured",
            ("The torque each controller delivers",),
            [
                Paragraph(("All columns in envelope_measured.csv.",)),
                _measured_table(result.measured),
            ],
        ),
        Section(
            "dynamics",
            ("Dynamics across the plane",),
            [
                Paragraph(
                    ("All columns in envelope_dynamics.csv; definitions in docs/methods.md.",)
                ),
                _dynamics_table(result.dynamics),
            ],
        ),
    )
    study = StudyReport(("Operating envelope",), intro, tuple(claims), sections, figures, files)
    return study, claims


def terminal_summary(result: EnvelopeResult, claims: list[ClaimResult], out: Path) -> str:
    """What the command prints: the envelope's scalars, one line per controller with its
    fractions, the dynamics points' status, and the claims.

    Parameters
    ----------
    result : EnvelopeResult
        The study.
    claims : list of ClaimResult
        Its claims.
    out : Path
        Its folder.
    """
    m = result.meta
    w_max = m["max_speed_rad_s"]
    lines = [
        f"pmsmlab envelope: {len(result.envelope.speed_rad_s)} speeds x "
        f"{len(controllers_of(result.measured))} controllers -> {out / CSV}",
        f"  T_MTPA(I_max) = {m['torque_mtpa_nm']:.4g} N m, corner {m['corner_speed_rad_s']:.4g} "
        "rad/s, maximum "
        + (f"{w_max:.4g} rad/s" if w_max is not None and math.isfinite(w_max) else "none (MTPV)"),
        "",
        "fraction of the envelope per speed (rad/s):",
    ]
    for name in controllers_of(result.measured):
        rs = [r for r in result.measured if r["controller"] == name]
        lines.append(
            f"  {name:<7} "
            + " ".join(f"{r['speed_rad_s']:.0f}:{number(r['fraction'], '.2f')}" for r in rs)
        )
    lines += ["", "dynamics points:"]
    for r in result.dynamics:
        lines.append(
            f"  {r['controller']:<7} {r['per_unit']:>4g} p.u. bandwidth "
            f"{number(r['bandwidth_hz'], '.3g')} Hz; {r['status']}"
        )
    noted = [r for r in (*result.measured, *result.dynamics) if r.get("warnings")]
    if noted:
        lines += ["", f"{len(noted)} rows carry warnings of their runs (the CSVs' warnings column)"]
    lines += ["", "claims:", format_claims(claims)]
    return "\n".join(lines)
