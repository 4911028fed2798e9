"""The reproduction report as one self-contained HTML page and as Markdown.

:func:`build_document` gathers what :func:`pmsmlab.report.reproduce.reproduce` measured into
a :class:`Document`; :func:`render_html` and :func:`render_markdown` turn it into text with
the same content, in this order:

1. what was run: version, date, command, settings, stage times;
2. Table II as computed against the paper's printed values, with the relative difference;
3. every figure with a caption naming the paper's figure (PNG shown, SVG linked, data CSV
   linked);
4. the claims table: the paper's words, this project's numbers, the verdict and a one-line
   reason; rows that do not hold link to their evidence;
5. the evidence: the rows of the measured tables behind each "does not hold", with the
   figure and CSV, and the analysis of PI-1's closed-loop peak;
6. the data files.

The HTML page needs no network: the style sheet is inline, there is no script, and images
are relative links to the PNG files beside it (``DIR/...``), so the folder can be moved or
zipped as a whole.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from pmsmlab.report import claims as cl


@dataclass(frozen=True)
class FigureEntry:
    """One figure of the report.

    Attributes
    ----------
    key : str
        Anchor (``fig-<key>``).
    png : str
        Path of the PNG, relative to the report.
    caption : str
        The caption; names the paper's figure.
    paper : str
        The paper's figure number(s) (``"Fig. 8"``), ``""`` if none.
    data : tuple of str
        Relative paths of the data files behind it.
    """

    key: str
    png: str
    caption: str
    paper: str = ""
    data: tuple[str, ...] = ()

    @property
    def svg(self) -> str:
        """The SVG beside the PNG."""
        return self.png[:-4] + ".svg" if self.png.endswith(".png") else self.png


@dataclass
class Document:
    """Everything the report shows (module docstring)."""

    meta: dict
    table2: list[dict]
    figures: list[FigureEntry]
    claims: list[cl.ClaimResult]
    artifacts: dict[str, str]
    peak: dict | None = None
    tracking: dict[str, dict] | None = None
    quick: bool = False
    files: list[tuple[str, str]] = field(default_factory=list)


def build_document(meta: dict, table2: list[dict], claims: list[cl.ClaimResult],
                   artifacts: dict[str, str], peak: dict | None = None,
                   tracking: dict[str, dict] | None = None, quick: bool = False) -> Document:
    """The report's content from the pipeline's results.

    Parameters
    ----------
    meta : dict
        The content of ``run.json`` (version, settings ...).
    table2 : list of dict
        The wide rows of ``table2.csv``.
    claims : list of ClaimResult
        Every claim with its verdict.
    artifacts : dict
        Artifact keys → paths relative to the report (see
        :func:`pmsmlab.report.reproduce._artifacts`).
    peak : dict, optional
        The PI-1 peak analysis (``evidence/pi1_peak.json``).
    tracking : dict, optional
        The tracking rows by controller.
    quick : bool
        The run was ``--quick`` (the report says so).
    """
    a = artifacts
    sw = meta.get("sweeps", {})
    st, bo = sw.get("stiffness", {}), sw.get("bode", {})

    def band(s: Mapping) -> str:
        fs = s.get("frequencies") or []
        return (f"{len(fs)} log-spaced frequencies {min(fs):g}-{max(fs):g} Hz" if fs
                else "no frequencies")
    track = ("speed reference step 0 → 10 rad/s at t = 0, load torque 20 N m from 1 s and "
             "30 N m from 2 s; switched SVM at 1 kHz, V_dc = 540 V. Top to bottom: speed and "
             "reference, i_q and i_d (dashed), v_q and v_d (dashed), phase currents around the "
             "first load step (switching ripple).")
    figs = [
        FigureEntry("fig2", a["fig2"], "PI-1 reference tracking with load torque steps: "
                    + track, "Fig. 2", ("tracking/pi-1.csv", a["tracking_metrics"])),
        FigureEntry("fig3", a["fig3"], "PI-2 reference tracking with load torque steps: "
                    + track, "Fig. 3", ("tracking/pi-2.csv", a["tracking_metrics"])),
        FigureEntry("fig5", a["fig5"], "MPC reference tracking with load torque steps (MPC-1; "
                    "MPC-2 is identical here, the reference being constant after t = 0): "
                    + track, "Fig. 5", ("tracking/mpc-1.csv", a["tracking_metrics"])),
        FigureEntry("overlay", a["tracking_overlay"], "PI-1, PI-2 and MPC-1 overlaid (the "
                    "three runs of Figs. 2, 3 and 5 on one set of axes).", "Figs. 2, 3, 5",
                    (a["tracking_metrics"], a["tracking_load_steps"])),
        FigureEntry("fig6", a["fig6"], f"AC torque sweep procedure with PI-1 at 10 Hz: "
                    f"{st.get('amplitude', 5):g} N m sine on {st.get('T_L', 20):g} N m at "
                    f"{st.get('w_m', 10):g} rad/s; speed, load torque, voltages; the "
                    "estimation window starts at the dotted line.", "Fig. 6",
                    (a["fig6"][:-4] + ".csv", a["stiffness_traces_csv"])),
        FigureEntry("fig7", a["fig7"], "AC torque sweep procedure with MPC-1 at 10 Hz (same "
                    "test as Fig. 6).", "Fig. 7",
                    (a["fig7"][:-4] + ".csv", a["stiffness_traces_csv"])),
        FigureEntry("fig8", a["fig8"], f"Dynamic stiffness of MPC-1, PI-1 and PI-2 ({band(st)}"
                    "): measured (hollow markers) and the sampled-data linear prediction "
                    "(dashed); dotted: the bare inertia |jωJ + B_m|; circled: points where "
                    "measurement and prediction part by more than 0.5 dB / 5°.", "Fig. 8",
                    (a["stiffness_csv"],)),
        FigureEntry("fig9", a["fig9"], f"AC reference sweep procedure with MPC-1 at 15 Hz: "
                    f"ω_ref = {bo.get('w_m', 5):g} ± {bo.get('amplitude', 1):g} rad/s on "
                    f"{bo.get('T_L', 20):g} N m (the paper's caption says 15 Hz, its text "
                    "10 Hz; the caption is followed).", "Fig. 9",
                    (a["fig9"][:-4] + ".csv", a["bode_traces_csv"])),
        FigureEntry("fig10", a["fig10"], "AC reference sweep procedure with PI-1 at 15 Hz "
                    "(same test as Fig. 9).", "Fig. 10",
                    (a["fig10"][:-4] + ".csv", a["bode_traces_csv"])),
        FigureEntry("fig11", a["fig11"], f"Closed-loop speed response ω_m/ω_ref of MPC-1, "
                    f"MPC-2, PI-1 and PI-2 ({band(bo)}): gain (top, the paper's Fig. 11) "
                    "and phase (bottom, Fig. 12); measured as hollow markers, linear "
                    "prediction dashed; dotted: −3 dB.", "Figs. 11, 12", (a["bode_csv"],)),
        FigureEntry("peak", a["peak_figure"], "Evidence for claim C18: PI-1's closed-loop "
                    "gain measured at two amplitudes, the sampled-data linear prediction, the "
                    "continuous-time loop of the paper's design with an ideal current loop, "
                    "and the two changes that would give the paper's 7.88 dB.", "",
                    (a["peak_csv"], a["peak_json"], a["amplitude_csv"])),
        FigureEntry("highspeed", a["high_speed_figure"], "Evidence for claim C24: PI-1's "
                    "reference sweep at a 10 rad/s operating point between 10 and 25 Hz.", "",
                    (a["high_speed_csv"],)),
    ]
    files = [
        ("run.json", "what was run: version, settings, executor, stage times, every file"),
        ("claims.csv", "one row per statement of the paper with its verdict"),
        ("claims.json", "the same with the numbers and the criteria constants"),
        ("table2.csv", "Table II computed against the printed values"),
        (a["tracking_metrics"], "tracking figures of merit (definitions in metrics.json)"),
        (a["tracking_load_steps"], "per load step: dip, rebound past the reference, "
                                   "recovery, peaks"),
        (a["stiffness_csv"], "stiffness sweep, measured beside predicted"),
        (a["bode_csv"], "reference sweep, measured beside predicted"),
        (a["stiffness_traces_csv"], "the 10 Hz stiffness trace points"),
        (a["bode_traces_csv"], "the 15 Hz Bode trace points"),
        (a["peak_json"], "the PI-1 peak analysis"),
        (a["amplitude_csv"], "PI-1 at 5 rad/s amplitude around its peak"),
        (a["high_speed_csv"], "PI-1 at 10 rad/s operating point, 10-25 Hz"),
    ]
    return Document(meta=meta, table2=table2, figures=figs, claims=claims, artifacts=a,
                    peak=peak, tracking=tracking, quick=quick, files=files)


# ---------------------------------------------------------------- shared content
def _settings_rows(meta: Mapping) -> list[tuple[str, str]]:
    m, inv = meta.get("motor", {}), meta.get("inverter", {})
    sw = meta.get("sweeps", {})
    rows = [
        ("pmsmlab", f"{meta.get('pmsmlab_version')}"
                    + (f" (git {meta['git']})" if meta.get("git") else "")),
        ("started", str(meta.get("started"))),
        ("command", " ".join(meta["command"]) if meta.get("command") else "(Python API)"),
        ("resolution", "QUICK (smoke test: 8 frequencies, short windows; numbers rough)"
         if meta.get("quick") else "full"),
        ("executor", f"{meta.get('executor')} (workers: {meta.get('workers') or 'all cores'}"
                     f", {meta.get('cpu_count')} cores); cache: "
                     f"{meta.get('cache_dir') or 'off'}"),
        ("motor (Table I)", ", ".join(f"{k} = {v:g}" for k, v in m.items()
                                      if isinstance(v, int | float))),
        ("inverter", ", ".join(f"{k} = {v}" for k, v in inv.items())
         + f"; modulation {meta.get('simulation', {}).get('modulation')}"),
        ("controllers", meta.get("controllers", {}).get("controller_options", "")),
    ]
    for name, label in (("stiffness", "stiffness sweep"), ("bode", "reference sweep"),
                        ("pi1_amplitude_check", "PI-1 amplitude check"),
                        ("pi1_high_speed", "PI-1 at higher speed")):
        s = sw.get(name)
        if not s:
            continue
        fs = s["frequencies"]
        unit = "N m" if s["kind"] == "stiffness" else "rad/s"
        rows.append((label, f"{len(fs)} frequencies {min(fs):.3g}-{max(fs):.3g} Hz, "
                            f"amplitude {s['amplitude']:g} {unit}, {s['w_m']:g} rad/s, "
                            f"{s['T_L']:g} N m; window >= {s['window_periods']} periods and "
                            f">= {s['window_min']:g} s; settling <= {s['settle_max']:g} s"))
    v = meta.get("versions", {})
    rows.append(("software", ", ".join(f"{k} {val}" for k, val in v.items())))
    rows.append(("failed sweep points", str(meta.get("failed_points", 0))))
    return rows


def _pct(x: Any) -> str:
    return "" if not isinstance(x, int | float) or not math.isfinite(x) else f"{100 * x:+.3f} %"


def _num(x: Any, spec: str = ".5g") -> str:
    if isinstance(x, int | float) and not isinstance(x, bool):
        return "nan" if not math.isfinite(x) else format(x, spec)
    return "" if x is None else str(x)


def _table2_rows(rows: Sequence[Mapping]) -> tuple[list[str], list[list[str]]]:
    head = ["loop", "ω_z paper", "ω_z computed (rad/s)", "Δ ω_z", "K_p paper", "K_p computed",
            "Δ K_p", "K_i paper", "K_i computed", "Δ K_i", "ω_c paper (rad/s)",
            "ω_c computed", "Δ ω_c"]
    body = [[r["loop"], f"{r['w_z_paper']} = {_num(r['w_z_paper_rad_s'])} rad/s",
             _num(r["w_z_rad_s"]), _pct(r["w_z_rel_diff"]), _num(r["K_p_paper"]),
             _num(r["K_p"]), _pct(r["K_p_rel_diff"]), _num(r["K_i_paper"]), _num(r["K_i"]),
             _pct(r["K_i_rel_diff"]), _num(r["w_c_paper"]), _num(r["w_c_rad_s"]),
             _pct(r["w_c_rel_diff"])] for r in rows]
    return head, body


def _tracking_rows(tracking: Mapping[str, Mapping]) -> tuple[list[str], list[list[str]]]:
    head = ["controller", "rise 10-90 % (ms)", "overshoot (%)", "settling ±1 % (ms)",
            "dip 20 N m (rad/s)", "rebound (rad/s)", "recovery (ms)", "dip 30 N m (rad/s)",
            "rebound (rad/s)", "recovery (ms)", "peak i_q at steps (A)", "peak |v| at steps (V)",
            "RMS i_d (A)"]

    def ms(x: Any) -> str:
        return "not recovered" if not (isinstance(x, float) and math.isfinite(x)) \
            else f"{1e3 * x:.0f}"
    body = []
    for n, r in tracking.items():
        body.append([n, f"{1e3 * r['rise_time_s']:.1f}", f"{r['overshoot_pct']:.1f}",
                     ms(r["settling_time_s"]),
                     _num(r.get("dip_1_rad_s"), ".3f"), _num(r.get("rebound_1_rad_s"), ".3f"),
                     ms(r.get("recovery_1_s")),
                     _num(r.get("dip_2_rad_s"), ".3f"), _num(r.get("rebound_2_rad_s"), ".3f"),
                     ms(r.get("recovery_2_s")),
                     f"{_num(r.get('peak_i_q_1_A'), '.2f')} / {_num(r.get('peak_i_q_2_A'), '.2f')}",
                     f"{_num(r.get('peak_v_1_V'), '.1f')} / {_num(r.get('peak_v_2_V'), '.1f')}",
                     _num(r["rms_i_d_A"], ".4f")])
    return head, body


def _evidence_table(rows: Sequence[Mapping]) -> tuple[list[str], list[list[str]]]:
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols, [[_num(r.get(c), ".4g") for c in cols] for r in rows]


def _peak_lines(peak: Mapping) -> list[str]:
    lines = [
        f"Measured PI-1 peak: see the claims table; the sampled-data linear prediction "
        f"(600 frequencies) peaks at {peak['linear_peak_db']:.2f} dB at "
        f"{peak['linear_peak_hz']:.2f} Hz, and the measurement agrees with it (bode.csv, "
        "column delta_db).",
        f"Continuous time, the paper's design (K_p = ω_cω J/(1.5 k_e), ω_z = "
        f"{peak['w_z_factor']:g} B_m/J, ω_cω = {peak['w_cw']:g} rad/s) with an ideal current "
        f"loop ω_ci/(s + ω_ci), ω_ci = {peak['w_ci']:g} rad/s: peak {peak['ct_peak_db']:.2f} dB "
        f"at {peak['ct_peak_hz']:.2f} Hz (computed by pmsmlab.report.claims.peak_analysis).",
    ]
    if isinstance(peak.get("zero_factor_for_target"), float) and \
            math.isfinite(peak["zero_factor_for_target"]):
        lines.append(f"A {peak['target_db']:g} dB peak needs the speed zero at ω_z ≈ "
                     f"{peak['zero_factor_for_target']:.0f} B_m/J "
                     f"({peak['zero_factor_for_target'] / peak['w_z_factor']:.1f}× the "
                     f"paper's), other settings unchanged; that peak lies at "
                     f"{peak.get('zero_factor_peak_hz', math.nan):.1f} Hz, where the paper's "
                     "Fig. 10 shows PI-1 amplifying the 15 Hz reference,")
    if isinstance(peak.get("delay_for_target_s"), float) and \
            math.isfinite(peak["delay_for_target_s"]):
        lines.append(f"or {1e3 * peak['delay_for_target_s']:.1f} ms of extra pure delay in "
                     f"the speed loop (peak at {peak.get('delay_peak_hz', math.nan):.1f} Hz; "
                     "the model has no delay by default, and one period of computation delay "
                     "is 1 ms).")
    lim1 = peak.get("limiters_at_1_rad_s") or []
    lim5 = peak.get("limiters_at_check_amplitude") or []
    amps = peak.get("check_amplitude_rows") or []
    if amps:
        worst = max(abs(r["gain_db"] - r["predicted_gain_db"]) for r in amps
                    if isinstance(r["gain_db"], float) and math.isfinite(r["gain_db"]))
        lines.append(f"Limiters: {'none' if not lim1 else ', '.join(lim1)} at ±1 rad/s over "
                     f"the whole sweep; {'none' if not lim5 else ', '.join(lim5)} at the larger "
                     f"amplitude around the peak ({len(amps)} frequencies), where the gain "
                     f"stays within {worst:.2f} dB of the linear prediction: the saturation "
                     "does not explain the difference.")
    return lines


# ---------------------------------------------------------------- HTML
_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif;
max-width:1200px;margin:1.5em auto;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em;display:block;overflow-x:auto}
th,td{border:1px solid #ccc;padding:.25em .5em;vertical-align:top;text-align:left}
th{background:#f2f2f2}td.num{text-align:right;font-variant-numeric:tabular-nums}
figure{margin:1.2em 0;padding:.5em;border:1px solid #e4e4e4;background:#fafafa}
figure img{max-width:100%;height:auto}figcaption{font-size:.9em;margin-top:.4em}
.v-holds{background:#e3f4e1;color:#1b5e20;font-weight:600}
.v-fails{background:#fde2e0;color:#b71c1c;font-weight:600}
.v-nc{background:#eee;color:#555;font-weight:600}
blockquote{margin:0;font-style:italic;color:#333}
.small{font-size:.85em;color:#555}.quick{background:#fff3cd;padding:.5em;border:1px solid #e0c060}
code{background:#f4f4f4;padding:0 .2em}
"""


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _vclass(v: str) -> str:
    return {cl.HOLDS: "v-holds", cl.FAILS: "v-fails"}.get(v, "v-nc")


def _html_table(head: Sequence[str], body: Sequence[Sequence[str]], num_from: int = 1,
                raw: bool = False) -> str:
    out = ["<table>", "<tr>" + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>"]
    for row in body:
        cells = []
        for j, c in enumerate(row):
            cls = ' class="num"' if j >= num_from and _looks_numeric(c) else ""
            cells.append(f"<td{cls}>{c if raw else _e(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _looks_numeric(c: str) -> bool:
    t = c.replace("%", "").replace("+", "").replace("-", "").replace(".", "").replace(" ", "")
    return t.isdigit()


def _link(path: str, text: str | None = None) -> str:
    return f'<a href="{_e(path)}">{_e(text or path)}</a>'


def render_html(doc: Document, stages: Mapping[str, float] | None = None) -> str:
    """The report as one HTML page (module docstring)."""
    meta = doc.meta
    p: list[str] = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
                    '<meta name="viewport" content="width=device-width, initial-scale=1">',
                    "<title>pmsmlab: reproduction of Negri et al. 2018</title>",
                    f"<style>{_CSS}</style></head><body>"]
    p.append("<h1>Reproduction of Negri et al. (2018), <i>Frequency Response Comparison of "
             "PI-Based and Cascade-Free MPC Field Oriented Control Using 1 kHz SVM Applied to "
             "a PMSM Drive</i></h1>")
    n = cl.counts(doc.claims)
    p.append(f"<p>{len(doc.claims)} statements of the paper checked: <span class=\"v-holds\">"
             f"{n[cl.HOLDS]} hold</span>, <span class=\"v-fails\">{n[cl.FAILS]} do not hold"
             f"</span>, <span class=\"v-nc\">{n[cl.NOT_COMPARABLE]} not comparable</span> "
             f"(<a href=\"#claims\">claims table</a>).</p>")
    if doc.quick:
        p.append('<p class="quick">This is a <b>quick</b> run (smoke test): 8 frequencies per '
                 "sweep, short windows and settling; the numbers are rough and some verdicts "
                 "may differ from the full run.</p>")
    p.append("<nav><ol><li><a href=\"#run\">What was run</a></li><li><a href=\"#table2\">"
             "Table II</a></li><li><a href=\"#figures\">Figures</a></li><li><a "
             "href=\"#claims\">Claims</a></li><li><a href=\"#evidence\">Evidence</a></li>"
             "<li><a href=\"#files\">Files</a></li></ol></nav>")

    # 1. run
    p.append('<h2 id="run">1. What was run</h2>')
    p.append("<p>Every experiment of the paper with its defaults (model.md): the Table I "
             "motor, switched SVM at 1 kHz, the PI-1, PI-2, MPC-1 and MPC-2 presets. "
             "All settings are in " + _link("run.json") + ".</p>")
    p.append(_html_table(["setting", "value"], _settings_rows(meta), num_from=99))
    if stages:
        p.append(_html_table(["stage", "wall time (s)"],
                             [[k, f"{v:.1f}"] for k, v in stages.items()]))

    # 2. Table II
    p.append('<h2 id="table2">2. Table II: PI design, computed against the paper</h2>')
    p.append("<p>IMC design of section III (pmsmlab.control.pi_design.design_imc) from the "
             "Table I parameters; Δ = computed/printed − 1. Data: " + _link("table2.csv")
             + ".</p>")
    head, body = _table2_rows(doc.table2)
    p.append(_html_table(head, body))

    # 3. figures
    p.append('<h2 id="figures">3. Figures</h2>')
    if doc.tracking:
        head, body = _tracking_rows(doc.tracking)
        p.append("<p>Tracking figures of merit (definitions: "
                 + _link("tracking/metrics.json") + "):</p>")
        p.append(_html_table(head, body))
    for f in doc.figures:
        title = f"{f.paper}: " if f.paper else ""
        data = " ".join(_link(d) for d in f.data)
        p.append(f'<figure id="fig-{_e(f.key)}"><a href="{_e(f.svg)}"><img src="{_e(f.png)}" '
                 f'alt="{_e(title + f.caption)}" loading="lazy"></a>'
                 f"<figcaption><b>{_e(title or 'Evidence: ')}</b>{_e(f.caption)} "
                 f'<span class="small">[{_link(f.svg, "SVG")}; data: {data}]</span>'
                 "</figcaption></figure>")

    # 4. claims
    p.append('<h2 id="claims">4. Claims: the paper\'s statements against the measurements'
             "</h2>")
    p.append("<p>Each verdict is computed from the measured tables by the criterion in its "
             "row (pmsmlab/report/claims.py; constants in " + _link("claims.json")
             + "). <i>Not comparable</i>: the data needed were not in this run.</p>")
    rows = []
    for r in doc.claims:
        c, v = r.claim, r.verdict
        reason = _e(v.reason)
        if v.verdict != cl.HOLDS:
            reason += f' <a href="#evidence-{_e(c.slug)}">evidence</a>'
        rows.append([_e(c.id), f"{_e(c.statement)} <span class=\"small\">({_e(c.figures)}, "
                     f"sec. {_e(c.section)})</span>", f"<blockquote>“{_e(c.quote)}”"
                     "</blockquote>", _e(c.criterion), _e(v.measured),
                     f'<span class="{_vclass(v.verdict)}">{_e(v.verdict)}</span>', reason])
    p.append(_html_table(["#", "statement", "the paper's words", "criterion", "measured",
                          "verdict", "reason"], rows, num_from=99, raw=True)
             .replace("<table>", '<table id="claims-table">', 1))

    # 5. evidence
    p.append('<h2 id="evidence">5. Evidence</h2>')
    shown = [r for r in doc.claims if r.verdict.verdict != cl.HOLDS]
    if not shown:
        p.append("<p>Every statement holds.</p>")
    for r in shown:
        c, v = r.claim, r.verdict
        p.append(f'<h3 id="evidence-{_e(c.slug)}">{_e(c.id)}: {_e(c.statement)} — '
                 f'<span class="{_vclass(v.verdict)}">{_e(v.verdict)}</span></h3>')
        p.append(f"<p>{_e(v.reason)}.</p>")
        links = [_link(doc.artifacts[k]) for k in c.artifacts if k in doc.artifacts]
        figs = [f for f in doc.figures if f.png in {doc.artifacts.get(k) for k in c.artifacts}]
        if links:
            p.append("<p>Files: " + ", ".join(links) + "; figures: "
                     + (", ".join(f'<a href="#fig-{_e(f.key)}">{_e(f.paper or f.key)}</a>'
                                  for f in figs) or "none") + ".</p>")
        if v.evidence_rows:
            head, body = _evidence_table(v.evidence_rows)
            p.append(f"<p>Rows of <code>{_e(v.evidence_table)}</code> behind the verdict:</p>")
            p.append(_html_table(head, body))
        if c.slug == "pi1-peak" and doc.peak:
            p.append("<ul>" + "".join(f"<li>{_e(line)}</li>" for line in _peak_lines(doc.peak))
                     + "</ul>")
            p.append(f'<p>Figure: <a href="#fig-peak">PI-1 peak analysis</a> '
                     f"({_link(doc.artifacts['peak_figure'])}).</p>")

    # 6. files
    p.append('<h2 id="files">6. Data files</h2><ul>')
    for path, what in doc.files:
        p.append(f"<li>{_link(path)}: {_e(what)}</li>")
    p.append("</ul><p class=\"small\">Every file written is listed in "
             + _link("run.json") + " (key <code>files</code>).</p>")
    p.append("</body></html>")
    return "\n".join(p) + "\n"


# ---------------------------------------------------------------- Markdown
def _md_cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _md_table(head: Sequence[str], body: Sequence[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(_md_cell(h) for h in head) + " |",
             "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def render_markdown(doc: Document, stages: Mapping[str, float] | None = None) -> str:
    """The report as Markdown with the same content as :func:`render_html` (relative image
    links)."""
    n = cl.counts(doc.claims)
    p = ["# Reproduction of Negri et al. (2018), *Frequency Response Comparison of PI-Based "
         "and Cascade-Free MPC Field Oriented Control Using 1 kHz SVM Applied to a PMSM "
         "Drive*", "",
         f"{len(doc.claims)} statements of the paper checked: **{n[cl.HOLDS]} hold**, "
         f"**{n[cl.FAILS]} do not hold**, **{n[cl.NOT_COMPARABLE]} not comparable** "
         "([claims table](#4-claims)).", ""]
    if doc.quick:
        p += ["> **Quick run** (smoke test): 8 frequencies per sweep, short windows and "
              "settling; the numbers are rough and some verdicts may differ from the full run.",
              ""]
    p += ["## 1. What was run", "",
          "Every experiment of the paper with its defaults (model.md): the Table I motor, "
          "switched SVM at 1 kHz, the PI-1, PI-2, MPC-1 and MPC-2 presets. All settings are in "
          "[run.json](run.json).", "", _md_table(["setting", "value"],
                                                 _settings_rows(doc.meta)), ""]
    if stages:
        p += [_md_table(["stage", "wall time (s)"], [[k, f"{v:.1f}"] for k, v in stages.items()]),
              ""]
    head, body = _table2_rows(doc.table2)
    p += ["## 2. Table II", "", "IMC design of section III from the Table I parameters; "
          "Δ = computed/printed − 1. Data: [table2.csv](table2.csv).", "",
          _md_table(head, body), "", "## 3. Figures", ""]
    if doc.tracking:
        head, body = _tracking_rows(doc.tracking)
        p += ["Tracking figures of merit (definitions: "
              "[tracking/metrics.json](tracking/metrics.json)):", "", _md_table(head, body), ""]
    for f in doc.figures:
        title = f"{f.paper}:" if f.paper else "Evidence:"
        data = ", ".join(f"[{d}]({d})" for d in f.data)
        p += [f'<a id="fig-{f.key}"></a>', "", f"![{title} {f.caption}]({f.png})", "",
              f"**{title}** {f.caption} [SVG]({f.svg}); data: {data}", ""]
    p += ["## 4. Claims", "", "Each verdict is computed from the measured tables by the "
          "criterion in its row (`pmsmlab/report/claims.py`; constants in "
          "[claims.json](claims.json)). *Not comparable*: the data needed were not in this "
          "run.", ""]
    rows = []
    for r in doc.claims:
        c, v = r.claim, r.verdict
        reason = v.reason + (f" ([evidence](#evidence-{c.slug}))" if v.verdict != cl.HOLDS
                             else "")
        rows.append([c.id, f"{c.statement} ({c.figures}, sec. {c.section})", f"“{c.quote}”",
                     c.criterion, v.measured, f"**{v.verdict}**", reason])
    p += [_md_table(["#", "statement", "the paper's words", "criterion", "measured",
                     "verdict", "reason"], rows), "", "## 5. Evidence", ""]
    shown = [r for r in doc.claims if r.verdict.verdict != cl.HOLDS]
    if not shown:
        p += ["Every statement holds.", ""]
    for r in shown:
        c, v = r.claim, r.verdict
        p += [f'<a id="evidence-{c.slug}"></a>', "", f"### {c.id}: {c.statement} — "
              f"{v.verdict}", "", v.reason + ".", ""]
        links = [f"[{doc.artifacts[k]}]({doc.artifacts[k]})" for k in c.artifacts
                 if k in doc.artifacts]
        if links:
            p += ["Files: " + ", ".join(links) + ".", ""]
        if v.evidence_rows:
            head, body = _evidence_table(v.evidence_rows)
            p += [f"Rows of `{v.evidence_table}` behind the verdict:", "",
                  _md_table(head, body), ""]
        if c.slug == "pi1-peak" and doc.peak:
            p += [f"- {line}" for line in _peak_lines(doc.peak)]
            p += ["", f"Figure: [PI-1 peak analysis]({doc.artifacts['peak_figure']}).", ""]
    p += ["## 6. Data files", ""]
    p += [f"- [{path}]({path}): {what}" for path, what in doc.files]
    p += ["", "Every file written is listed in [run.json](run.json) (key `files`).", ""]
    return "\n".join(p)
