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
   ω_z or loop delay a 7.88 dB peak would need: :func:`pmsmlab.analysis.design.peak_analysis`);
   PI-1 around its peak at 5 rad/s amplitude (does a limiter act?); PI-1 at a 10 rad/s
   operating point, 10-25 Hz (the paper reports saturation and instability there).
6. **Claims** (:mod:`pmsmlab.report.claims`) and the report: one document
   (:mod:`pmsmlab.report.reproduction_report`, built by :mod:`pmsmlab.report.builder`)
   and written by :mod:`pmsmlab.report.writer`.

The two large sweeps run on ``executor`` (default: a process pool; one pool per sweep,
since :func:`~pmsmlab.analysis.sweep.run_sweep` starts its own); the evidence sweeps have a
handful of points and run in this process, which is cheaper than starting workers.
Finished points and drawn figures are cached in ``DIR/.cache`` (one cache,
:class:`pmsmlab.analysis.cache.PointCache`, keyed by the settings and the package's source),
so a rerun recomputes and redraws nothing; ``cache=False`` neither reads nor writes it.
``single_file=True`` embeds the figures in ``report.html`` (``data:`` URIs), so that one
file can be mailed.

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
    .cache/                     finished sweep points and figures (safe to delete)

Every file is written atomically (:mod:`pmsmlab.files`); the paths are those of
:mod:`pmsmlab.report.layout`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.analysis.cache import PointCache, code_version
from pmsmlab.analysis.executor import check_executor
from pmsmlab.analysis.sweep_settings import SweepSettings, log_frequencies
from pmsmlab.control.pi_design import PI_PRESETS, design_imc
from pmsmlab.control.settings import PISettings
from pmsmlab.files import csv_rows_text, json_text
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.report import claims as cl
from pmsmlab.report import evidence, layout, stages
from pmsmlab.report.reproduction_report import build_document
from pmsmlab.report.run_info import run_meta
from pmsmlab.report.writer import write_report


@dataclass(frozen=True)
class PipelineSettings:
    """The resolution of a run (full or quick).

    Parameters
    ----------
    points : int
        Log-spaced frequencies per sweep, ``fmin`` to ``fmax`` (Hz).
    fmin, fmax : float
        The sweeps' band (Hz).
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
QUICK = PipelineSettings(
    points=8, window_periods=2, window_min=0.05, settle_max=0.5, high_speed_frequencies=(10.0, 25.0)
)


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


class _Clock:
    """Stage lines on the log and the wall time of each stage."""

    def __init__(self, log: Callable[[str], None], n: int) -> None:
        self.log, self.n, self.i = log, n, 0
        self.times: dict[str, float] = {}
        self._t = time.perf_counter()

    def start(self, name: str, text: str) -> None:
        self.i += 1
        self.log(f"reproduce [{self.i}/{self.n}] {text}")
        self._t = time.perf_counter()
        self.times[name] = 0.0

    def stop(self, name: str) -> None:
        self.times[name] = time.perf_counter() - self._t

    @contextlib.contextmanager
    def stage(self, name: str, text: str) -> Iterator[None]:
        self.start(name, text)
        yield
        self.stop(name)


def _sweep_settings(ps: PipelineSettings) -> stages.Sweeps:
    common: dict[str, Any] = {
        "frequencies": tuple(log_frequencies(ps.fmin, ps.fmax, ps.points)),
        "modulation": "switched",
        "window_periods": ps.window_periods,
        "window_min": ps.window_min,
        "settle_max": ps.settle_max,
    }
    return stages.Sweeps(
        SweepSettings(kind="stiffness", **common), SweepSettings(kind="bode", **common)
    )


def _names(regs: Sequence[str]) -> str:
    return ", ".join(n.upper() for n in regs)


def _table2(run: stages.Run, motor: MotorParams, inverter: InverterParams) -> tuple[list, list]:
    wide, long = stages.table2(motor, inverter.T_s)
    run.write(layout.TABLE2_CSV, csv_rows_text(wide))
    run.write(
        layout.TABLE2_JSON,
        json_text(
            {
                "rows": wide,
                "long": long,
                "w_ci_rad_s": PISettings.w_ci,
                "w_cw_rad_s": PISettings.w_cw,
                "motor": dataclasses.asdict(motor),
            }
        ),
    )
    return wide, long


def _evidence(
    run: stages.Run,
    ps: PipelineSettings,
    sw: stages.Sweeps,
    motor: MotorParams,
    inverter: InverterParams,
) -> dict:
    """PI-1 around its peak at a larger amplitude, PI-1 at a higher speed, the peak analysis."""
    bode = sw.tables["bode"].rows
    ct_inputs = _ct_inputs(ps, motor, inverter)
    dense_f = np.asarray(ct_inputs["f_hz"], dtype=float)
    dense_lin = evidence.dense_linear("pi-1", motor, inverter, *sw.bode.operating_point(), dense_f)
    f_pk = float(dense_f[int(np.argmax(np.abs(dense_lin)))])
    near = sorted(
        {round(f, 9) for f in sw.bode.frequencies if f_pk / 2 <= f <= 2 * f_pk} | {round(f_pk, 2)}
    )
    sw.amplitude = dataclasses.replace(
        sw.bode, frequencies=tuple(near), amplitude=ps.amplitude_check
    )
    amp = _pi1_check(run, sw.amplitude, layout.AMPLITUDE_DIR, "amplitude_rad_s", ps.amplitude_check)
    sw.high_speed = dataclasses.replace(
        sw.bode, frequencies=ps.high_speed_frequencies, w_m=ps.high_speed
    )
    sw.tables["high_speed"] = _pi1_check(
        run, sw.high_speed, layout.HIGH_SPEED_DIR, "speed_rad_s", ps.high_speed
    )
    sw.tables["amplitude"] = amp
    analysis, ct_curves = evidence.ct_evidence(run, ct_inputs)
    curves = evidence.peak_curves(dense_f, dense_lin, ct_curves)
    return evidence.peak_evidence(run, motor, bode, amp.rows, curves, analysis)


def _pi1_check(
    run: stages.Run, settings: SweepSettings, rel: Path, column: str, value: float
) -> stages.SweepTables:
    """A serial PI-1 sweep that checks one condition, its value as an extra column."""
    return stages.sweep(run, ("pi-1",), settings, rel, serial=True, extra_cols={column: value})


def _ct_inputs(
    ps: PipelineSettings, motor: MotorParams, inverter: InverterParams
) -> dict[str, Any]:
    d1 = design_imc(motor, w_z_factor=PI_PRESETS["pi-1"], T_s=inverter.T_s)
    return evidence.ct_inputs(
        motor, d1.w_ci, d1.w_cw, PI_PRESETS["pi-1"], np.geomspace(ps.fmin, ps.fmax, 600)
    )


def _claims(run: stages.Run, measured: cl.Measured) -> list[cl.ClaimResult]:
    results = cl.evaluate(measured, cl.CLAIMS)
    run.write(layout.CLAIMS_CSV, csv_rows_text([r.row() for r in results]))
    run.write(
        layout.CLAIMS_JSON,
        json_text(
            {
                "criteria": cl.criteria_constants(),
                "counts": cl.counts(results),
                "claims": [r.record() for r in results],
            }
        ),
    )
    return results


def _measure(
    run: stages.Run,
    ps: PipelineSettings,
    sw: stages.Sweeps,
    plant: tuple[MotorParams, InverterParams, SimulationParams],
    clock: _Clock,
) -> tuple[list[dict], cl.Measured]:
    """Stages 1-5: every experiment; returns Table II's wide rows and the measured tables."""
    motor, inverter, sim = plant
    n_f = len(sw.bode.frequencies)
    with clock.stage("table2", "Table II: IMC design of the PI loops"):
        t2_wide, t2_long = _table2(run, motor, inverter)
    with clock.stage(
        "tracking",
        f"tracking: {_names(layout.TRACKING)}, 3 s, load steps at 1 s and 2 s (Figs. 2, 3, 5)",
    ):
        tracking = stages.tracking(run, motor, inverter, sim)
    for name, regs, settings, rel, trace, figs in (
        (
            "stiffness",
            layout.STIFFNESS,
            sw.stiffness,
            layout.STIFFNESS_DIR,
            layout.STIFFNESS_TRACE,
            "Figs. 6, 7, 8",
        ),
        ("bode", layout.BODE, sw.bode, layout.BODE_DIR, layout.BODE_TRACE, "Figs. 9-12"),
    ):
        what = "dynamic stiffness" if name == "stiffness" else "reference sweep"
        with clock.stage(
            name, f"{what}: {_names(regs)}, {n_f} frequencies + {trace[0]:g} Hz traces ({figs})"
        ):
            sw.tables[name] = stages.sweep(run, regs, settings, rel, trace=trace)
    with clock.stage(
        "evidence",
        "evidence: PI-1 peak (linear, continuous time, "
        f"±{ps.amplitude_check:g} rad/s) and PI-1 at {ps.high_speed:g} rad/s",
    ):
        peak = _evidence(run, ps, sw, motor, inverter)
    st, bo = sw.tables["stiffness"], sw.tables["bode"]
    return t2_wide, cl.Measured(
        table2=t2_long,
        tracking=tracking,
        stiffness=st.rows,
        bode=bo.rows,
        stiffness_traces=st.traces,
        bode_traces=bo.traces,
        peak=peak,
        bode_amplitude=sw.tables["amplitude"].rows,
        bode_high_speed=sw.tables["high_speed"].rows,
        motor={"J": motor.J, "B_m": motor.B_m, "k_e": motor.k_e},
    )


def reproduce(
    out_dir: str | Path,
    quick: bool = False,
    *,
    executor: str = "process",
    workers: int | None = None,
    cache: bool = True,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    command: Sequence[str] | None = None,
    single_file: bool = False,
) -> ReproduceResult:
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
        Read and write the point and figure cache in ``DIR/.cache``.
    progress : bool
        Progress bars of the sweeps and one line per stage on stderr.
    log : callable, optional
        Where the stage lines go (default: stderr when ``progress``).
    command : sequence of str, optional
        The command line, recorded in ``run.json``.
    single_file : bool
        Embed the figures in ``report.html`` as ``data:`` URIs (one file to mail).
    """
    check_executor(executor, workers)  # before any work, not after the tracking stage
    t_start = time.perf_counter()
    started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ps = QUICK if quick else FULL
    clock = _Clock(
        log or (lambda msg: print(msg, file=sys.stderr, flush=True) if progress else None), 7
    )
    run = stages.Run(
        out,
        executor,
        workers,
        progress=progress,
        cache=PointCache(out / ".cache", version=code_version()) if cache else None,
    )
    plant = (MotorParams(), InverterParams(), SimulationParams(modulation="switched"))
    sw = _sweep_settings(ps)
    t2_wide, measured = _measure(run, ps, sw, plant, clock)
    with clock.stage("claims", "claims: the paper's statements against the measurements"):
        results = _claims(run, measured)
    clock.start("report", "report: report.html, report.md, run.json")
    meta = run_meta(run, dataclasses.asdict(ps), sw, quick, command, started, results, plant)
    html_path, md_path = _report(
        run, meta, t2_wide, results, measured.tracking or {}, clock, single_file
    )
    meta["wall_s"] = time.perf_counter() - t_start
    meta["files"] = sorted(
        {p.relative_to(out).as_posix() for p in run.paths} | {layout.RUN_JSON.as_posix()}
    )
    run.write(layout.RUN_JSON, json_text(meta))
    clock.log(f"reproduce: done in {meta['wall_s']:.1f} s -> {html_path}")
    return ReproduceResult(
        out_dir=out,
        report_html=html_path,
        report_md=md_path,
        claims=results,
        measured=measured,
        paths=run.paths,
        stages=clock.times,
        failed_points=meta["failed_points"],
        meta=meta,
    )


def _report(
    run: stages.Run,
    meta: dict,
    table2: list[dict],
    results: list[cl.ClaimResult],
    tracking: dict,
    clock: _Clock,
    single_file: bool,
) -> tuple[Path, Path]:
    """Write report.html and report.md; the report shows the stage times up to itself."""
    clock.stop("report")
    doc = build_document(meta, table2, results, tracking, stages=dict(clock.times))
    html, md = write_report(doc, run.out, single_file)
    run.paths += [html, md]
    clock.stop("report")
    meta["stages_s"] = dict(clock.times)
    return html, md
