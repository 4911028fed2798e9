"""Run several controllers on one scenario and compare them (paper Figs. 2, 3, 5).

>>> from pmsmlab.report.compare import compare, format_table
>>> res = compare(["pi-1", "pi-2", "mpc-1"], "tracking", "out/compare")
>>> print(format_table(res.metrics.values()))

Files written into ``out_dir`` (each atomically):

* ``<name>.csv``, ``<name>.json`` (and ``<name>_phase_currents.csv`` in switched mode) for
  every controller, ``name`` as given (``pi-1``, ``mpc-1``, ...);
* ``compare.png`` and ``compare.svg``: speed with reference, i_d and i_q, v_d and v_q of
  every run overlaid, load events marked;
* ``metrics.csv``: one row per controller, the columns of
  :meth:`~pmsmlab.analysis.metrics.TrackingMetrics.as_dict` (named with units; NaN written
  as ``nan``, booleans as ``true``/``false``);
* ``metrics.json``: the same rows (NaN as ``null``), the scenario and the definitions;
* ``limits.csv``, ``limits.json``: the large-signal figures of
  :mod:`pmsmlab.analysis.large_signal` (time to 90 %, peak current, voltage-vector use of the
  hexagon, overmodulated periods, QP solver failures and iterations).

A controller whose run diverges is kept: its partial run is written and plotted, its metrics
cover the samples it has, and its ``status`` column holds the message. Nothing is raised for
it; check :attr:`CompareResult.ok`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pmsmlab.analysis import metrics as _metrics
from pmsmlab.analysis.large_signal import LimitMetrics, format_limits, limit_metrics
from pmsmlab.analysis.metrics import TrackingMetrics, flag_names, tracking_metrics
from pmsmlab.control.registry import check_options, make_controller, options_for
from pmsmlab.control.user_controller import file_stem, is_reference
from pmsmlab.engine.result import SimulationResult
from pmsmlab.engine.scenario import Scenario
from pmsmlab.engine.scenario_refs import resolve_scenario
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import PmsmlabError, SimulationDiverged
from pmsmlab.files import atomic_write_text, csv_rows_text, json_text
from pmsmlab.observers.config import with_model
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SensorParams,
    SimulationParams,
)
from pmsmlab.report.figures import plot_tracking
from pmsmlab.report.study import NOT_AVAILABLE
from pmsmlab.runs import run_record

#: The label of each peak figure of merit wherever it is shown (the terminal table, the
#: reports); two peaks with different windows are two figures, never one unlabelled "peak".
FIGURE_LABELS: dict[str, str] = {
    "peak_v_V": "peak |v| over the run (V)",
    "peak_v_{i}_V": "peak |v| after load step {i} (V)",
    "peak_i_q_A": "peak |i_q| over the run (A)",
    "peak_i_q_{i}_A": "peak |i_q| after load step {i} (A)",
}

#: Meaning of every ``metrics.csv`` column (``{i}``: load event number from 1).
COLUMN_DEFINITIONS: dict[str, str] = {
    "controller": "controller display name, as the paper writes it",
    "rise_time_s": "10 % -> 90 % rise time of the speed step (s)",
    "overshoot_pct": "speed overshoot of the step, % of the step",
    "settling_time_s": "time after the step until |w_m - w_ref| <= band |w_ref| holds until "
    "the first load event (s); NaN: not settled",
    "dip_{i}_rad_s": "largest speed deviation below the reference after load event i (rad/s)",
    "recovery_{i}_s": "time after load event i until |w_m - w_ref| <= band |w_ref| holds "
    "until the next event or the end (s); NaN: not recovered",
    "peak_v_V": "max sqrt(v_d^2 + v_q^2) over the run (V)",
    "peak_v_d_V": "max |v_d| over the run (V)",
    "peak_v_q_V": "max |v_q| over the run (V)",
    "peak_i_q_A": "max |i_q| over the run (A)",
    "peak_i_q_{i}_A": "max |i_q| from load event i to the next event or the end (A)",
    "peak_v_{i}_V": "max sqrt(v_d^2 + v_q^2) from load event i to the next event or the end (V)",
    "rms_i_d_A": "RMS of the i_d error (i_d* = 0) over the run (A)",
    "limiter_active": "a limiter flag (voltage, i_q or overmodulation) was set in any period",
    "limiter_flags": "OR of the LIMIT_* bits: 1 voltage, 2 i_q, 4 overmodulation",
    "limiter_samples": "number of control periods with a limiter flag set",
    "limiter_last_s": "time of the last period with a limiter flag set (s); NaN: none",
    "band": "relative tolerance of settling and recovery (0.01 = +-1 %)",
    "status": "'ok' or the divergence message",
}


@dataclass(frozen=True)
class CompareResult:
    """What :func:`compare` ran and wrote.

    Attributes
    ----------
    scenario : Scenario
        The scenario every controller ran.
    names : tuple of str
        Controller names as given (registry names, ``"pi-1"`` ...), in order.
    results : Mapping[str, SimulationResult]
        The run of each controller, by name (partial if it diverged).
    metrics : Mapping[str, TrackingMetrics]
        The figures of merit of each run, by name.
    paths : tuple of Path
        Every file written.
    """

    scenario: Scenario
    names: tuple[str, ...]
    results: Mapping[str, SimulationResult]
    metrics: Mapping[str, TrackingMetrics]
    paths: tuple[Path, ...]
    limits: Mapping[str, LimitMetrics] | None = None

    @property
    def ok(self) -> bool:
        """True when no run diverged."""
        return all(r.status == "ok" for r in self.results.values())

    def table(self) -> str:
        """:func:`format_table` of the metrics, in the order of :attr:`names`."""
        return format_table([self.metrics[n] for n in self.names])

    def limits_table(self) -> str:
        """:func:`pmsmlab.analysis.large_signal.format_limits` of the runs, in order."""
        return format_limits([self.limits[n] for n in self.names]) if self.limits else ""


def compare(
    controllers: Sequence[str],
    scenario: str | Scenario,
    out_dir: str | Path,
    motor: MotorParams | None = None,
    inverter: InverterParams | None = None,
    sim: SimulationParams | None = None,
    formats: Sequence[str] = ("png", "svg"),
    title: str | None = None,
    plant_motor: MotorParams | None = None,
    mechanics: MechanicsParams | None = None,
    sensors: SensorParams | None = None,
    observer: Any = None,
    **options: Any,
) -> CompareResult:
    """Simulate every controller on ``scenario``, write the runs, the overlay figure and the
    metrics table.

    Parameters
    ----------
    controllers : sequence of str
        Registry names (``"pi-1"``, ``"pi-2"``, ``"mpc-1"``, ``"mpc-2"``, ...), each once.
    scenario : str or Scenario
        A built-in scenario name (``"tracking"``) or a scenario; its ``events`` are the load
        steps the metrics are cut at, the speed step is at its first sample.
    out_dir : str or Path
        Output directory (created).
    motor, inverter, sim : optional
        Parameters; the paper's defaults (switched SVM) when omitted.
    formats : sequence of str
        Figure formats of ``compare.<fmt>``.
    title : str, optional
        Figure title; default names the scenario.
    plant_motor : MotorParams, optional
        The motor simulated; default ``motor``, from which the controllers are designed.
    mechanics : MechanicsParams, optional
        A two-mass shaft (rigid when omitted); the controllers are designed on its rigid
        equivalent, the runs carry both speeds.
    sensors : SensorParams, optional
        Sensors between plant and controllers (ideal when omitted).
    observer : ObserverConfig, optional
        An observer between the sensors and every controller (none when omitted).
    **options
        Controller options, passed to every :func:`~pmsmlab.control.registry.make_controller`
        (each controller ignores those it does not use).

    Returns
    -------
    CompareResult
        Runs, metrics and paths.

    Raises
    ------
    PmsmlabError
        No controller, a name given twice, or an unknown name or scenario.
    """
    if isinstance(controllers, str):
        raise TypeError(
            f"controllers must be a list of names such as ['pi-1'], got {controllers!r}"
        )
    names = tuple(str(n) if is_reference(str(n)) else str(n).lower() for n in controllers)
    if not names:
        raise PmsmlabError("controllers: give at least one name")
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise PmsmlabError(f"controllers: {', '.join(dupes)} given more than once")
    sc = resolve_scenario(scenario)
    motor = motor or MotorParams()

    inverter = inverter or InverterParams()
    check_options(names, options)
    design = motor if mechanics is None else mechanics.rigid_equivalent(motor)
    ctrls = {
        n: make_controller(n, design, inverter, **options_for(n, options)) for n in names
    }  # fail early
    out = Path(out_dir)
    results: dict[str, SimulationResult] = {}
    paths: list[Path] = []
    for n in names:
        try:
            r = simulate(
                ctrls[n],
                sc,
                plant_motor or motor,
                inverter,
                sim,
                mechanics=mechanics,
                sensors=sensors,
                observer=with_model(observer, design),
            )
        except SimulationDiverged as exc:
            if not isinstance(exc.result, SimulationResult):
                raise
            r = exc.result
        r.settings["run"] = run_record(n, options, motor)
        results[n] = r
        paths += r.write(out, stem=file_stem(n))
    mets = {n: tracking_metrics(results[n], sc.events) for n in names}
    shown = ", ".join(m.controller for m in mets.values())
    paths += plot_tracking(
        [results[n] for n in names],
        out / "compare",
        formats=formats,
        title=title or f"{shown}: {sc.name} scenario",
        events=sc.events,
        phase_currents=False,
    )
    rows = [mets[n] for n in names]
    paths.append(atomic_write_text(out / "metrics.csv", metrics_csv(rows)))
    paths.append(atomic_write_text(out / "metrics.json", metrics_json(rows, sc)))
    lims = {n: limit_metrics(results[n]) for n in names}
    paths += _write_limits(out, [lims[n] for n in names])
    return CompareResult(
        scenario=sc, names=names, results=results, metrics=mets, paths=tuple(paths), limits=lims
    )


def _write_limits(out: Path, rows: list[LimitMetrics]) -> list[Path]:
    dicts = [m.as_dict() for m in rows]
    return [
        atomic_write_text(out / "limits.csv", csv_rows_text(dicts)),
        atomic_write_text(out / "limits.json", json_text({"controllers": dicts})),
    ]


def metrics_csv(rows: Iterable[TrackingMetrics]) -> str:
    """The metrics as CSV text, one row per controller.

    Parameters
    ----------
    rows : iterable of TrackingMetrics
        The runs' metrics; the header is the first one's
        :meth:`~pmsmlab.analysis.metrics.TrackingMetrics.as_dict` keys.

    Returns
    -------
    str
        CSV text (:func:`pmsmlab.files.csv_rows_text`); empty for no rows.
    """
    dicts = [m.as_dict() for m in rows]
    return csv_rows_text(dicts) if dicts else ""


def metrics_json(rows: Iterable[TrackingMetrics], scenario: Scenario | None = None) -> str:
    """The metrics as JSON text: ``{"scenario", "band", "definitions", "controllers"}``.

    Parameters
    ----------
    rows : iterable of TrackingMetrics
        The runs' metrics.
    scenario : Scenario, optional
        The scenario they ran (its description is included).

    Returns
    -------
    str
        Strict JSON (:func:`pmsmlab.files.json_text`; NaN written as ``null``).
    """
    dicts = [m.as_dict() for m in rows]
    doc = {
        "scenario": scenario.describe() if scenario is not None else None,
        "band": dicts[0]["band"] if dicts else _metrics.BAND,
        "definitions": COLUMN_DEFINITIONS,
        "controllers": dicts,
    }
    return json_text(doc)


def _fmt(v: float, spec: str, nan: str = NOT_AVAILABLE) -> str:
    return nan if math.isnan(v) else format(v, spec)


def format_table(metrics: Iterable[TrackingMetrics]) -> str:
    """A plain-text table of the metrics for the terminal, one line per controller.

    Columns: rise time and settling time (ms), overshoot (%), per load event the speed dip
    (rad/s) and recovery time (ms, ``"no"`` if not recovered,
    :data:`~pmsmlab.report.study.NOT_AVAILABLE` for a load step after the end of the run),
    peak voltage magnitude and peak |i_q| over the whole run (:data:`FIGURE_LABELS`, V and
    A), RMS i_d error (A) and the limiter (``"no"``, or the limiters that acted, with the
    number of periods and the last time).

    Parameters
    ----------
    metrics : iterable of TrackingMetrics
        One per controller.
    """
    rows = list(metrics)
    n_ev = max((len(m.events) for m in rows), default=0)
    head = ["controller", "rise ms", "settle ms", "overshoot %"]
    for i in range(n_ev):
        head += [f"dip {i + 1} rad/s", f"recovery {i + 1} ms"]
    head += [FIGURE_LABELS["peak_v_V"], FIGURE_LABELS["peak_i_q_A"], "rms i_d A", "limiter"]
    body = []
    for m in rows:
        line = [
            m.controller,
            _fmt(1e3 * m.rise_time_s, ".1f"),
            _fmt(1e3 * m.settling_time_s, ".0f", "no"),
            _fmt(m.overshoot_pct, ".2f"),
        ]
        for i in range(n_ev):
            if i < len(m.events) and math.isnan(m.event_peak_i_q_A[i]):
                line += [NOT_AVAILABLE, NOT_AVAILABLE]  # the run ended before this load step
            elif i < len(m.events):
                line += [_fmt(m.dips_rad_s[i], ".3f"), _fmt(1e3 * m.recoveries_s[i], ".0f", "no")]
            else:
                line += [NOT_AVAILABLE, NOT_AVAILABLE]
        lim = "no"
        if m.limiter_active:
            lim = (
                f"{'+'.join(flag_names(m.limiter_flags))} x{m.limiter_samples} "
                f"(last {m.limiter_last_s:.3f} s)"
            )
        line += [_fmt(m.peak_v_V, ".1f"), _fmt(m.peak_i_q_A, ".2f"), _fmt(m.rms_i_d_A, ".4f"), lim]
        if m.status != "ok":
            line[-1] += " TRIPPED" if m.status.startswith("current trip") else " DIVERGED"
        body.append(line)
    widths = [max(len(r[j]) for r in [head, *body]) for j in range(len(head))]
    lines = [
        "  ".join(
            c.ljust(wd) if j == 0 or j == len(head) - 1 else c.rjust(wd)
            for j, (c, wd) in enumerate(zip(r, widths, strict=True))
        ).rstrip()
        for r in [head, *body]
    ]
    lines.insert(1, "  ".join("-" * wd for wd in widths))
    band = rows[0].band if rows else _metrics.BAND
    lines.append(
        f"settling/recovery: within ±{100 * band:g} % of the reference until the "
        "next event or the end; 'no' = not recovered"
    )
    return "\n".join(lines)
