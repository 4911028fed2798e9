"""The scriptable API behind the command line.

>>> from pmsmlab.api import simulate, make_controller, tracking
>>> result = simulate(make_controller("open-loop"), tracking())
"""

from __future__ import annotations

from pathlib import Path

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.result import SimulationResult
from pmsmlab.engine.scenario import Scenario, get_scenario, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import SimulationDiverged
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SensorParams,
    SimulationParams,
)

__all__ = ["make_controller", "run_simulation", "simulate", "tracking", "get_scenario",
           "MotorParams", "InverterParams", "SimulationParams", "MechanicsParams",
           "SensorParams", "Scenario",
           "SimulationResult"]


def run_simulation(scenario: str | Scenario, controller: str, out_dir: str | Path,
                   motor: MotorParams | None = None, inverter: InverterParams | None = None,
                   sim: SimulationParams | None = None, t_end: float | None = None,
                   plot: bool = True, mechanics: MechanicsParams | None = None,
                   sensors: SensorParams | None = None,
                   **options) -> list[Path]:
    """Simulate and write ``simulation.csv``, ``simulation.json`` (every parameter and the
    version), ``simulation_phase_currents.csv`` (switched mode) and ``simulation.png`` into
    ``out_dir``. On divergence the partial run is written, then the error re-raised.
    ``sensors`` puts an encoder, current ADC and noise between plant and controller.

    ``mechanics`` (optional) is a two-mass shaft: the controller is designed on its rigid
    equivalent and the CSV gains the load-side speed. Returns the paths written.
    """
    motor = motor or MotorParams()
    inverter = inverter or InverterParams()
    sc = get_scenario(scenario, t_end) if isinstance(scenario, str) else scenario
    design = motor if mechanics is None else mechanics.rigid_equivalent(motor)
    ctrl = make_controller(controller, design, inverter, **options)
    try:
        result = simulate(ctrl, sc, motor, inverter, sim, mechanics=mechanics,
                          sensors=sensors)
    except SimulationDiverged as exc:
        if isinstance(exc.result, SimulationResult):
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
