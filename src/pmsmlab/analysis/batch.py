"""Many simulations in one call, in parallel over the cores, deterministic.

:func:`simulate_many` runs a list of :class:`Job` (a controller by registry name and
options, a scenario, the plant's parameters) and returns one result per job in the order
of the jobs. Each job is an independent run of :func:`pmsmlab.engine.simulate.simulate`
(the compiled loop where the controller offers one): nothing is shared between jobs, so
the results are the same bit for bit whatever the number of workers (tested).

It lives in the analysis layer, not in the engine, because a job names its controller
(the registry is :mod:`pmsmlab.control`, above the engine). The workers are processes of
the forkserver context (:mod:`pmsmlab.analysis.executor` gives the reasons: threads in the
parent make ``fork`` unsafe), preloaded with numpy, numba, :mod:`pmsmlab.analysis.warm`
(the compiled kernels and loops loaded once in the server, inherited by every worker) and
this module.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
from collections.abc import Sequence
from typing import Any, cast

from pmsmlab.analysis.executor import START_METHOD
from pmsmlab.analysis.pool import process_pool
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.result import SimulationResult
from pmsmlab.engine.scenario import Scenario, get_scenario
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, SimulationDiverged
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    Motor,
    SensorParams,
    SimulationParams,
)

__all__ = ["Job", "run_job", "simulate_many"]


@dataclasses.dataclass(frozen=True)
class Job:
    """One simulation of a batch.

    Parameters
    ----------
    controller : str
        Registry name (``"pi-1"``, ``"mpc-1"``, ...; :mod:`pmsmlab.control.registry`).
    scenario : Scenario or str
        A scenario, or a built-in name / scenario file for
        :func:`pmsmlab.engine.scenario.get_scenario`.
    motor : Motor, optional
        The model the controller is designed from (paper Table I when omitted).
    plant_motor : Motor, optional
        The simulated motor, when it differs from the design model.
    inverter, sim, mechanics, sensors : optional
        As for :func:`pmsmlab.engine.simulate.simulate`.
    options : dict, optional
        Controller options (:func:`pmsmlab.control.registry.make_controller`).
    engine : str
        ``"auto"``, ``"compiled"`` or ``"python"`` (``simulate(engine=...)``).
    """

    controller: str
    scenario: Scenario | str
    motor: Motor | None = None
    plant_motor: Motor | None = None
    inverter: InverterParams | None = None
    sim: SimulationParams | None = None
    mechanics: MechanicsParams | None = None
    sensors: SensorParams | None = None
    options: dict[str, Any] = dataclasses.field(default_factory=dict)
    engine: str = "auto"


def run_job(job: Job) -> SimulationResult:
    """Run one job; a diverged run is returned with its ``status`` (not raised).

    Parameters
    ----------
    job : Job
        The simulation.
    """
    if not isinstance(job, Job):
        raise ParameterError("jobs", f"must be Job instances, got {type(job).__name__}")
    sc = job.scenario if isinstance(job.scenario, Scenario) else get_scenario(job.scenario)
    design = cast(Any, job.motor)  # the registry takes either motor form
    ctrl = make_controller(job.controller, design, job.inverter, **job.options)
    try:
        return simulate(
            ctrl,
            sc,
            job.plant_motor or job.motor,
            job.inverter,
            job.sim,
            mechanics=job.mechanics,
            sensors=job.sensors,
            progress=False,
            engine=job.engine,
        )
    except SimulationDiverged as exc:
        return cast(SimulationResult, exc.result)


def simulate_many(jobs: Sequence[Job], workers: int | None = None) -> list[SimulationResult]:
    """Run every job, in parallel over ``workers`` processes; results in job order.

    Parameters
    ----------
    jobs : sequence of Job
        The simulations.
    workers : int, optional
        Worker processes (default ``os.cpu_count()``, never more than the jobs); 1 runs
        them in this process.

    Returns
    -------
    list of SimulationResult
        One per job, in the order of ``jobs``; a diverged run has ``status`` other than
        ``"ok"``.

    Raises
    ------
    ParameterError
        ``workers`` not an integer >= 1, or a job not a :class:`Job` (before any run).
    """
    jobs = list(jobs)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", f"must be an integer >= 1, got {workers!r}")
    for i, job in enumerate(jobs):
        if not isinstance(job, Job):
            raise ParameterError(f"jobs[{i}]", f"must be a Job, got {type(job).__name__}")
    n = min(workers, len(jobs))
    if n <= 1:
        return [run_job(job) for job in jobs]
    ctx = multiprocessing.get_context(START_METHOD)
    if START_METHOD == "forkserver":
        ctx.set_forkserver_preload(["numpy", "numba", "pmsmlab.analysis.warm", __name__])
    with process_pool(n, ctx) as pool:
        return list(pool.map(run_job, jobs, chunksize=max(1, len(jobs) // (4 * n))))
