"""The scriptable API behind the command line.

>>> from pmsmlab.api import simulate, make_controller, tracking
>>> result = simulate(make_controller("open-loop"), tracking())
"""

from __future__ import annotations

import shutil
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.analysis.limiters import limiter_summary, unstable_design
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.budget import check_run_memory, gib, logged_intervals
from pmsmlab.engine.result import SimulationResult, file_bytes
from pmsmlab.engine.scenario import Scenario, get_scenario, large_step, tracking
from pmsmlab.engine.scenario_refs import resolve_scenario
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import PmsmlabError, PmsmlabWarning, RunInterrupted, SimulationDiverged
from pmsmlab.observers.config import with_model
from pmsmlab.outdir import claim
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SensorParams,
    SimulationParams,
)
from pmsmlab.report.figure_process import FigureProcess, FigureProcessError
from pmsmlab.report.figures import plot_tracking
from pmsmlab.runs import run_record

__all__ = [
    "make_controller",
    "run_simulation",
    "simulate",
    "tracking",
    "large_step",
    "get_scenario",
    "MotorParams",
    "InverterParams",
    "SimulationParams",
    "MechanicsParams",
    "SensorParams",
    "Scenario",
    "SimulationResult",
]


def run_simulation(
    scenario: str | Scenario,
    controller: str,
    out_dir: str | Path,
    motor: MotorParams | None = None,
    inverter: InverterParams | None = None,
    sim: SimulationParams | None = None,
    t_end: float | None = None,
    plot: bool = True,
    plant_motor: MotorParams | None = None,
    force: bool = False,
    report: Callable[[str], None] | None = None,
    mechanics: MechanicsParams | None = None,
    sensors: SensorParams | None = None,
    observer: Any = None,
    figure: FigureProcess | None = None,
    **options,
) -> list[Path]:
    """Simulate and write ``simulation.csv``, ``simulation.json`` (every parameter and the
    version), ``simulation_phase_currents.csv`` (switched mode) and ``simulation.png`` into
    ``out_dir``. On divergence or Ctrl-C (:class:`~pmsmlab.errors.RunInterrupted`) the
    partial run is written, then the exception re-raised.

    Parameters
    ----------
    scenario : str or Scenario
        A built-in name, a scenario file (``FILE.toml``) or a scenario.
    controller : str
        A registry name or a user controller reference (``my_ctrl.py:make``).
    out_dir : str or Path
        The output folder, claimed with :func:`pmsmlab.outdir.claim` (a folder holding
        another run's results is refused unless ``force``).
    motor : MotorParams or SalientMotorParams, optional
        The nominal model the controller is designed from (paper Table I).
    inverter, sim : optional
        Inverter and simulation parameters; the paper's defaults when omitted.
    t_end : float, optional
        Another duration (s).
    plot : bool
        Also draw ``simulation.png``.
    plant_motor : MotorParams or SalientMotorParams, optional
        The motor simulated; default ``motor`` (no model mismatch).
    force : bool
        Replace another run's results in ``out_dir``.
    report : callable, optional
        Called with a one-line summary of limiter use at the end of the run (a limiter
        active in most of the run is a :class:`~pmsmlab.errors.PmsmlabWarning` instead).
    mechanics : MechanicsParams, optional
        A two-mass shaft: the controller is designed on its rigid equivalent and the CSV
        gains the load-side speed.
    sensors : SensorParams, optional
        An encoder, current ADC and noise between plant and controller.
    observer : ObserverConfig, optional
        An observer between the sensors and the controller (its model: ``motor`` unless it
        names one); the CSV gains the estimate and the angle error.
    figure : FigureProcess, optional
        A child process started earlier (:mod:`pmsmlab.report.figure_process`) that draws
        ``simulation.png`` while the CSV files are written; default: drawn here.
    **options
        Controller options (:func:`pmsmlab.control.registry.make_controller`).

    Returns
    -------
    list of Path
        The files written.

    Examples
    --------
    >>> import tempfile
    >>> out = tempfile.mkdtemp()
    >>> files = run_simulation("tracking", "pi-1", out, t_end=0.2, plot=False)
    >>> sorted(p.name for p in files)
    ['simulation.csv', 'simulation.json', 'simulation_phase_currents.csv']
    """
    motor = motor or MotorParams()
    inverter = inverter or InverterParams()
    sc = resolve_scenario(scenario, t_end)
    design = motor if mechanics is None else mechanics.rigid_equivalent(motor)
    ctrl = make_controller(controller, design, inverter, **options)
    record = run_record(controller, options, motor)
    plant = plant_motor or motor
    settings = {
        "scenario": sc.describe(),
        "controller": ctrl.describe(),
        "plot": plot,
        "motor": plant,
        "design_motor": motor,
        "inverter": inverter,
        "sim": sim,
        "mechanics": mechanics,
        "sensors": sensors,
        "observer": None if observer is None else observer.describe(),
    }
    with claim(out_dir, "simulate", settings, force=force) as od:
        n = _check_budget(out_dir, ctrl, sc, inverter, sim or SimulationParams(), sensors)
        _check_replay_length(ctrl, n, options.get("replay"))
        warn_if_unstable(ctrl, plant, inverter, sc)
        try:
            result = simulate(
                ctrl,
                sc,
                plant,
                inverter,
                sim,
                mechanics=mechanics,
                sensors=sensors,
                observer=with_model(observer, design),
            )
            result.settings["run"] = record
        except (SimulationDiverged, RunInterrupted) as exc:
            od.status = "diverged" if isinstance(exc, SimulationDiverged) else "interrupted"
            if isinstance(exc.result, SimulationResult):
                exc.result.settings["run"] = record
                _write(exc.result, out_dir, sc, plot, figure)
            raise
        paths = _write(result, out_dir, sc, plot, figure)
    report_limiters(ctrl.name, result.flags, report)
    return paths


def warn_if_unstable(ctrl, motor: MotorParams, inverter: InverterParams, sc: Scenario) -> None:
    """Warn when the controller's linear closed loop is unstable at the scenario's end point
    (final speed reference and load).

    Parameters
    ----------
    ctrl : Controller
        The controller (one without a linear model is not checked).
    motor, inverter : MotorParams, InverterParams
        The plant.
    sc : Scenario
        Its reference and load at ``t_end`` give the operating point.
    """

    w_m = float(np.asarray(sc.speed_ref(np.array([sc.t_end])))[0])
    T_L = float(np.asarray(sc.load(np.array([sc.t_end]), w_m)).reshape(-1)[0])
    why = unstable_design(ctrl, motor, inverter, w_m, T_L)
    if why is not None:
        warnings.warn(why, PmsmlabWarning, stacklevel=2)


def report_limiters(name: str, flags, report: Callable[[str], None] | None) -> None:
    """Summarize limiter use: a warning if one acted in most of the run, else ``report``.

    Parameters
    ----------
    name : str
        The controller.
    flags : numpy.ndarray
        Per-period ``LIMIT_*`` bits of the run.
    report : callable or None
        Receives the summary line when no limiter dominated.
    """

    line, mostly = limiter_summary(name, flags)
    if mostly:
        warnings.warn(line, PmsmlabWarning, stacklevel=2)
    elif report is not None:
        report(line)


def _check_budget(
    out_dir: str | Path,
    ctrl,
    sc: Scenario,
    inverter: InverterParams,
    sim: SimulationParams,
    sensors: SensorParams | None = None,
) -> int:
    """Refuse a run whose arrays exceed the memory limit or whose files exceed the disk."""

    n = check_run_memory(ctrl, sc, inverter, sim, sensors)
    need = file_bytes(n, logged_intervals(inverter, sim.modulation))
    free = shutil.disk_usage(out_dir).free
    if need > free:
        raise PmsmlabError(
            f"--out {out_dir}: the files of a {sc.t_end:g} s run need about "
            f"{gib(need)}, the disk has {gib(free)} free; shorten --t-end or "
            "use --modulation average"
        )
    return n


def _check_replay_length(ctrl, n: int, source) -> None:
    """Warn when a replayed sequence is shorter or longer than the run."""

    seq = getattr(ctrl, "sequence", None) if isinstance(ctrl, OpenLoop) else None
    if seq is None or seq.shape[0] == n:
        return
    rows = seq.shape[0]
    what = (
        f"the last row is held for the remaining {n - rows} periods"
        if rows < n
        else f"the last {rows - n} rows are not used"
    )
    warnings.warn(
        f"replay {source or 'sequence'}: {rows} rows for a run of {n} periods; {what}",
        PmsmlabWarning,
        stacklevel=3,
    )


def _write(
    result: SimulationResult,
    out_dir: str | Path,
    sc: Scenario,
    plot: bool,
    figure: FigureProcess | None,
) -> list[Path]:
    """Write the run's files and, with ``plot``, its figure (in ``figure`` when given: the
    runs are sent before the CSV files are written, the figure is waited for after)."""
    stem = Path(out_dir) / "simulation"
    title = f"{result.settings['controller']['name']}, {sc.name} scenario"
    if plot and figure is not None:
        figure.send([result], stem, events=sc.events, title=title)
    paths = result.write(out_dir)
    if not plot:
        return paths
    if figure is None:
        return paths + plot_tracking([result], stem, events=sc.events, title=title)
    try:
        return paths + figure.wait()
    except FigureProcessError as exc:
        done = ", ".join(p.name for p in paths)
        raise FigureProcessError(f"{exc} ({done} written to {out_dir})") from None
