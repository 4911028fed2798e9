"""The scriptable API behind the command line.

>>> from pmsmlab.api import simulate, make_controller, tracking
>>> result = simulate(make_controller("open-loop"), tracking())
"""

from __future__ import annotations

from pathlib import Path

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.result import SimulationResult
from pmsmlab.engine.scenario import Scenario, get_scenario, large_step, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import SimulationDiverged
from pmsmlab.params import InverterParams, MotorParams, SimulationParams

__all__ = ["make_controller", "run_simulation", "simulate", "tracking", "large_step",
           "get_scenario", "MotorParams", "InverterParams", "SimulationParams", "Scenario",
           "SimulationResult"]


def run_simulation(scenario: str | Scenario, controller: str, out_dir: str | Path,
                   motor: MotorParams | None = None, inverter: InverterParams | None = None,
                   sim: SimulationParams | None = None, t_end: float | None = None,
                   plot: bool = True, plant_motor: MotorParams | None = None,
                   **options) -> list[Path]:
    """Simulate and write ``simulation.csv``, ``simulation.json`` (every parameter and the
    version), ``simulation_phase_currents.csv`` (switched mode) and ``simulation.png`` into
    ``out_dir``. On divergence the partial run is written, then the error re-raised.

    Parameters
    ----------
    scenario : str or Scenario
        A built-in name, a scenario file (``FILE.toml``) or a scenario.
    controller : str
        A registry name or a user controller reference (``my_ctrl.py:make``).
    out_dir : str or Path
        Output folder.
    motor : MotorParams, optional
        The nominal model the controller is designed from (paper Table I).
    inverter, sim : optional
        Inverter and simulation parameters.
    t_end : float, optional
        Another duration (s).
    plot : bool
        Write ``simulation.png``.
    plant_motor : MotorParams, optional
        The motor simulated; default ``motor`` (no model mismatch).
    **options
        Controller options.

    Returns
    -------
    list of Path
        The paths written.
    """
    from pmsmlab.engine.scenario_file import resolve_scenario
    from pmsmlab.runs import run_record

    motor = motor or MotorParams()
    inverter = inverter or InverterParams()
    sc = resolve_scenario(scenario, t_end)
    ctrl = make_controller(controller, motor, inverter, **options)
    record = run_record(controller, options, motor)
    try:
        result = simulate(ctrl, sc, plant_motor or motor, inverter, sim)
        result.settings["run"] = record
    except SimulationDiverged as exc:
        if isinstance(exc.result, SimulationResult):
            exc.result.settings["run"] = record
            exc.result.write(out_dir)
            if plot:
                _plot(exc.result, out_dir, sc)
        raise
    paths = result.write(out_dir)
    if plot:
        paths += _plot(result, out_dir, sc)
    return paths


def _plot(result: SimulationResult, out_dir: str | Path, sc: Scenario) -> list[Path]:
    from pmsmlab.report.figures import plot_tracking

    name = result.settings["controller"]["name"]
    return plot_tracking([result], Path(out_dir) / "simulation", events=sc.events,
                         title=f"{name}, {sc.name} scenario")
