"""The stages of :func:`pmsmlab.report.reproduce.reproduce`: each runs one experiment of the
paper, writes its files into the run's folder (paths of :mod:`pmsmlab.report.layout`) and
returns the measured table the claims read.

Figures are drawn through :meth:`Run.figure`: a figure whose data and drawing code are
unchanged since the last run (the one cache, :class:`pmsmlab.analysis.cache.PointCache`) is
kept instead of being drawn again.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.analysis.cache import PointCache, array_digest, figure_point, to_jsonable
from pmsmlab.analysis.metrics import load_step_rebounds, trace_stats
from pmsmlab.analysis.sweep import run_sweep
from pmsmlab.analysis.sweep_settings import SweepResult, SweepSettings
from pmsmlab.control.pi_design import PI_PRESETS, design_imc
from pmsmlab.files import atomic_write_text, csv_rows_text
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.report import layout
from pmsmlab.report.compare import compare
from pmsmlab.report.figures import plot_tracking
from pmsmlab.report.sweeps import point_row, rows, write_sweep

#: Table II as printed: ω_z as written and as a factor of B_m/J (None: R/L_e), K_p, K_i, ω_c.
TABLE2_PRINTED: tuple[dict[str, Any], ...] = (
    {
        "loop": "PI-1_ω",
        "w_z_paper": "6000 B_m/J",
        "factor": 6000.0,
        "K_p": 1.171,
        "K_i": 43.973,
        "w_c": 62.8,
    },
    {
        "loop": "PI-2_ω",
        "w_z_paper": "300 B_m/J",
        "factor": 300.0,
        "K_p": 1.171,
        "K_i": 2.198,
        "w_c": 62.8,
    },
    {
        "loop": "PI_i",
        "w_z_paper": "R/L_e",
        "factor": None,
        "K_p": 23.88,
        "K_i": 9734.0,
        "w_c": 628.0,
    },
)


@dataclass
class Run:
    """What every stage shares: the output folder, the executor, the cache, the files.

    Attributes
    ----------
    out : Path
        The output folder ``DIR``.
    executor : str
        Executor of the two large sweeps.
    workers : int or None
        Worker processes.
    cache : PointCache or None
        The cache of sweep points and figures (None: ``cache=False``).
    progress : bool
        Progress bars.
    paths : list of Path
        Every file written or kept so far.
    figures_skipped : int
        Figures kept from the cache.
    """

    out: Path
    executor: str = "process"
    workers: int | None = None
    cache: PointCache | None = None
    progress: bool = True
    paths: list[Path] = field(default_factory=list)
    figures_skipped: int = 0

    def write(self, rel: Path, text: str) -> Path:
        """Write ``text`` to ``DIR/rel`` atomically and record it.

        Parameters
        ----------
        rel : Path
            Relative to ``DIR``.
        text : str
            The content.

        Returns
        -------
        Path
            The file.
        """
        path = atomic_write_text(self.out / rel, text)
        self.paths.append(path)
        return path

    def figure(
        self, key: str, data: Any, files: Sequence[Path], draw: Callable[[], Sequence[Path]]
    ) -> bool:
        """Draw a figure unless the cache holds it with the same data and code.

        Parameters
        ----------
        key : str
            The figure's name in the cache.
        data : JSON-able
            Everything the figure shows (digests for long arrays).
        files : sequence of Path
            The files ``draw`` writes.
        draw : callable
            Draws the figure and returns the files written.

        Returns
        -------
        bool
            True if it was drawn, False if kept.
        """
        point = figure_point(key, data) if self.cache is not None else None
        if point is not None and self.cache is not None and self.cache.fresh(point, files):
            self.figures_skipped += 1
            self.paths += files
            return False
        written = list(draw())
        self.paths += written
        if point is not None and self.cache is not None:
            self.cache.put(point, {"files": [p.name for p in written]})
        return True

    def memo(self, key: str, inputs: dict[str, Any], compute: Callable[[], Any]) -> Any:
        """``compute()``, or its value from the cache for the same key and inputs.

        Parameters
        ----------
        key : str
            What is computed (a name in the cache).
        inputs : dict
            Everything the value depends on (JSON-able).
        compute : callable
            Computes the value (JSON-able).

        Returns
        -------
        object
            The value as it reads back from JSON, whether computed now or cached, so both
            give the same files.
        """
        point = {"memo": key, "inputs": inputs}
        hit = self.cache.get(point) if self.cache is not None else None
        if hit is not None:
            return hit["value"]
        value = to_jsonable(compute())
        if self.cache is not None:
            self.cache.put(point, {"value": value})
        return value


def figure_files(stem: Path) -> list[Path]:
    """The files of one figure, one per format of :data:`~.layout.FORMATS`.

    Parameters
    ----------
    stem : Path
        The path without suffix.
    """
    return [stem.with_suffix(f".{fmt}") for fmt in layout.FORMATS]


# ---------------------------------------------------------------- Table II
def table2(motor: MotorParams, T_s: float) -> tuple[list[dict], list[dict]]:
    """Table II computed by :func:`~pmsmlab.control.pi_design.design_imc` beside the printed
    values.

    Parameters
    ----------
    motor : MotorParams
        Table I.
    T_s : float
        Control period (s).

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
        w_z_p = (
            p["factor"] * motor.B_m / motor.J if p["factor"] is not None else motor.R / motor.L_e
        )
        row: dict[str, Any] = {
            "loop": p["loop"],
            "w_z_paper": p["w_z_paper"],
            "w_z_paper_rad_s": w_z_p,
            "w_z_rad_s": computed[p["loop"]][0],
        }
        for q, c, pr in zip(
            ("w_z", "K_p", "K_i", "w_c"),
            computed[p["loop"]],
            (w_z_p, p["K_p"], p["K_i"], p["w_c"]),
            strict=True,
        ):
            rel = c / pr - 1.0
            if q != "w_z":
                row[f"{q}_paper"] = pr
                row[q if q != "w_c" else "w_c_rad_s"] = c
            row[f"{q}_rel_diff"] = rel
            long.append(
                {"loop": p["loop"], "quantity": q, "computed": c, "printed": pr, "rel_diff": rel}
            )
        wide.append(row)
    cols = [
        "loop",
        "w_z_paper",
        "w_z_paper_rad_s",
        "w_z_rad_s",
        "w_z_rel_diff",
        "K_p_paper",
        "K_p",
        "K_p_rel_diff",
        "K_i_paper",
        "K_i",
        "K_i_rel_diff",
        "w_c_paper",
        "w_c_rad_s",
        "w_c_rel_diff",
    ]
    return [{c: r.get(c) for c in cols} for r in wide], long


# ---------------------------------------------------------------- tracking
def tracking(
    run: Run, motor: MotorParams, inverter: InverterParams, sim: SimulationParams
) -> dict[str, dict]:
    """Figs. 2, 3, 5: the tracking runs, their figures, metrics and per-step table.

    Parameters
    ----------
    run : Run
        The run.
    motor, inverter, sim : MotorParams, InverterParams, SimulationParams
        The plant and the simulation settings.

    Returns
    -------
    dict
        ``{display name: metrics row + rebound_{i}_rad_s + w_ref_rad_s}``.
    """

    out = run.out / layout.TRACKING_DIR
    # compare() draws its overlay unless told no formats; it is drawn below, if stale.
    res = compare(
        list(layout.TRACKING), "tracking", out, motor=motor, inverter=inverter, sim=sim, formats=()
    )
    run.paths += res.paths
    sc = res.scenario
    digests = {
        n: array_digest(r.t, r.w_ref, r.w_m, r.i_d, r.i_q, r.v_d, r.v_q, r.flags, r.t_fine, r.i_abc)
        for n, r in res.results.items()
    }
    fig_no = {"pi-1": 2, "pi-2": 3, "mpc-1": 5}
    jobs = [
        (
            "compare",
            list(layout.TRACKING),
            "PI-1, PI-2, MPC-1: tracking with load steps (Figs. 2, 3, 5 overlaid)",
            False,
        )
    ]
    jobs += [
        (
            n,
            [n],
            f"Fig. {fig_no[n]}: {res.metrics[n].controller} reference tracking "
            "with load torque steps",
            True,
        )
        for n in layout.TRACKING
    ]
    for stem, names, title, phase in jobs:

        def draw(
            stem: str = stem, names: list[str] = names, title: str = title, phase: bool = phase
        ) -> list[Path]:
            return plot_tracking(
                [res.results[n] for n in names],
                out / stem,
                formats=layout.FORMATS,
                events=sc.events,
                title=title,
                phase_currents=phase,
            )

        run.figure(
            f"tracking/{stem}",
            {
                "runs": [digests[n] for n in names],
                "title": title,
                "events": list(sc.events),
                "phase": phase,
            },
            figure_files(out / stem),
            draw,
        )
    table: dict[str, dict] = {}
    steps: list[dict] = []
    for n in layout.TRACKING:
        r, m = res.results[n], res.metrics[n]
        rebounds = load_step_rebounds(r.t, r.w_m, r.w_ref, sc.events)
        row = dict(m.as_dict())
        row.update({f"rebound_{i + 1}_rad_s": b for i, b in enumerate(rebounds)})
        row["w_ref_rad_s"] = float(r.w_ref[-1])
        table[m.controller] = row
        for i, t_e in enumerate(m.events):
            k = min(int(np.searchsorted(r.t, t_e - 1e-12)), r.t.size - 1)
            steps.append(
                {
                    "controller": m.controller,
                    "event": i + 1,
                    "t_s": t_e,
                    "load_Nm": float(r.T_L[k]),
                    "dip_rad_s": m.dips_rad_s[i],
                    "rebound_rad_s": rebounds[i],
                    "recovery_s": m.recoveries_s[i],
                    "peak_i_q_A": m.event_peak_i_q_A[i],
                    "peak_v_V": m.event_peak_v_V[i],
                }
            )
    run.write(layout.TRACKING_LOAD_STEPS, csv_rows_text(steps))
    return table


# ---------------------------------------------------------------- sweeps
@dataclass(frozen=True)
class SweepTables:
    """A sweep and the tables made of it.

    Attributes
    ----------
    result : SweepResult
        The sweep.
    rows : list of dict
        One row per measured point (trace-only points excluded).
    traces : list of dict
        The trace points' rows with their statistics.
    """

    result: SweepResult
    rows: list[dict]
    traces: list[dict]


def sweep(
    run: Run,
    controllers: Sequence[str],
    settings: SweepSettings,
    rel: Path,
    trace: tuple[float, Sequence[str]] | None = None,
    serial: bool = False,
    extra_cols: dict | None = None,
) -> SweepTables:
    """Run one sweep, write its files into ``DIR/rel`` and draw its figures if stale.

    Parameters
    ----------
    run : Run
        The run.
    controllers : sequence of str
        Registry names.
    settings : SweepSettings
        The sweep.
    rel : Path
        Its folder, relative to ``DIR``.
    trace : (float, sequence of str), optional
        Trace frequency (Hz) and the controllers (display names) whose traces are kept.
    serial : bool
        Run in this process (a handful of points: cheaper than starting workers).
    extra_cols : dict, optional
        Columns added to every row the claims read (not to the CSV).
    """

    out = run.out / rel
    kind = settings.kind
    result = run_sweep(
        settings,
        list(controllers),
        executor="serial" if serial else run.executor,
        workers=run.workers,
        cache_dir=run.cache.directory if run.cache is not None else None,
        progress=run.progress and not serial,
        trace_frequencies=(trace[0],) if trace else (),
    )
    if trace:
        kept = [p for p in result.points if not (p.trace_only and p.controller not in trace[1])]
        result = dataclasses.replace(result, points=kept)
    table = rows(result)
    traced = [p for p in result.points if p.trace is not None]
    files = figure_files(out / kind)
    for p in traced:
        files += figure_files(
            out / "traces" / layout.trace_stem(kind, p.controller, p.frequency_hz)
        )
    data = {
        "rows": to_jsonable(table),
        "settings": to_jsonable(dataclasses.asdict(result.settings)),
        "motor": to_jsonable(result.meta["motor"]),
        "traces": [
            array_digest(*(tr[c] for c in sorted(tr) if isinstance(tr[c], list)))
            for tr in (p.trace for p in traced)
            if tr is not None
        ],
    }
    # drawn: write_sweep writes the CSV, JSON and figures; kept: only the CSV and JSON
    if not run.figure(rel.as_posix(), data, files, lambda: write_sweep(result, out)):
        run.paths += write_sweep(result, out, formats=())
    traces = [
        dict(point_row(kind, p), **(trace_stats(p.trace) if p.trace is not None else {}))
        for p in result.points
        if p.trace_only
    ]
    if traces:
        run.write(rel / "traces.csv", csv_rows_text(traces))
    for r in table:
        r.update(extra_cols or {})
    return SweepTables(result, table, traces)


# ---------------------------------------------------------------- PI-1 peak evidence


@dataclass
class Sweeps:
    """The sweep settings of one run and the sweeps measured with them.

    Attributes
    ----------
    stiffness, bode : SweepSettings
        The two large sweeps.
    amplitude, high_speed : SweepSettings or None
        The evidence sweeps of PI-1 (set when they run).
    tables : dict
        ``{"stiffness", "bode", "amplitude", "high_speed"}`` → :class:`SweepTables`.
    """

    stiffness: SweepSettings
    bode: SweepSettings
    amplitude: SweepSettings | None = None
    high_speed: SweepSettings | None = None
    tables: dict[str, SweepTables] = field(default_factory=dict)
