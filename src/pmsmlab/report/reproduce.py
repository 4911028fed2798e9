"""Reproduce the paper in one run: every experiment, figure and statement, and a report.

>>> from pmsmlab.report.reproduce import reproduce
>>> result = reproduce("out/reproduce")          # or quick=True for a first look
>>> print(result.report_html)

With the paper's defaults (Table I motor, V_dc = 540 V, switched SVM at 1 kHz, the
registry's PI-1/PI-2/MPC-1/MPC-2 presets) it runs, in this order:

1. **Table II**: the IMC design of section III, against the printed values.
2. **Tracking** (Figs. 2, 3, 5): speed step 0 → 10 rad/s, 20 N m at 1 s, 30 N m at 2 s, for
   PI-1, PI-2 and MPC-1 (:func:`pmsmlab.report.compare.compare`). The reference is constant
   after t = 0, so MPC-2 (preview) is MPC-1 here and is not run.
3. **Dynamic stiffness** (Figs. 6-8): PI-1, PI-2, MPC-1 at 10 rad/s, 20 N m, 5 N m sine,
   log-spaced 2-200 Hz, plus the time traces at 10 Hz of PI-1 (Fig. 6) and MPC-1 (Fig. 7).
4. **Reference sweep** (Figs. 9-12): PI-1, PI-2, MPC-1, MPC-2 at 5 rad/s, ±1 rad/s,
   2-200 Hz, plus the 15 Hz traces of MPC-1 (Fig. 9) and PI-1 (Fig. 10).
5. **Evidence**: PI-1's closed-loop peak three ways (measured, sampled-data linear
   prediction on a dense grid, continuous time with an ideal current loop, and what
   ω_z or loop delay a 7.88 dB peak would need: :func:`pmsmlab.report.claims.peak_analysis`);
   PI-1 around its peak at 5 rad/s amplitude (does a limiter act?); PI-1 at a 10 rad/s
   operating point, 10-25 Hz (the paper reports saturation and instability there).
6. **Claims** (:mod:`pmsmlab.report.claims`) and the report (:mod:`pmsmlab.report.html`).

The two large sweeps run on ``executor`` (default: a process pool; one pool per sweep,
since :func:`~pmsmlab.analysis.sweep.run_sweep` starts its own); the evidence sweeps have a
handful of points and run in this process, which is cheaper than starting workers.
Finished points are cached in ``DIR/.cache`` (all sweeps share it), so a rerun recomputes
nothing; ``cache=False`` neither reads nor writes it.

``quick=True`` runs the same pipeline on 8 frequencies per sweep with 2-period windows
(at least 0.05 s) and a 0.5 s settling cap: a smoke test in seconds whose numbers are rough
(slow PI-2 points are flagged as not settled). The full run is the default.

Layout of ``DIR``
-----------------
::

    report.html, report.md      the report: run, Table II, figures, claims, evidence
    claims.csv, claims.json     one row per statement of the paper, with its verdict
    run.json                    what ran: version, settings, executor, stage times, files
    table2.csv, table2.json     Table II computed against the printed values
    tracking/                   Figs. 2, 3, 5
        pi-1.png/.svg, pi-2.png/.svg, mpc-1.png/.svg   one figure per controller
        compare.png/.svg                               the three overlaid
        <name>.csv/.json, <name>_phase_currents.csv    each run, every setting
        metrics.csv/.json                              figures of merit
        load_steps.csv                                 per load step: dip, rebound, peaks
    stiffness/                  Figs. 6-8
        stiffness.csv/.json/.png/.svg                  the sweep (measured and predicted)
        traces/stiffness_pi-1_10Hz.csv/.png/.svg       Fig. 6
        traces/stiffness_mpc-1_10Hz.csv/.png/.svg      Fig. 7
        traces.csv                                     the trace points and their stats
    bode/                       Figs. 9-12
        bode.csv/.json/.png/.svg                       gain and phase (Figs. 11, 12)
        traces/bode_mpc-1_15Hz.csv/.png/.svg           Fig. 9
        traces/bode_pi-1_15Hz.csv/.png/.svg            Fig. 10
        traces.csv
    evidence/
        pi1_peak.csv/.json/.png/.svg                   the PI-1 peak analysis
        pi1_5rad_s/bode.csv/.json/.png/.svg            PI-1 at 5 rad/s amplitude
        pi1_10rad_s/bode.csv/.json/.png/.svg           PI-1 at 10 rad/s operating point
    .cache/                     finished sweep points (safe to delete)

Every file is written atomically (:mod:`pmsmlab.report.files`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab import __version__
from pmsmlab.control.pi_design import PI_PRESETS, design_imc
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.report import claims as cl
from pmsmlab.report.files import atomic_savefig, atomic_write_text

#: Controllers of each experiment (registry names), as in the paper.
TRACKING = ("pi-1", "pi-2", "mpc-1")
STIFFNESS = ("pi-1", "pi-2", "mpc-1")
BODE = ("pi-1", "pi-2", "mpc-1", "mpc-2")
#: Time traces the paper shows: frequency (Hz) and controllers (display names).
STIFFNESS_TRACE = (10.0, ("PI-1", "MPC-1"))
BODE_TRACE = (15.0, ("MPC-1", "PI-1"))

#: Table II as printed: ω_z as written and as a factor of B_m/J (None: R/L_e), K_p, K_i, ω_c.
TABLE2_PRINTED = (
    {"loop": "PI-1_ω", "w_z_paper": "6000 B_m/J", "factor": 6000.0, "K_p": 1.171,
     "K_i": 43.973, "w_c": 62.8},
    {"loop": "PI-2_ω", "w_z_paper": "300 B_m/J", "factor": 300.0, "K_p": 1.171,
     "K_i": 2.198, "w_c": 62.8},
    {"loop": "PI_i", "w_z_paper": "R/L_e", "factor": None, "K_p": 23.88, "K_i": 9734.0,
     "w_c": 628.0},
)


@dataclass(frozen=True)
class PipelineSettings:
    """The resolution of a run (full or quick).

    Parameters
    ----------
    points : int
        Log-spaced frequencies per sweep, ``fmin`` to ``fmax`` (Hz).
    window_periods, window_min, settle_max : int, float, float
        See :class:`pmsmlab.analysis.sweep.SweepSettings`.
    amplitude_check : float
        PI-1 Bode amplitude (rad/s) of the limiter check around its peak.
    high_speed : float
        Operating speed (rad/s) of the PI-1 check between 10 and 25 Hz.
    high_speed_frequencies : tuple of float
        Its frequencies (Hz).
    """

    points: int = 30
    fmin: float = 2.0
    fmax: float = 200.0
    window_periods: int = 4
    window_min: float = 0.1
    settle_max: float = 5.0
    amplitude_check: float = 5.0
    high_speed: float = 10.0
    high_speed_frequencies: tuple[float, ...] = (10.0, 15.0, 20.0, 25.0)


FULL = PipelineSettings()
QUICK = PipelineSettings(points=8, window_periods=2, window_min=0.05, settle_max=0.5,
                         high_speed_frequencies=(10.0, 25.0))


@dataclass
class ReproduceResult:
    """What :func:`reproduce` ran and wrote.

    Attributes
    ----------
    out_dir : Path
        The output folder ``DIR``.
    report_html, report_md : Path
        The report.
    claims : list of ClaimResult
        Every statement with its verdict, in the paper's order.
    measured : Measured
        The tables the verdicts were computed from.
    paths : list of Path
        Every file written (``.cache`` excluded).
    stages : dict
        Wall time of each stage (s).
    failed_points : int
        Sweep points that failed (their rows hold NaN).
    meta : dict
        The content of ``run.json``.
    """

    out_dir: Path
    report_html: Path
    report_md: Path
    claims: list[cl.ClaimResult]
    measured: cl.Measured
    paths: list[Path]
    stages: dict[str, float]
    failed_points: int
    meta: dict = field(default_factory=dict)

    def table(self) -> str:
        """The claims as a terminal table (:func:`pmsmlab.report.claims.format_claims`)."""
        return cl.format_claims(self.claims)


# ---------------------------------------------------------------- small writers
def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.9g}"
    if v is None:
        return ""
    return str(v)


def csv_rows_text(rows: Sequence[dict], columns: Sequence[str] | None = None) -> str:
    """Rows (dicts) as CSV text: header from ``columns`` or the first row's keys; floats
    with 9 significant digits, NaN as ``nan``, booleans ``true``/``false``, None empty."""
    buf = io.StringIO()
    cols = list(columns) if columns is not None else (list(rows[0]) if rows else [])
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def _json_clean(obj: Any) -> Any:
    if isinstance(obj, float):
        return None if not math.isfinite(obj) else obj
    if isinstance(obj, dict):
        return {str(k): _json_clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        return _json_clean(obj.item())
    if isinstance(obj, np.ndarray):
        return _json_clean(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    return obj


def json_text(obj: Any) -> str:
    """Strict JSON (NaN and ±inf as null), indented."""
    return json.dumps(_json_clean(obj), indent=2, allow_nan=False, ensure_ascii=False) + "\n"


def criteria_constants() -> dict[str, Any]:
    """The numeric constants of :mod:`pmsmlab.report.claims` the criteria use."""
    def numeric(v: Any) -> bool:
        if isinstance(v, tuple):
            return all(numeric(x) for x in v)
        return isinstance(v, int | float) and not isinstance(v, bool)
    return {k: v for k, v in vars(cl).items() if k.isupper() and numeric(v)}


class FigureCache:
    """Skips redrawing a figure whose data and drawing code are unchanged since the last run.

    Drawing the PNG and SVG files is most of a run's time once the sweep points come from
    the point cache. Each figure has a key and a fingerprint: the SHA-256 of its data (as
    canonical JSON) salted with the pmsmlab and matplotlib versions and the source of the
    modules that draw. A figure is skipped when its fingerprint equals the one stored in
    ``figures.json`` by the last run and every one of its files exists. ``directory=None``
    (no cache) draws everything.
    """

    MODULES = ("pmsmlab.report.sweeps", "pmsmlab.report.figures", "pmsmlab.report.style",
               "pmsmlab.report.compare", "pmsmlab.report.reproduce")

    def __init__(self, directory: Path | None) -> None:
        self.path = directory / "figures.json" if directory is not None else None
        self.entries: dict[str, str] = {}
        if self.path is not None:
            try:
                data = json.loads(self.path.read_text(encoding="utf-8"))
                if isinstance(data, dict):
                    self.entries = {str(k): str(v) for k, v in data.items()}
            except (OSError, ValueError):
                self.entries = {}
        self.skipped = 0
        self._salt = self._code_salt() if self.path is not None else ""

    @classmethod
    def _code_salt(cls) -> str:
        import hashlib
        import importlib
        from importlib.metadata import version

        h = hashlib.sha256(f"{__version__} {version('matplotlib')}".encode())
        for name in cls.MODULES:
            h.update(Path(importlib.import_module(name).__file__).read_bytes())
        return h.hexdigest()

    def fingerprint(self, payload: Any) -> str:
        """SHA-256 of the salted canonical JSON of ``payload``."""
        import hashlib

        from pmsmlab.analysis.cache import canonical_json

        return hashlib.sha256((self._salt + canonical_json(payload)).encode()).hexdigest()

    def fresh(self, key: str, fingerprint: str, outputs: Sequence[Path]) -> bool:
        """True if figure ``key`` is up to date: same fingerprint, all ``outputs`` present."""
        return (self.path is not None and self.entries.get(key) == fingerprint
                and all(p.exists() for p in outputs))

    def drawn(self, key: str, fingerprint: str) -> None:
        """Record that figure ``key`` was drawn from data with ``fingerprint``."""
        self.entries[key] = fingerprint

    def save(self) -> None:
        """Write ``figures.json`` (atomically)."""
        if self.path is not None:
            atomic_write_text(self.path, json.dumps(self.entries, indent=1, sort_keys=True))


def _array_digest(*arrays: Any) -> str:
    import hashlib

    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes())
    return h.hexdigest()


FORMATS = ("png", "svg")


def _figure_files(stem: Path) -> list[Path]:
    return [stem.with_suffix(f".{fmt}") for fmt in FORMATS]


# ---------------------------------------------------------------- stages
def table2(motor: MotorParams, T_s: float) -> tuple[list[dict], list[dict]]:
    """Table II computed by :func:`~pmsmlab.control.pi_design.design_imc` beside the printed
    values.

    Returns
    -------
    (list of dict, list of dict)
        The wide rows of ``table2.csv`` (one per loop) and the long rows the claim reads
        (``loop, quantity, computed, printed, rel_diff``).
    """
    d1 = design_imc(motor, w_z_factor=PI_PRESETS["pi-1"], T_s=T_s)
    d2 = design_imc(motor, w_z_factor=PI_PRESETS["pi-2"], T_s=T_s)
    computed = {
        "PI-1_ω": (d1.w_z, d1.speed.K_p, d1.speed.K_i, d1.w_cw),
        "PI-2_ω": (d2.w_z, d2.speed.K_p, d2.speed.K_i, d2.w_cw),
        "PI_i": (d1.current.w_z, d1.current.K_p, d1.current.K_i, d1.w_ci),
    }
    wide, long = [], []
    for p in TABLE2_PRINTED:
        w_z_p = (p["factor"] * motor.B_m / motor.J if p["factor"] is not None
                 else motor.R / motor.L_e)
        w_z, K_p, K_i, w_c = computed[p["loop"]]
        row: dict[str, Any] = {"loop": p["loop"], "w_z_paper": p["w_z_paper"],
                               "w_z_paper_rad_s": w_z_p, "w_z_rad_s": w_z}
        for q, c, pr in (("w_z", w_z, w_z_p), ("K_p", K_p, p["K_p"]), ("K_i", K_i, p["K_i"]),
                         ("w_c", w_c, p["w_c"])):
            rel = c / pr - 1.0
            if q != "w_z":
                row[f"{q}_paper"] = pr
                row[q if q != "w_c" else "w_c_rad_s"] = c
            row[f"{q}_rel_diff"] = rel
            long.append({"loop": p["loop"], "quantity": q, "computed": c, "printed": pr,
                         "rel_diff": rel})
        wide.append(row)
    cols = ["loop", "w_z_paper", "w_z_paper_rad_s", "w_z_rad_s", "w_z_rel_diff", "K_p_paper",
            "K_p", "K_p_rel_diff", "K_i_paper", "K_i", "K_i_rel_diff", "w_c_paper",
            "w_c_rad_s", "w_c_rel_diff"]
    return [{c: r.get(c) for c in cols} for r in wide], long


def _tracking(out: Path, motor: MotorParams, inverter: InverterParams,
              sim: SimulationParams, paths: list[Path], figcache: FigureCache
              ) -> tuple[dict, dict, list[dict]]:
    from pmsmlab.report.compare import compare
    from pmsmlab.report.figures import plot_tracking

    # compare() draws its overlay unless told no formats; it is drawn below, if stale.
    res = compare(list(TRACKING), "tracking", out, motor=motor, inverter=inverter, sim=sim,
                  formats=())
    paths += res.paths
    sc = res.scenario
    digests = {n: _array_digest(r.t, r.w_ref, r.w_m, r.i_d, r.i_q, r.v_d, r.v_q, r.flags,
                                r.t_fine, r.i_abc) for n, r in res.results.items()}
    fig_no = {"pi-1": 2, "pi-2": 3, "mpc-1": 5}
    jobs = [("tracking/compare", out / "compare", list(TRACKING),
             "PI-1, PI-2, MPC-1: tracking with load steps (Figs. 2, 3, 5 overlaid)", False)]
    jobs += [(f"tracking/{n}", out / n, [n], f"Fig. {fig_no[n]}: {res.metrics[n].controller} "
              "reference tracking with load torque steps", True) for n in TRACKING]
    for key, stem, names, title, phase in jobs:
        fp = figcache.fingerprint({"runs": [digests[n] for n in names], "title": title,
                                   "events": list(sc.events), "phase": phase})
        files = _figure_files(stem)
        if figcache.fresh(key, fp, files):
            figcache.skipped += 1
            paths += files
            continue
        paths += plot_tracking([res.results[n] for n in names], stem, formats=FORMATS,
                               events=sc.events, title=title, phase_currents=phase)
        figcache.drawn(key, fp)
    table: dict[str, dict] = {}
    steps: list[dict] = []
    for n in TRACKING:
        r = res.results[n]
        m = res.metrics[n]
        disp = m.controller
        rebounds = cl.load_step_rebounds(r.t, r.w_m, r.w_ref, sc.events)
        row = dict(m.as_dict())
        for i, b in enumerate(rebounds):
            row[f"rebound_{i + 1}_rad_s"] = b
        row["w_ref_rad_s"] = float(r.w_ref[-1])
        table[disp] = row
        for i, t_e in enumerate(m.events):
            k = min(int(np.searchsorted(r.t, t_e - 1e-12)), r.t.size - 1)
            steps.append({"controller": disp, "event": i + 1, "t_s": t_e,
                          "load_Nm": float(r.T_L[k]), "dip_rad_s": m.dips_rad_s[i],
                          "rebound_rad_s": rebounds[i], "recovery_s": m.recoveries_s[i],
                          "peak_i_q_A": m.event_peak_i_q_A[i], "peak_v_V": m.event_peak_v_V[i]})
    paths.append(atomic_write_text(out / "load_steps.csv", csv_rows_text(steps)))
    figs = {"fig2": out / "pi-1.png", "fig3": out / "pi-2.png", "fig5": out / "mpc-1.png",
            "tracking_overlay": out / "compare.png"}
    return table, figs, steps


def _keep_traces(result, wanted: Sequence[str]):
    pts = [p for p in result.points if not (p.trace_only and p.controller not in wanted)]
    return dataclasses.replace(result, points=pts)


def _trace_rows(result, kind: str) -> list[dict]:
    from pmsmlab.report.sweeps import point_row

    out = []
    for p in result.points:
        if p.trace_only:
            row = point_row(kind, p)
            row.update(cl.trace_stats(p.trace) if p.trace is not None else {})
            out.append(row)
    return out


def _trace_stem(kind: str, name: str, f: float) -> str:
    return f"{kind}_{name.lower()}_{f:g}Hz"


def _sweep(kind: str, controllers: Sequence[str], settings, out: Path, *, executor: str,
           workers: int | None, cache_dir: Path | None, progress: bool,
           trace: tuple[float, Sequence[str]] | None, paths: list[Path],
           figcache: FigureCache, key: str, extra_cols: dict | None = None):
    from pmsmlab.analysis.cache import to_jsonable
    from pmsmlab.analysis.sweep import run_sweep
    from pmsmlab.report.sweeps import rows, write_sweep

    result = run_sweep(settings, list(controllers), executor=executor, workers=workers,
                       cache_dir=cache_dir, progress=progress,
                       trace_frequencies=(trace[0],) if trace else ())
    if trace:
        result = _keep_traces(result, trace[1])
    table = rows(result)
    kept = [p for p in result.points if p.trace is not None]
    figures = _figure_files(out / kind)
    for p in kept:
        figures += _figure_files(out / "traces" / _trace_stem(kind, p.controller,
                                                               p.frequency_hz))
    fp = figcache.fingerprint({"rows": to_jsonable(table), "settings":
                               to_jsonable(dataclasses.asdict(result.settings)),
                               "motor": to_jsonable(result.meta["motor"]),
                               "traces": [_array_digest(*(p.trace[c] for c in sorted(p.trace)
                                                          if isinstance(p.trace[c], list)))
                                          for p in kept]})
    if figcache.fresh(key, fp, figures):
        figcache.skipped += 1
        paths += write_sweep(result, out, formats=())
        paths += figures
    else:
        paths += write_sweep(result, out, formats=FORMATS)
        figcache.drawn(key, fp)
    traces = _trace_rows(result, kind)
    if traces:
        paths.append(atomic_write_text(out / "traces.csv", csv_rows_text(traces)))
    if extra_cols:
        for r in table:
            r.update(extra_cols)
    return result, table, traces


def _dense_linear(controller: str, motor: MotorParams, inverter: InverterParams, w_m: float,
                  T_L: float, freqs: np.ndarray) -> np.ndarray:
    from pmsmlab.analysis.linear import linear_closed_loop
    from pmsmlab.control.registry import make_controller

    loop = linear_closed_loop(make_controller(controller, motor, inverter), motor, inverter,
                              w_m, T_L)
    return np.array([loop.speed_per_reference(float(f)) for f in freqs])


def _peak_evidence(out: Path, motor: MotorParams, bode_table: list[dict],
                   amp_table: list[dict], dense_f: np.ndarray, dense_lin: np.ndarray,
                   analysis: dict, paths: list[Path], figcache: FigureCache) -> dict:
    from pmsmlab.report.style import color, new_figure

    lin_db = 20 * np.log10(np.abs(dense_lin))
    i = int(np.argmax(lin_db))
    args = (motor.J, motor.B_m, motor.k_e, analysis["w_ci"], analysis["w_cw"])
    ct = cl.ct_closed_loop(dense_f, *args, analysis["w_z_factor"])
    curves = {"frequency_hz": dense_f, "linear_gain_db": lin_db,
              "ct_gain_db": 20 * np.log10(np.abs(ct))}
    if math.isfinite(analysis["zero_factor_for_target"]):
        curves["ct_zero_for_target_gain_db"] = 20 * np.log10(np.abs(cl.ct_closed_loop(
            dense_f, *args, analysis["zero_factor_for_target"])))
    if math.isfinite(analysis["delay_for_target_s"]):
        curves["ct_delay_for_target_gain_db"] = 20 * np.log10(np.abs(cl.ct_closed_loop(
            dense_f, *args, analysis["w_z_factor"], analysis["delay_for_target_s"])))
    cols = list(curves)
    rows = [{c: float(curves[c][k]) for c in cols} for k in range(dense_f.size)]
    paths.append(atomic_write_text(out / "pi1_peak.csv", csv_rows_text(rows, cols)))
    peak = dict(analysis, linear_peak_db=float(lin_db[i]), linear_peak_hz=float(dense_f[i]))
    pi1 = [r for r in bode_table if r["controller"] == "PI-1"]
    peak["limiters_at_1_rad_s"] = sorted({r["limiters"] for r in pi1 if r["limiters"]})
    peak["limiters_at_check_amplitude"] = sorted({r["limiters"] for r in amp_table
                                                  if r["limiters"]})
    peak["check_amplitude_rows"] = [{k: r[k] for k in ("frequency_hz", "gain_db",
                                                       "predicted_gain_db", "limiters",
                                                       "flag")} for r in amp_table]
    paths.append(atomic_write_text(out / "pi1_peak.json", json_text(peak)))
    files = _figure_files(out / "pi1_peak")
    fp = figcache.fingerprint({"curves": _array_digest(*curves.values()),
                               "peak": _json_clean(peak), "bode": _json_clean(pi1)})
    if figcache.fresh("evidence/pi1_peak", fp, files):
        figcache.skipped += 1
        paths += files
        return peak
    fig, axes = new_figure(1, 1, figsize=(7.5, 4.5), layout="constrained")
    ax = axes[0, 0]
    f_m = [r["frequency_hz"] for r in pi1]
    ax.semilogx(f_m, [r["gain_db"] for r in pi1], "o", ms=4, color=color("PI-1"),
                label="PI-1 measured, ±1 rad/s (switched SVM)")
    if amp_table:
        ax.semilogx([r["frequency_hz"] for r in amp_table], [r["gain_db"] for r in amp_table],
                    "s", ms=5, mfc="none", color=color("PI-1"),
                    label=f"PI-1 measured, ±{amp_table[0].get('amplitude_rad_s', 5):g} rad/s")
    ax.semilogx(dense_f, lin_db, "-", color=color("PI-1"), lw=1.2,
                label=f"linear prediction (sampled data), peak {lin_db[i]:.2f} dB")
    ax.semilogx(dense_f, curves["ct_gain_db"], "--", color="0.3", lw=1,
                label=f"continuous time, ideal 100 Hz current loop, peak "
                      f"{analysis['ct_peak_db']:.2f} dB")
    if "ct_zero_for_target_gain_db" in curves:
        ax.semilogx(dense_f, curves["ct_zero_for_target_gain_db"], ":", color="#9467bd",
                    label=f"same with ω_z = {analysis['zero_factor_for_target']:.0f} B_m/J")
    if "ct_delay_for_target_gain_db" in curves:
        ax.semilogx(dense_f, curves["ct_delay_for_target_gain_db"], "-.", color="#8c564b",
                    label=f"same with {1e3 * analysis['delay_for_target_s']:.1f} ms extra delay")
    ax.axhline(cl.PAPER_PEAK_DB, color="k", lw=0.8, ls=":")
    ax.annotate(f"paper: {cl.PAPER_PEAK_DB:g} dB", (dense_f[0], cl.PAPER_PEAK_DB),
                xytext=(3, 3), textcoords="offset points", fontsize=8)
    ax.set_ylim(-15, max(12.0, cl.PAPER_PEAK_DB + 3))
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("gain ω_m/ω_ref (dB)")
    ax.set_title("PI-1 closed-loop gain: why the peak is not 7.88 dB")
    ax.legend(loc="lower left", fontsize=7)
    paths += [atomic_savefig(fig, p) for p in files]
    figcache.drawn("evidence/pi1_peak", fp)
    return peak


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("numpy", "scipy", "numba", "matplotlib", "tqdm"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _git_commit() -> str | None:
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        r = subprocess.run(["git", "-C", str(here), "describe", "--always", "--dirty"],
                           capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() or None if r.returncode == 0 else None


# ---------------------------------------------------------------- the pipeline
def reproduce(out_dir: str | Path, quick: bool = False, *, executor: str = "process",
              workers: int | None = None, cache: bool = True, progress: bool = True,
              log: Callable[[str], None] | None = None,
              command: Sequence[str] | None = None) -> ReproduceResult:
    """Run every experiment of the paper and write the report (see the module docstring).

    Parameters
    ----------
    out_dir : str or Path
        ``DIR``; created. Files of an earlier run are overwritten.
    quick : bool
        8 frequencies per sweep and short windows (:data:`QUICK`) instead of :data:`FULL`.
    executor : str
        For the stiffness and Bode sweeps: ``"process"``, ``"serial"``, ``"local"`` or a Dask
        scheduler address (:func:`pmsmlab.analysis.executor.run_points`).
    workers : int, optional
        Worker processes (default: all cores).
    cache : bool
        Read and write the point cache in ``DIR/.cache``.
    progress : bool
        Progress bars of the sweeps and one line per stage on stderr.
    log : callable, optional
        Where the stage lines go (default: stderr when ``progress``).
    command : sequence of str, optional
        The command line, recorded in ``run.json``.

    Returns
    -------
    ReproduceResult
    """
    from pmsmlab.analysis.executor import run_points
    from pmsmlab.analysis.sweep import SweepSettings, log_frequencies

    # Refuse a bad executor or worker count now, not after the tracking stage: with no
    # points, run_points only validates its arguments.
    run_points(str, [], executor=executor, workers=workers, progress=False)
    t_start = time.perf_counter()
    started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ps = QUICK if quick else FULL
    if log is None:
        def log(msg: str) -> None:
            if progress:
                print(msg, file=sys.stderr, flush=True)
    n_stages = 7
    stages: dict[str, float] = {}
    paths: list[Path] = []
    clock = [time.perf_counter()]

    def stage(i: int, name: str, text: str) -> None:
        log(f"reproduce [{i}/{n_stages}] {text}")
        clock.append(time.perf_counter())
        stages[name] = 0.0

    def done(name: str) -> None:
        stages[name] = time.perf_counter() - clock[-1]

    motor, inverter = MotorParams(), InverterParams()
    sim = SimulationParams(modulation="switched")
    cache_dir = out / ".cache" if cache else None
    freqs = tuple(log_frequencies(ps.fmin, ps.fmax, ps.points))
    common = {"frequencies": freqs, "modulation": "switched",
              "window_periods": ps.window_periods, "window_min": ps.window_min,
              "settle_max": ps.settle_max}
    st_settings = SweepSettings(kind="stiffness", **common)
    bo_settings = SweepSettings(kind="bode", **common)
    figcache = FigureCache(cache_dir)
    run_kw = {"executor": executor, "workers": workers, "cache_dir": cache_dir,
              "progress": progress, "figcache": figcache}

    # 1. Table II
    stage(1, "table2", "Table II: IMC design of the PI loops")
    t2_wide, t2_long = table2(motor, inverter.T_s)
    paths.append(atomic_write_text(out / "table2.csv", csv_rows_text(t2_wide)))
    paths.append(atomic_write_text(out / "table2.json", json_text(
        {"rows": t2_wide, "long": t2_long, "w_ci_rad_s": 628.0, "w_cw_rad_s": 62.8,
         "motor": dataclasses.asdict(motor)})))
    done("table2")

    # 2. Tracking
    stage(2, "tracking", f"tracking: {', '.join(n.upper() for n in TRACKING)}, 3 s, load "
                         "steps at 1 s and 2 s (Figs. 2, 3, 5)")
    tracking, figs, _ = _tracking(out / "tracking", motor, inverter, sim, paths, figcache)
    done("tracking")

    # 3. Stiffness
    stage(3, "stiffness", f"dynamic stiffness: {', '.join(n.upper() for n in STIFFNESS)}, "
                          f"{len(freqs)} frequencies + {STIFFNESS_TRACE[0]:g} Hz traces "
                          "(Figs. 6, 7, 8)")
    st_res, st_table, st_traces = _sweep("stiffness", STIFFNESS, st_settings,
                                         out / "stiffness", trace=STIFFNESS_TRACE,
                                         paths=paths, key="stiffness", **run_kw)
    done("stiffness")

    # 4. Bode
    stage(4, "bode", f"reference sweep: {', '.join(n.upper() for n in BODE)}, {len(freqs)} "
                     f"frequencies + {BODE_TRACE[0]:g} Hz traces (Figs. 9-12)")
    bo_res, bo_table, bo_traces = _sweep("bode", BODE, bo_settings, out / "bode",
                                         trace=BODE_TRACE, paths=paths, key="bode", **run_kw)
    done("bode")

    # 5. Evidence
    stage(5, "evidence", "evidence: PI-1 peak (linear, continuous time, "
                         f"±{ps.amplitude_check:g} rad/s) and PI-1 at {ps.high_speed:g} rad/s")
    ev = out / "evidence"
    dense_f = np.geomspace(ps.fmin, ps.fmax, 600)
    dense_lin = _dense_linear("pi-1", motor, inverter, bo_settings.w_m, bo_settings.T_L,
                              dense_f)
    f_pk = float(dense_f[int(np.argmax(np.abs(dense_lin)))])
    near = sorted({round(f, 9) for f in freqs if f_pk / 2 <= f <= 2 * f_pk} | {round(f_pk, 2)})
    serial_kw = dict(run_kw, executor="serial", progress=False)
    amp_settings = dataclasses.replace(bo_settings, frequencies=tuple(near),
                                       amplitude=ps.amplitude_check)
    _, amp_table, _ = _sweep("bode", ("pi-1",), amp_settings, ev / "pi1_5rad_s", trace=None,
                             paths=paths, key="evidence/pi1_5rad_s",
                             extra_cols={"amplitude_rad_s": ps.amplitude_check}, **serial_kw)
    hs_settings = dataclasses.replace(bo_settings, frequencies=ps.high_speed_frequencies,
                                      w_m=ps.high_speed)
    hs_res, hs_table, _ = _sweep("bode", ("pi-1",), hs_settings, ev / "pi1_10rad_s",
                                 trace=None, paths=paths, key="evidence/pi1_10rad_s",
                                 extra_cols={"speed_rad_s": ps.high_speed}, **serial_kw)
    d1 = design_imc(motor, w_z_factor=PI_PRESETS["pi-1"], T_s=inverter.T_s)
    analysis = cl.peak_analysis(motor.J, motor.B_m, motor.k_e, d1.w_ci, d1.w_cw,
                                PI_PRESETS["pi-1"])
    peak = _peak_evidence(ev, motor, bo_table, amp_table, dense_f, dense_lin, analysis, paths,
                          figcache)
    done("evidence")

    # 6. Claims
    stage(6, "claims", "claims: the paper's statements against the measurements")
    measured = cl.Measured(
        table2=t2_long, tracking=tracking, stiffness=st_table, bode=bo_table,
        stiffness_traces=st_traces, bode_traces=bo_traces, peak=peak,
        bode_amplitude=amp_table, bode_high_speed=hs_table,
        motor={"J": motor.J, "B_m": motor.B_m, "k_e": motor.k_e})
    results = cl.evaluate(measured)
    claim_rows = [r.row() for r in results]
    paths.append(atomic_write_text(out / "claims.csv", csv_rows_text(claim_rows)))
    paths.append(atomic_write_text(out / "claims.json", json_text(
        {"criteria": criteria_constants(),
         "counts": cl.counts(results),
         "claims": [dict(r.row(), values=r.verdict.values,
                         evidence_table=r.verdict.evidence_table,
                         evidence_rows=list(r.verdict.evidence_rows)) for r in results]})))
    done("claims")

    # 7. Report
    stage(7, "report", "report: report.html, report.md, run.json")
    failed = (st_res.meta["failed_points"] + bo_res.meta["failed_points"]
              + hs_res.meta["failed_points"])
    artifacts = _artifacts(out, figs)
    meta = {
        "pmsmlab_version": __version__, "git": _git_commit(), "started": started,
        "command": list(command) if command is not None else None, "quick": quick,
        "pipeline": dataclasses.asdict(ps), "executor": executor, "workers": workers,
        "cache_dir": str(cache_dir) if cache_dir else None, "versions": _versions(),
        "cpu_count": os.cpu_count(),
        "motor": dataclasses.asdict(motor), "inverter": dataclasses.asdict(inverter),
        "simulation": dataclasses.asdict(sim),
        "controllers": {"tracking": list(TRACKING), "stiffness": list(STIFFNESS),
                        "bode": list(BODE), "controller_options": "registry defaults "
                        "(the paper's: PI forward Euler, i_q* limit 20 A, no feed-forward; "
                        "MPC N = 8, M = 2, λ_id = 1, λ_ω = 0.1, γ = 0.5/200²; ±200 V)"},
        "sweeps": {"stiffness": dataclasses.asdict(st_settings),
                   "bode": dataclasses.asdict(bo_settings),
                   "pi1_amplitude_check": dataclasses.asdict(amp_settings),
                   "pi1_high_speed": dataclasses.asdict(hs_settings)},
        "operating_points": {"stiffness": st_res.operating, "bode": bo_res.operating},
        "cached_points": {"stiffness": st_res.meta["cached_points"],
                          "bode": bo_res.meta["cached_points"]},
        "failed_points": failed, "counts": cl.counts(results),
        "figures_skipped_unchanged": figcache.skipped,
    }
    figcache.save()
    from pmsmlab.report import html as report_html

    doc = report_html.build_document(
        meta=meta, table2=t2_wide, claims=results, artifacts=artifacts, peak=peak,
        tracking=tracking, quick=quick)
    # stage times and the file list are known only at the end: run.json is written last,
    # the report shows the stage times up to the report itself.
    stages["report"] = time.perf_counter() - clock[-1]
    meta["stages_s"] = dict(stages)
    html_path = atomic_write_text(out / "report.html", report_html.render_html(doc, stages))
    md_path = atomic_write_text(out / "report.md", report_html.render_markdown(doc, stages))
    paths += [html_path, md_path]
    done("report")
    meta["stages_s"] = dict(stages)
    meta["wall_s"] = time.perf_counter() - t_start
    run_path = out / "run.json"
    meta["files"] = sorted({str(p.relative_to(out)) for p in [*paths, run_path]})
    paths.append(atomic_write_text(run_path, json_text(meta)))
    log(f"reproduce: done in {meta['wall_s']:.1f} s -> {html_path}")
    return ReproduceResult(out_dir=out, report_html=html_path, report_md=md_path,
                           claims=results, measured=measured, paths=paths, stages=stages,
                           failed_points=failed, meta=meta)


def _artifacts(out: Path, figs: dict[str, Path]) -> dict[str, str]:
    """Keys the claims and the report use → paths relative to ``out``."""
    st, bo, ev = Path("stiffness"), Path("bode"), Path("evidence")
    a = {k: str(p.relative_to(out)) for k, p in figs.items()}
    a.update({
        "table2_csv": "table2.csv",
        "tracking_metrics": "tracking/metrics.csv",
        "tracking_load_steps": "tracking/load_steps.csv",
        "fig6": str(st / "traces" / (_trace_stem("stiffness", "PI-1", 10.0) + ".png")),
        "fig7": str(st / "traces" / (_trace_stem("stiffness", "MPC-1", 10.0) + ".png")),
        "fig8": str(st / "stiffness.png"),
        "stiffness_csv": str(st / "stiffness.csv"),
        "stiffness_traces_csv": str(st / "traces.csv"),
        "fig9": str(bo / "traces" / (_trace_stem("bode", "MPC-1", 15.0) + ".png")),
        "fig10": str(bo / "traces" / (_trace_stem("bode", "PI-1", 15.0) + ".png")),
        "fig11": str(bo / "bode.png"),
        "fig12": str(bo / "bode.png"),
        "bode_csv": str(bo / "bode.csv"),
        "bode_traces_csv": str(bo / "traces.csv"),
        "peak_figure": str(ev / "pi1_peak.png"),
        "peak_json": str(ev / "pi1_peak.json"),
        "peak_csv": str(ev / "pi1_peak.csv"),
        "amplitude_csv": str(ev / "pi1_5rad_s" / "bode.csv"),
        "high_speed_csv": str(ev / "pi1_10rad_s" / "bode.csv"),
        "high_speed_figure": str(ev / "pi1_10rad_s" / "bode.png"),
    })
    return a
