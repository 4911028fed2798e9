"""What the reproduction report says: :func:`build_document` gathers what
:func:`pmsmlab.report.reproduce.reproduce` measured into a :class:`~.document.Document`, in
this order:

1. what was run: version, date, command, settings, stage times;
2. Table II as computed against the paper's printed values, with the relative difference;
3. every figure with a caption naming the paper's figure (PNG shown, SVG and data linked);
4. the claims table: the paper's words, this project's numbers, the verdict and a one-line
   reason; rows that do not hold link to their evidence;
5. the evidence: the rows of the measured tables behind each "does not hold", with the
   figures and files the claim cites and the notes of its check;
6. the data files.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pmsmlab.report import claims as cl
from pmsmlab.report import layout
from pmsmlab.report.document import (
    Block,
    BulletList,
    Document,
    Figure,
    Inline,
    Link,
    Paragraph,
    Section,
    Styled,
    Table,
    file_link,
)

TITLE = ("Reproduction of Negri et al. (2018), ",
         Styled("Frequency Response Comparison of PI-Based and Cascade-Free MPC Field Oriented "
                "Control Using 1 kHz SVM Applied to a PMSM Drive", "em"))

_VCLASS = {cl.HOLDS: "v-holds", cl.FAILS: "v-fails", cl.NOT_COMPARABLE: "v-nc"}

_TRACK = ("speed reference step 0 → 10 rad/s at t = 0, load torque 20 N m from 1 s and 30 N m "
          "from 2 s; switched SVM at 1 kHz, V_dc = 540 V. Top to bottom: speed and reference, "
          "i_q and i_d (dashed), v_q and v_d (dashed), phase currents around the first load "
          "step (switching ripple).")

#: The data files the report lists, with what they hold.
FILES: tuple[tuple[Path, str], ...] = (
    (layout.RUN_JSON, "what was run: version, settings, executor, stage times, every file"),
    (layout.CLAIMS_CSV, "one row per statement of the paper with its verdict"),
    (layout.CLAIMS_JSON, "the same with the numbers and the criteria constants"),
    (layout.TABLE2_CSV, "Table II computed against the printed values"),
    (layout.TRACKING_METRICS, "tracking figures of merit (definitions in metrics.json)"),
    (layout.TRACKING_LOAD_STEPS, "per load step: dip, rebound past the reference, recovery, "
                                 "peaks"),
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
    return (f"{len(fs)} log-spaced frequencies {min(fs):g}-{max(fs):g} Hz" if fs
            else "no frequencies")


def figures(meta: Mapping[str, Any]) -> list[Figure]:
    """The report's figures in the paper's order, then the evidence figures.

    Parameters
    ----------
    meta : mapping
        The content of ``run.json`` (the sweep settings name the captions' numbers).

    Returns
    -------
    list of Figure
    """
    sw = meta.get("sweeps", {})
    st, bo = sw.get("stiffness", {}), sw.get("bode", {})
    tr = layout.TRACKING_DIR
    return [
        Figure("fig2", layout.FIG2, "PI-1 reference tracking with load torque steps: " + _TRACK,
               "Fig. 2", (tr / "pi-1.csv", layout.TRACKING_METRICS)),
        Figure("fig3", layout.FIG3, "PI-2 reference tracking with load torque steps: " + _TRACK,
               "Fig. 3", (tr / "pi-2.csv", layout.TRACKING_METRICS)),
        Figure("fig5", layout.FIG5, "MPC reference tracking with load torque steps (MPC-1; "
               "MPC-2 is identical here, the reference being constant after t = 0): " + _TRACK,
               "Fig. 5", (tr / "mpc-1.csv", layout.TRACKING_METRICS)),
        Figure("overlay", layout.TRACKING_OVERLAY, "PI-1, PI-2 and MPC-1 overlaid (the three "
               "runs of Figs. 2, 3 and 5 on one set of axes).", "Figs. 2, 3, 5",
               (layout.TRACKING_METRICS, layout.TRACKING_LOAD_STEPS)),
        Figure("fig6", layout.FIG6, f"AC torque sweep procedure with PI-1 at 10 Hz: "
               f"{st.get('amplitude', 5):g} N m sine on {st.get('T_L', 20):g} N m at "
               f"{st.get('w_m', 10):g} rad/s; speed, load torque, voltages; the estimation "
               "window starts at the dotted line.", "Fig. 6",
               (layout.csv_of(layout.FIG6), layout.STIFFNESS_TRACES_CSV)),
        Figure("fig7", layout.FIG7, "AC torque sweep procedure with MPC-1 at 10 Hz (same test "
               "as Fig. 6).", "Fig. 7", (layout.csv_of(layout.FIG7),
                                         layout.STIFFNESS_TRACES_CSV)),
        Figure("fig8", layout.FIG8, f"Dynamic stiffness of MPC-1, PI-1 and PI-2 ({_band(st)}): "
               "measured (hollow markers) and the sampled-data linear prediction (dashed); "
               "dotted: the bare inertia |jωJ + B_m|; circled: points where measurement and "
               "prediction part by more than 0.5 dB / 5°.", "Fig. 8", (layout.STIFFNESS_CSV,)),
        Figure("fig9", layout.FIG9, f"AC reference sweep procedure with MPC-1 at 15 Hz: "
               f"ω_ref = {bo.get('w_m', 5):g} ± {bo.get('amplitude', 1):g} rad/s on "
               f"{bo.get('T_L', 20):g} N m (the paper's caption says 15 Hz, its text 10 Hz; "
               "the caption is followed).", "Fig. 9",
               (layout.csv_of(layout.FIG9), layout.BODE_TRACES_CSV)),
        Figure("fig10", layout.FIG10, "AC reference sweep procedure with PI-1 at 15 Hz (same "
               "test as Fig. 9).", "Fig. 10",
               (layout.csv_of(layout.FIG10), layout.BODE_TRACES_CSV)),
        Figure("fig11", layout.FIG11, f"Closed-loop speed response ω_m/ω_ref of MPC-1, MPC-2, "
               f"PI-1 and PI-2 ({_band(bo)}): gain (top, the paper's Fig. 11) and phase "
               "(bottom, Fig. 12); measured as hollow markers, linear prediction dashed; "
               "dotted: −3 dB.", "Figs. 11, 12", (layout.BODE_CSV,)),
        Figure("peak", layout.PEAK_FIGURE, "Evidence for claim C18: PI-1's closed-loop gain "
               "measured at two amplitudes, the sampled-data linear prediction, the "
               "continuous-time loop of the paper's design with an ideal current loop, and "
               "the two changes that would give the paper's 7.88 dB.", "",
               (layout.PEAK_CSV, layout.PEAK_JSON, layout.AMPLITUDE_CSV)),
        Figure("highspeed", layout.HIGH_SPEED_FIGURE, "Evidence for claim C24: PI-1's "
               "reference sweep at a 10 rad/s operating point between 10 and 25 Hz.", "",
               (layout.HIGH_SPEED_CSV,)),
    ]


# ---------------------------------------------------------------- tables
def _num(x: Any, spec: str = ".5g") -> str:
    if isinstance(x, int | float) and not isinstance(x, bool):
        return "nan" if not math.isfinite(x) else format(x, spec)
    return "" if x is None else str(x)


def _pct(x: Any) -> str:
    return "" if not isinstance(x, int | float) or not math.isfinite(x) else f"{100 * x:+.3f} %"


def _ms(x: Any) -> str:
    return f"{1e3 * x:.0f}" if isinstance(x, float) and math.isfinite(x) else "not recovered"


def _cells(*texts: str) -> tuple[Inline, ...]:
    return tuple((t,) for t in texts)


def settings_table(meta: Mapping[str, Any]) -> Table:
    """The "what was run" table.

    Parameters
    ----------
    meta : mapping
        The content of ``run.json``.

    Returns
    -------
    Table
    """
    m, inv = meta.get("motor", {}), meta.get("inverter", {})
    rows = [
        ("pmsmlab", f"{meta.get('pmsmlab_version')}"
                    + (f" (git {meta['git']})" if meta.get("git") else "")),
        ("started", str(meta.get("started"))),
        ("command", " ".join(meta["command"]) if meta.get("command") else "(Python API)"),
        ("resolution", "QUICK (smoke test: 8 frequencies, short windows; numbers rough)"
         if meta.get("quick") else "full"),
        ("executor", f"{meta.get('executor')} (workers: {meta.get('workers') or 'all cores'}, "
                     f"{meta.get('cpu_count')} cores); cache: {meta.get('cache_dir') or 'off'}"),
        ("motor (Table I)", ", ".join(f"{k} = {v:g}" for k, v in m.items()
                                      if isinstance(v, int | float))),
        ("inverter", ", ".join(f"{k} = {v}" for k, v in inv.items())
         + f"; modulation {meta.get('simulation', {}).get('modulation')}"),
        ("controllers", meta.get("controllers", {}).get("controller_options", "")),
    ]
    for name, label in (("stiffness", "stiffness sweep"), ("bode", "reference sweep"),
                        ("pi1_amplitude_check", "PI-1 amplitude check"),
                        ("pi1_high_speed", "PI-1 at higher speed")):
        s = meta.get("sweeps", {}).get(name)
        if s:
            fs = s["frequencies"]
            unit = "N m" if s["kind"] == "stiffness" else "rad/s"
            rows.append((label, f"{len(fs)} frequencies {min(fs):.3g}-{max(fs):.3g} Hz, "
                                f"amplitude {s['amplitude']:g} {unit}, {s['w_m']:g} rad/s, "
                                f"{s['T_L']:g} N m; window >= {s['window_periods']} periods "
                                f"and >= {s['window_min']:g} s; settling <= "
                                f"{s['settle_max']:g} s"))
    rows.append(("software", ", ".join(f"{k} {v}" for k, v in meta.get("versions", {}).items())))
    rows.append(("failed sweep points", str(meta.get("failed_points", 0))))
    return Table(("setting", "value"), tuple(_cells(*r) for r in rows), numeric_from=99)


def table2_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    """Table II computed beside the printed values.

    Parameters
    ----------
    rows : sequence of mapping
        The wide rows of ``table2.csv``.

    Returns
    -------
    Table
    """
    head = ("loop", "ω_z paper", "ω_z computed (rad/s)", "Δ ω_z", "K_p paper", "K_p computed",
            "Δ K_p", "K_i paper", "K_i computed", "Δ K_i", "ω_c paper (rad/s)", "ω_c computed",
            "Δ ω_c")
    body = tuple(_cells(
        r["loop"], f"{r['w_z_paper']} = {_num(r['w_z_paper_rad_s'])} rad/s",
        _num(r["w_z_rad_s"]), _pct(r["w_z_rel_diff"]), _num(r["K_p_paper"]), _num(r["K_p"]),
        _pct(r["K_p_rel_diff"]), _num(r["K_i_paper"]), _num(r["K_i"]), _pct(r["K_i_rel_diff"]),
        _num(r["w_c_paper"]), _num(r["w_c_rad_s"]), _pct(r["w_c_rel_diff"])) for r in rows)
    return Table(head, body)


def tracking_table(tracking: Mapping[str, Mapping[str, Any]]) -> Table:
    """The tracking figures of merit, one row per controller.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.

    Returns
    -------
    Table
    """
    head = ("controller", "rise 10-90 % (ms)", "overshoot (%)", "settling ±1 % (ms)",
            "dip 20 N m (rad/s)", "rebound (rad/s)", "recovery (ms)", "dip 30 N m (rad/s)",
            "rebound (rad/s)", "recovery (ms)", "peak i_q at steps (A)", "peak |v| at steps (V)",
            "RMS i_d (A)")
    body = tuple(_cells(
        n, f"{1e3 * r['rise_time_s']:.1f}", f"{r['overshoot_pct']:.1f}",
        _ms(r["settling_time_s"]),
        _num(r.get("dip_1_rad_s"), ".3f"), _num(r.get("rebound_1_rad_s"), ".3f"),
        _ms(r.get("recovery_1_s")),
        _num(r.get("dip_2_rad_s"), ".3f"), _num(r.get("rebound_2_rad_s"), ".3f"),
        _ms(r.get("recovery_2_s")),
        f"{_num(r.get('peak_i_q_1_A'), '.2f')} / {_num(r.get('peak_i_q_2_A'), '.2f')}",
        f"{_num(r.get('peak_v_1_V'), '.1f')} / {_num(r.get('peak_v_2_V'), '.1f')}",
        _num(r["rms_i_d_A"], ".4f")) for n, r in tracking.items())
    return Table(head, body)


def rows_table(rows: Sequence[Mapping[str, Any]]) -> Table:
    """Any rows (dicts) as a table, the columns in order of first appearance.

    Parameters
    ----------
    rows : sequence of mapping
        E.g. a verdict's evidence rows.

    Returns
    -------
    Table
    """
    cols = list(dict.fromkeys(k for r in rows for k in r))
    return Table(tuple(cols), tuple(_cells(*(_num(r.get(c), ".4g") for c in cols))
                                    for r in rows))


def claims_table(results: Sequence[cl.ClaimResult]) -> Table:
    """The claims table: one row per statement with its verdict.

    Parameters
    ----------
    results : sequence of ClaimResult
        The verdicts.

    Returns
    -------
    Table
    """
    rows = []
    for r in results:
        c, v = r.claim, r.verdict
        reason: Inline = (v.reason,)
        if v.verdict != cl.HOLDS:
            reason += (" ", Link("evidence", anchor=f"evidence-{c.slug}"))
        rows.append(((c.id,), (c.statement, " ", Styled(f"({c.figures}, sec. {c.section})",
                                                        "small")),
                     (Styled(f"“{c.quote}”", "quote"),), (c.criterion,), (v.measured,),
                     (Styled(v.verdict, _VCLASS[v.verdict]),), reason))
    return Table(("#", "statement", "the paper's words", "criterion", "measured", "verdict",
                  "reason"), tuple(rows), id="claims-table", numeric_from=99)


# ---------------------------------------------------------------- sections
def _evidence(results: Sequence[cl.ClaimResult], figs: Sequence[Figure]) -> list[Block]:
    by_png = {f.png: f for f in figs}
    shown = [r for r in results if r.verdict.verdict != cl.HOLDS]
    if not shown:
        return [Paragraph(("Every statement holds.",))]
    out: list[Block] = []
    for r in shown:
        c, v = r.claim, r.verdict
        blocks: list[Block] = [Paragraph((v.reason + ".",))]
        links = [file_link(p) for p in c.artifacts]
        cited = [by_png[p] for p in c.artifacts if p in by_png]
        if links:
            fig_links: list[Link | str] = [Link(f.paper or f.key, anchor=f"fig-{f.key}")
                                           for f in cited]
            parts: list[Link | str] = ["Files: ", *_join(links), "; figures: ",
                                       *(_join(fig_links) if fig_links else ["none"]), "."]
            blocks.append(Paragraph(tuple(parts)))
        if v.evidence_rows:
            blocks.append(Paragraph(("Rows of ", Styled(v.evidence_table, "code"),
                                     " behind the verdict:")))
            blocks.append(rows_table(v.evidence_rows))
        notes = c.notes(v)
        if notes:
            blocks.append(BulletList(tuple((n,) for n in notes)))
        out.append(Section(f"evidence-{c.slug}", (f"{c.id}: {c.statement} — ",
                                                  Styled(v.verdict, _VCLASS[v.verdict])),
                           blocks, level=3))
    return out


def _join(parts: Sequence[Link | str], sep: str = ", ") -> list[Link | str]:
    out: list[Link | str] = []
    for i, p in enumerate(parts):
        out += [sep, p] if i else [p]
    return out


def build_document(meta: Mapping[str, Any], table2: Sequence[Mapping[str, Any]],
                   claims: Sequence[cl.ClaimResult],
                   tracking: Mapping[str, Mapping[str, Any]] | None = None,
                   stages: Mapping[str, float] | None = None) -> Document:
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

    Returns
    -------
    Document
    """
    n = cl.counts(claims)
    intro: list[Block] = [Paragraph((
        f"{len(claims)} statements of the paper checked: ",
        Styled(f"{n[cl.HOLDS]} hold", "v-holds"), ", ",
        Styled(f"{n[cl.FAILS]} do not hold", "v-fails"), ", ",
        Styled(f"{n[cl.NOT_COMPARABLE]} not comparable", "v-nc"), " (",
        Link("claims table", anchor="claims"), ")."))]
    if meta.get("quick"):
        intro.append(Paragraph(("This is a ", Styled("quick", "strong"), " run (smoke test): "
                                "8 frequencies per sweep, short windows and settling; the "
                                "numbers are rough and some verdicts may differ from the full "
                                "run.",), style="note"))
    run: list[Block] = [
        Paragraph(("Every experiment of the paper with its defaults (model.md): the Table I "
                   "motor, switched SVM at 1 kHz, the PI-1, PI-2, MPC-1 and MPC-2 presets. All "
                   "settings are in ", file_link(layout.RUN_JSON), ".")),
        settings_table(meta)]
    if stages:
        run.append(Table(("stage", "wall time (s)"),
                         tuple(_cells(k, f"{v:.1f}") for k, v in stages.items())))
    figs = figures(meta)
    fig_blocks: list[Block] = []
    if tracking:
        fig_blocks += [Paragraph(("Tracking figures of merit (definitions: ",
                                  file_link(layout.TRACKING_METRICS_JSON), "):")),
                       tracking_table(tracking)]
    fig_blocks += figs
    sections = [
        Section("run", ("1. What was run",), run),
        Section("table2", ("2. Table II: PI design, computed against the paper",), [
            Paragraph(("IMC design of section III (pmsmlab.control.pi_design.design_imc) from "
                       "the Table I parameters; Δ = computed/printed − 1. Data: ",
                       file_link(layout.TABLE2_CSV), ".")),
            table2_table(table2)]),
        Section("figures", ("3. Figures",), fig_blocks),
        Section("claims", ("4. Claims: the paper's statements against the measurements",), [
            Paragraph(("Each verdict is computed from the measured tables by the criterion in "
                       "its row (pmsmlab/report/claims/; constants in ",
                       file_link(layout.CLAIMS_JSON), "). ", Styled("Not comparable", "em"),
                       ": the data needed were not in this run.")),
            claims_table(claims)]),
        Section("evidence", ("5. Evidence",), _evidence(claims, figs)),
        Section("files", ("6. Data files",), [
            BulletList(tuple((file_link(p), f": {what}") for p, what in FILES)),
            Paragraph(("Every file written is listed in ", file_link(layout.RUN_JSON),
                       " (key ", Styled("files", "code"), ")."), style="small")]),
    ]
    return Document(TITLE, intro, sections)
