"""The reproduction's report: :func:`build_document` gathers what
:func:`pmsmlab.report.reproduce.reproduce` measured into the study model's report
(:class:`~pmsmlab.report.builder.StudyReport`), built by the one document builder:

1. what was run: version, date, command, settings, stage times;
2. Table II as computed against the paper's printed values, with the relative difference;
3. every figure with a caption naming the paper's figure (PNG shown, SVG and data linked),
   after the tracking figures of merit;
4. the claims table: the paper's words, this project's numbers, the verdict and a one-line
   reason; rows that do not hold link to their evidence;
5. the evidence: the rows of the measured tables behind each "does not hold", with the
   figures and files the claim cites and the notes of its check;
6. the data files.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from pmsmlab.report import layout
from pmsmlab.report.builder import DataFile, StudyReport, cells
from pmsmlab.report.builder import build_document as build_study
from pmsmlab.report.captions import FILES, figures
from pmsmlab.report.compare import FIGURE_LABELS
from pmsmlab.report.document import Block, Document, Paragraph, Section, Styled, Table, file_link
from pmsmlab.report.study import NOT_AVAILABLE, ClaimResult, number

TITLE = (
    "Reproduction of Negri et al. (2018), ",
    Styled(
        "Frequency Response Comparison of PI-Based and Cascade-Free MPC Field Oriented "
        "Control Using 1 kHz SVM Applied to a PMSM Drive",
        "em",
    ),
)


def _pct(x: Any) -> str:
    ok = isinstance(x, int | float) and math.isfinite(x)
    return f"{100 * x:+.3f} %" if ok else NOT_AVAILABLE


def _ms(x: Any) -> str:
    return f"{1e3 * x:.0f}" if isinstance(x, float) and math.isfinite(x) else "not recovered"


def settings_table(meta: Mapping[str, Any]) -> Table:
    """The "what was run" table.

    Parameters
    ----------
    meta : mapping
        The content of ``run.json``.
    """
    m, inv = meta.get("motor", {}), meta.get("inverter", {})
    rows = [
        (
            "pmsmlab",
            f"{meta.get('pmsmlab_version')}" + (f" (git {meta['git']})" if meta.get("git") else ""),
        ),
        ("started", str(meta.get("started"))),
        ("command", " ".join(meta["command"]) if meta.get("command") else "(Python API)"),
        (
            "resolution",
            "QUICK (smoke test: 8 frequencies, short windows; numbers rough)"
            if meta.get("quick")
            else "full",
        ),
        (
            "executor",
            f"{meta.get('executor')} (workers: {meta.get('workers') or 'all cores'}, "
            f"{meta.get('cpu_count')} cores); cache: {meta.get('cache_dir') or 'off'}",
        ),
        (
            "motor (Table I)",
            ", ".join(f"{k} = {v:g}" for k, v in m.items() if isinstance(v, int | float)),
        ),
        (
            "inverter",
            ", ".join(f"{k} = {v}" for k, v in inv.items())
            + f"; modulation {meta.get('simulation', {}).get('modulation')}",
        ),
        ("controllers", meta.get("controllers", {}).get("controller_options", "")),
    ]
    for name, label in (
        ("stiffness", "stiffness sweep"),
        ("bode", "reference sweep"),
        ("pi1_amplitude_check", "PI-1 amplitude check"),
        ("pi1_high_speed", "PI-1 at higher speed"),
    ):
        s = meta.get("sweeps", {}).get(name)
        if s:
            fs = s["frequencies"]
            unit = "N m" if s["kind"] == "stiffness" else "rad/s"
            rows.append(
                (
                    label,
                    f"{len(fs)} frequencies {min(fs):.3g}-{max(fs):.3g} Hz, "
                    f"amplitude {s['amplitude']:g} {unit}, {s['w_m']:g} rad/s, "
                    f"{s['T_L']:g} N m; window >= {s['window_periods']} periods "
                    f"and >= {s['window_min']:g} s; settling <= "
                    f"{s['settle_max']:g} s",
                )
            )
    rows.append(("software", ", ".join(f"{k} {v}" for k, v in meta.get("versions", {}).items())))
    rows.append(("failed sweep points", str(meta.get("failed_points", 0))))
    return Table(("setting", "value"), tuple(cells(*r) for r in rows), numeric_from=99)


def table2_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    """Table II computed beside the printed values.

    Parameters
    ----------
    rows : sequence of mapping
        The wide rows of ``table2.csv``.
    """
    head = (
        "loop",
        "ω_z paper",
        "ω_z computed (rad/s)",
        "Δ ω_z",
        "K_p paper",
        "K_p computed",
        "Δ K_p",
        "K_i paper",
        "K_i computed",
        "Δ K_i",
        "ω_c paper (rad/s)",
        "ω_c computed",
        "Δ ω_c",
    )
    body = tuple(
        cells(
            r["loop"],
            f"{r['w_z_paper']} = {number(r['w_z_paper_rad_s'], '.5g')} rad/s",
            number(r["w_z_rad_s"], ".5g"),
            _pct(r["w_z_rel_diff"]),
            number(r["K_p_paper"], ".5g"),
            number(r["K_p"], ".5g"),
            _pct(r["K_p_rel_diff"]),
            number(r["K_i_paper"], ".5g"),
            number(r["K_i"], ".5g"),
            _pct(r["K_i_rel_diff"]),
            number(r["w_c_paper"], ".5g"),
            number(r["w_c_rad_s"], ".5g"),
            _pct(r["w_c_rel_diff"]),
        )
        for r in rows
    )
    return Table(head, body)


def tracking_table(tracking: Mapping[str, Mapping[str, Any]]) -> Table:
    """The tracking figures of merit, one row per controller.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    """
    head = (
        "controller",
        "rise 10-90 % (ms)",
        "overshoot (%)",
        "settling ±1 % (ms)",
        "dip 20 N m (rad/s)",
        "rebound (rad/s)",
        "recovery (ms)",
        "dip 30 N m (rad/s)",
        "rebound (rad/s)",
        "recovery (ms)",
        f"{FIGURE_LABELS['peak_i_q_{i}_A'].format(i='1 / 2')}",
        f"{FIGURE_LABELS['peak_v_{i}_V'].format(i='1 / 2')}",
        "RMS i_d (A)",
    )
    body = tuple(
        cells(
            n,
            f"{1e3 * r['rise_time_s']:.1f}",
            f"{r['overshoot_pct']:.1f}",
            _ms(r["settling_time_s"]),
            number(r.get("dip_1_rad_s"), ".3f"),
            number(r.get("rebound_1_rad_s"), ".3f"),
            _ms(r.get("recovery_1_s")),
            number(r.get("dip_2_rad_s"), ".3f"),
            number(r.get("rebound_2_rad_s"), ".3f"),
            _ms(r.get("recovery_2_s")),
            f"{number(r.get('peak_i_q_1_A'), '.2f')} / {number(r.get('peak_i_q_2_A'), '.2f')}",
            f"{number(r.get('peak_v_1_V'), '.1f')} / {number(r.get('peak_v_2_V'), '.1f')}",
            number(r["rms_i_d_A"], ".4f"),
        )
        for n, r in tracking.items()
    )
    return Table(head, body)


def build_document(
    meta: Mapping[str, Any],
    table2: Sequence[Mapping[str, Any]],
    claims: Sequence[ClaimResult],
    tracking: Mapping[str, Mapping[str, Any]] | None = None,
    stages: Mapping[str, float] | None = None,
) -> Document:
    """The report's content from the pipeline's results (module docstring).

    Parameters
    ----------
    meta : mapping
        The content of ``run.json`` (version, settings ...); ``meta["quick"]`` marks a quick
        run.
    table2 : sequence of mapping
        The wide rows of ``table2.csv``.
    claims : sequence of ClaimResult
        Every claim with its verdict.
    tracking : mapping, optional
        The tracking rows by controller.
    stages : mapping, optional
        Wall time of each stage (s).
    """
    notes: list[Block] = []
    if meta.get("quick"):
        notes.append(
            Paragraph(
                (
                    "This is a ",
                    Styled("quick", "strong"),
                    " run (smoke test): 8 frequencies per sweep, short windows and settling; "
                    "the numbers are rough and some verdicts may differ from the full run.",
                ),
                style="note",
            )
        )
    run: list[Block] = [settings_table(meta)]
    if stages:
        run.append(
            Table(
                ("stage", "wall time (s)"), tuple(cells(k, f"{v:.1f}") for k, v in stages.items())
            )
        )
    fig_blocks: list[Block] = []
    if tracking:
        fig_blocks += [
            Paragraph(
                (
                    "Tracking figures of merit (definitions: ",
                    file_link(layout.TRACKING_METRICS_JSON),
                    "):",
                )
            ),
            tracking_table(tracking),
        ]
    table2_text = (
        "IMC design of section III (pmsmlab.control.pi_design.design_imc) from the Table I "
        "parameters; Δ = computed/printed − 1. Data: ",
        file_link(layout.TABLE2_CSV),
        ".",
    )
    study = StudyReport(
        title=TITLE,
        intro=(
            "Every experiment of the paper with its defaults: the Table I motor, switched SVM "
            "at 1 kHz, the PI-1, PI-2, MPC-1 and MPC-2 presets. All settings are in ",
            file_link(layout.RUN_JSON),
            ".",
        ),
        claims=tuple(claims),
        sections=(
            Section("run", ("What was run",), run),
            Section(
                "table2",
                ("Table II: PI design, computed against the paper",),
                [Paragraph(table2_text), table2_table(table2)],
            ),
            Section("figures", ("Figures",), [*fig_blocks, *figures(meta)]),
        ),
        files=tuple(DataFile(p, what) for p, what in FILES),
        notes=tuple(notes),
        claims_title="Claims: the paper's statements against the measurements",
        claims_intro=(
            "Each verdict is computed from the measured tables by the criterion in its row "
            "(pmsmlab/report/claims/; constants in ",
            file_link(layout.CLAIMS_JSON),
            "). ",
            Styled("Not comparable", "em"),
            ": the data needed were not in this run.",
        ),
        files_note=(
            "Every file written is listed in ",
            file_link(layout.RUN_JSON),
            " (key ",
            Styled("files", "code"),
            ").",
        ),
    )
    return build_study(study)
