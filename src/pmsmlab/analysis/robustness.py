"""Robustness to parameter error: controllers designed from the nominal motor, run on drawn
plants (:mod:`pmsmlab.analysis.robustness_draws`).

Per draw, delay and controller (one executor point per draw, so that the plant's
linearization is shared by its controllers and delays):

``rho``
    Spectral radius of the exact sampled-data closed loop (:mod:`pmsmlab.analysis.linear`),
    the larger of the two operating points (the stiffness sweep's 10 rad/s, 20 N m and the
    Bode sweep's 5 rad/s, 20 N m); ``stable`` is ``rho < 1``.
``stiffness_db``, ``bode_gain_db``, ``bode_phase_deg``
    The linear prediction at the sweep frequencies (only for a stable loop: an unstable one
    has no steady state; NaN then). ``bandwidth_hz``: the first frequency where the linear
    reference → speed gain falls to −3 dB (a 400-point log grid from 0.1 Hz to 0.45/T_s,
    interpolated in log f).
tracking figures
    :func:`pmsmlab.analysis.metrics.tracking_metrics` of the tracking scenario simulated on
    the drawn plant; a run that trips or diverges is a result (``sim_status``), not a
    failure. ``sim_settles``: the run ends ``ok``, no limiter acts in its last quarter second
    (an unstable loop ends in a limit cycle on the voltage limit), and the largest speed
    error over that quarter second is below 20 % of the final reference and either within
    the 1 % band or no larger than over the quarter second before (not growing).

A seeded subset of the draws is also swept by simulation
(:func:`pmsmlab.analysis.sweep.run_sweep` with ``plant_motor``), so that measurement and
linear prediction can be compared there (:func:`run_checks`).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pmsmlab import __version__
from pmsmlab.analysis.executor import run_simulation_points
from pmsmlab.analysis.robustness_draws import (
    PARAMETERS,
    DrawSettings,
    check_subset,
    delayed_inverter,
    draw_factors,
    perturbed_motor,
)
from pmsmlab.analysis.robustness_loops import (
    _plant_models,
    linear_figures,
    tracking_figures,
)
from pmsmlab.analysis.sweep_settings import DEFAULTS, log_frequencies
from pmsmlab.errors import ParameterError, PmsmlabWarning
from pmsmlab.params import InverterParams, MotorParams, SimulationParams


@dataclass(frozen=True)
class RobustnessSettings:
    """A robustness study.

    Parameters
    ----------
    controllers : tuple of str
        Registry names (each with a linear model).
    draws : DrawSettings
        The drawn plants.
    frequencies : tuple of float
        Frequencies of the linear stiffness and Bode responses (Hz).
    check_draws : int
        Drawn plants also swept by simulation (0: none).
    check_frequencies : tuple of float
        Frequencies of those stiffness sweeps (Hz).
    modulation : str
        ``"switched"`` or ``"average"`` for every simulation.
    integrator : str
        Interval integrator of every simulation (:class:`pmsmlab.params.SimulationParams`):
        ``"exact"`` (the default here: 10-100x closer to the exact solution than RK4 and
        cheaper, which a study of thousands of runs needs) or ``"rk4"`` (the paper's
        reproduction).
    scenario : str
        The tracking scenario (a built-in name or a TOML file).
    """

    controllers: tuple[str, ...] = ("pi-1", "pi-2", "mpc-1")
    draws: DrawSettings = field(default_factory=DrawSettings)
    frequencies: tuple[float, ...] = field(default_factory=lambda: tuple(log_frequencies()))
    check_draws: int = 20
    check_frequencies: tuple[float, ...] = field(
        default_factory=lambda: tuple(log_frequencies(2.0, 200.0, 6))
    )
    modulation: str = "switched"
    integrator: str = "exact"
    scenario: str = "tracking"

    def __post_init__(self) -> None:
        cd = self.check_draws
        if isinstance(cd, bool) or not isinstance(cd, int) or cd < 0:
            raise ParameterError("check-draws", f"must be a whole number >= 0, got {cd!r}")
        SimulationParams(modulation=self.modulation, integrator=self.integrator)
        object.__setattr__(self, "controllers", tuple(self.controllers))


@dataclass
class RobustnessResult:
    """Rows of a study (one per draw, delay and controller) and of its check sweeps."""

    settings: RobustnessSettings
    factors: list[dict[str, float]]
    rows: list[dict[str, Any]]
    checks: list[dict[str, Any]]
    meta: dict[str, Any]


def robustness_point(point: dict[str, Any]) -> dict[str, Any]:
    """Every figure of one drawn plant, for each delay and controller.

    Top-level so that it pickles by name for worker processes and Dask.

    Parameters
    ----------
    point : dict
        ``motor`` (nominal), ``inverter``, ``factors``, ``delays``, ``controllers``,
        ``options`` (per controller), ``modulation``, ``scenario``, ``frequencies``,
        ``ops`` (``{"stiffness": [w_m, T_L], "bode": [w_m, T_L]}``).

    Returns
    -------
    dict
        ``{"rows": [...]}``, one per delay and controller, in that order.
    """
    from pmsmlab.control.registry import make_controller
    from pmsmlab.engine.scenario_refs import resolve_scenario

    nominal = MotorParams(**point["motor"])
    plant = perturbed_motor(nominal, point["factors"])
    inverter = InverterParams(**point["inverter"])
    sim = SimulationParams(modulation=point["modulation"], integrator=point["integrator"])
    scenario = resolve_scenario(point["scenario"])
    plants = _plant_models(plant, inverter, point["ops"])  # a delay is a closed-loop state
    rows = []
    for delay in point["delays"]:
        inv = delayed_inverter(inverter, delay)
        for name in point["controllers"]:
            opts = point["options"].get(name, {})
            with warnings.catch_warnings():  # mpc-1d without a delay: a result, not a warning
                warnings.simplefilter("ignore", PmsmlabWarning)
                ctrl = make_controller(name, nominal, inv, **opts)
                fresh = make_controller(name, nominal, inv, **opts)
            row: dict[str, Any] = {"delay_periods": delay, "controller": ctrl.name}
            row.update(linear_figures(ctrl, plants, delay, point["frequencies"]))
            row.update(tracking_figures(fresh, scenario, plant, inv, sim))
            rows.append(row)
    return {"rows": rows}


def _points(
    settings: RobustnessSettings,
    factors: list[dict[str, float]],
    motor: MotorParams,
    inverter: InverterParams,
    options: dict,
) -> list[dict]:
    from pmsmlab.control.registry import options_for

    ops = {k: [DEFAULTS[k]["w_m"], DEFAULTS[k]["T_L"]] for k in ("stiffness", "bode")}
    base = {
        "motor": dataclasses.asdict(motor),
        "inverter": dataclasses.asdict(inverter),
        "delays": list(settings.draws.delays),
        "controllers": list(settings.controllers),
        "options": {n: options_for(n, options) for n in settings.controllers},
        "modulation": settings.modulation,
        "integrator": settings.integrator,
        "scenario": settings.scenario,
        "frequencies": list(settings.frequencies),
        "ops": ops,
        "version": __version__,
    }
    return [dict(base, factors=f) for f in factors]


def _flat_row(
    i: int,
    f: dict[str, float],
    plant: MotorParams,
    r: dict[str, Any],
    frequencies: tuple[float, ...],
) -> dict[str, Any]:
    row: dict[str, Any] = {
        "draw": i,
        "delay_periods": r["delay_periods"],
        "controller": r["controller"],
    }
    row.update({f"{p}_factor": f[p] for p in PARAMETERS})
    row.update(R_ohm=plant.R, L_e_H=plant.L_e, k_e_Nm_per_A=plant.k_e, J_kgm2=plant.J)
    scalars = {
        k: v
        for k, v in r.items()
        if not isinstance(v, list) and k not in ("delay_periods", "controller")
    }
    sd = [v for v in r["stiffness_db"] if not math.isnan(v)]
    gd = [v for v in r["bode_gain_db"] if not math.isnan(v)]
    scalars["stiffness_min_db"] = min(sd) if sd else math.nan
    scalars["bode_peak_db"] = max(gd) if gd else math.nan
    scalars["verdicts_agree"] = bool(r["stable"]) == bool(r["sim_settles"])
    row.update(scalars)
    for key in ("stiffness_db", "bode_gain_db", "bode_phase_deg"):
        for fr, v in zip(frequencies, r[key], strict=True):
            row[f"{key}@{fr:.4g}Hz"] = v
    return row


def run_robustness(
    settings: RobustnessSettings,
    motor: MotorParams | None = None,
    inverter: InverterParams | None = None,
    options: dict | None = None,
    *,
    executor: str = "process",
    workers: int | None = None,
    cache_dir: str | Path | None = None,
    progress: bool = True,
) -> RobustnessResult:
    """Run the study: every draw (executor points), then the check sweeps.

    Parameters
    ----------
    settings : RobustnessSettings
        The study.
    motor : MotorParams, optional
        The nominal (design) motor; default Table I.
    inverter : InverterParams, optional
        The inverter without delay (the draws add theirs); default the paper's.
    options : dict, optional
        Controller settings (:func:`pmsmlab.control.registry.make_controller`).
    executor, workers : str, int
        See :func:`pmsmlab.analysis.executor.run_points`.
    cache_dir : path, optional
        Point cache (None: none).
    progress : bool
        Progress bar on stderr (only on a terminal).

    Returns
    -------
    RobustnessResult
    """
    motor = motor or MotorParams()
    inverter = dataclasses.replace(inverter or InverterParams(), delay=False)
    options = {k: v for k, v in (options or {}).items() if v is not None}
    factors = draw_factors(settings.draws)
    points = _points(settings, factors, motor, inverter, options)
    outcomes = run_simulation_points(
        robustness_point,
        points,
        cache_dir=cache_dir,
        executor=executor,
        workers=workers,
        progress=progress,
        desc="robustness",
    )
    rows: list[dict[str, Any]] = []
    failed = []
    for i, (f, oc) in enumerate(zip(factors, outcomes, strict=True)):
        if oc.result is None:
            failed.append({"draw": i, "error": oc.error})
            continue
        plant = perturbed_motor(motor, f)
        rows.extend(_flat_row(i, f, plant, r, settings.frequencies) for r in oc.result["rows"])
    from pmsmlab.analysis.robustness_checks import run_checks

    subset = check_subset(len(factors) - 1, settings.check_draws, settings.draws.seed)
    checks = run_checks(
        settings,
        subset,
        factors,
        rows,
        motor,
        inverter,
        options,
        executor=executor,
        workers=workers,
        cache_dir=cache_dir,
    )
    meta = {
        "pmsmlab_version": __version__,
        "motor": dataclasses.asdict(motor),
        "inverter": dataclasses.asdict(inverter),
        "controller_options": options,
        "executor": executor,
        "draws": len(factors) - 1,
        "check_subset": subset,
        "failed_points": failed,
        "cached_points": sum(1 for o in outcomes if o.cached),
    }
    return RobustnessResult(settings=settings, factors=factors, rows=rows, checks=checks, meta=meta)
