"""Robustness to parameter error: controllers designed from the nominal motor, run on drawn
plants (:mod:`pmsmlab.analysis.robustness_draws`). The study's tables:

``rows``, one per draw, delay and controller (one executor point per draw, so that the
plant's linearization is shared by its controllers and delays):

``rho``
    Spectral radius of the exact sampled-data closed loop (:mod:`pmsmlab.analysis.linear`),
    the larger of the two operating points (the stiffness sweep's 10 rad/s, 20 N m and the
    Bode sweep's 5 rad/s, 20 N m); ``stable`` is ``rho < 1``.
``stiffness_db``, ``bode_gain_db``, ``bode_phase_deg``
    The linear prediction at the study's frequencies (only for a stable loop: an unstable
    one has no steady state; NaN then).
``bandwidth_hz``, ``resonance_peak_db``, ``resonance_hz``
    The small-signal speed bandwidth (first −3 dB crossing of ``|ω_m/ω_ref|``) and the
    resonance peak of the same curve (:func:`pmsmlab.analysis.bandwidth.speed_bandwidth`).
tracking figures
    :func:`pmsmlab.analysis.metrics.tracking_metrics` of the tracking scenario simulated on
    the drawn plant; a run that trips or diverges is a result (``sim_status``), not a
    failure. ``sim_settles``: the run ends ``ok``, no limiter acts in its last quarter second
    (an unstable loop ends in a limit cycle on the voltage limit), and the largest speed
    error over that quarter second is below 20 % of the final reference and either within
    the 1 % band or no larger than over the quarter second before (not growing).

``checks``: a seeded subset of the draws swept by simulation (stiffness,
:func:`pmsmlab.analysis.sweep.run_sweep` with ``plant_motor``) beside the linear
prediction, on the loops the linear verdict calls stable. ``bench``: the small-signal
bandwidth of each stable loop on the nominal plant against a simulated reference sweep at
the bench amplitude (:func:`pmsmlab.analysis.bandwidth.bench_check`), where a limiter
enters. ``bands`` and ``stable_fractions`` summarize the rows.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab import __version__
from pmsmlab.analysis.executor import run_simulation_points
from pmsmlab.analysis.robustness_draws import (
    DrawSettings,
    check_subset,
    delayed_inverter,
    draw_factors,
    perturbed_motor,
)
from pmsmlab.analysis.robustness_points import (
    bench_point,
    check_point,
    display_name,
    flat_row,
    robustness_point,
)
from pmsmlab.analysis.study_budget import StudyBudget, workers_of
from pmsmlab.analysis.sweep_settings import DEFAULTS, log_frequencies
from pmsmlab.control.registry import options_for
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, MotorParams, SimulationParams

#: The kinds of linear curve in a row, and which end of a band is the worst case.
CURVES = {"stiffness_db": "min", "bode_gain_db": "max", "bode_phase_deg": "min"}
#: CPU time of one row (a drawn plant, delay and controller: its linear figures and its 3 s
#: tracking run) and of one check-sweep point, measured by benchmarks/bench_robustness.py.
ROW_CPU_S = 0.01
CHECK_POINT_CPU_S = 0.01
#: Memory this process holds per row and frequency of the linear curves (its three curve
#: values, their keys and the outcome they came in), and per row besides (bytes).
ROW_BYTES_PER_FREQUENCY = 560
ROW_BYTES = 12_000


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
        ``"exact"`` (the default here: closer to the exact solution than RK4 and cheaper,
        which a study of thousands of runs needs) or ``"rk4"``.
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

    def rows_per_draw(self) -> int:
        """Rows per drawn plant: one per delay and controller."""
        return len(self.draws.delays) * len(self.controllers)


@dataclass
class RobustnessResult:
    """The study's tables (module docstring) and what ran."""

    settings: RobustnessSettings
    factors: list[dict[str, float]]
    rows: list[dict[str, Any]]
    checks: list[dict[str, Any]]
    meta: dict[str, Any]
    bench: list[dict[str, Any]] = field(default_factory=list)


def robustness_budget(
    settings: RobustnessSettings, executor: str = "process", workers: int | None = None
) -> StudyBudget:
    """The study's time and memory before it starts (:mod:`pmsmlab.analysis.study_budget`).

    Parameters
    ----------
    settings : RobustnessSettings
        The study.
    executor, workers : str, int
        As for :func:`run_robustness`.

    Returns
    -------
    StudyBudget
        One point per draw (the nominal plant included); the check sweeps' time added.
    """
    n = settings.draws.draws + 1
    per_draw = settings.rows_per_draw()
    checks = min(settings.check_draws, n - 1) * per_draw * len(settings.check_frequencies)
    return StudyBudget(
        name="robustness",
        what=f"{n} plants (the nominal and {n - 1} drawn) x {len(settings.draws.delays)} "
        f"delays x {len(settings.controllers)} controllers = {n * per_draw} rows",
        points=n,
        cpu_s_per_point=per_draw * ROW_CPU_S + checks * CHECK_POINT_CPU_S / n,
        parent_bytes_per_point=per_draw
        * (ROW_BYTES + ROW_BYTES_PER_FREQUENCY * len(settings.frequencies)),
        worker_bytes=0.0,
        workers=workers_of(executor, workers),
        field="--draws",
        remedy="give fewer --draws, controllers or delays",
    )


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
    """Run the study: its budget checked, every draw, the check sweeps, the bench checks.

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
        The estimate line and progress bars on stderr (bars only on a terminal).

    Returns
    -------
    RobustnessResult

    Raises
    ------
    ParameterError
        The study's memory estimate exceeds the limit (before any work).
    """
    robustness_budget(settings, executor, workers).start(progress)
    motor = motor or MotorParams()
    inverter = dataclasses.replace(inverter or InverterParams(), delay=False)
    options = {k: v for k, v in (options or {}).items() if v is not None}
    factors = draw_factors(settings.draws)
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
    run: dict[str, Any] = {"cache_dir": cache_dir, "executor": executor, "workers": workers}
    draw_points = [dict(base, factors=f) for f in factors]
    outcomes = run_simulation_points(
        robustness_point, draw_points, progress=progress, desc="robustness", **run
    )
    rows: list[dict[str, Any]] = []
    failed = []
    for i, (f, oc) in enumerate(zip(factors, outcomes, strict=True)):
        if oc.result is None:
            failed.append({"draw": i, "error": oc.error})
            continue
        plant = perturbed_motor(motor, f)
        rows.extend(flat_row(i, f, plant, r, settings.frequencies) for r in oc.result["rows"])
    subset = check_subset(len(factors) - 1, settings.check_draws, settings.draws.seed)
    checks = _checks(settings, subset, factors, rows, base, options, run, progress)
    bench = _bench(settings, rows, base, options, run, progress)
    meta = {
        "pmsmlab_version": __version__,
        "motor": base["motor"],
        "inverter": base["inverter"],
        "controller_options": options,
        "executor": executor,
        "draws": len(factors) - 1,
        "check_subset": subset,
        "failed_points": failed,
        "cached_points": sum(1 for o in outcomes if o.cached),
    }
    return RobustnessResult(settings, factors, rows, checks, meta, bench)


def _checks(
    settings: RobustnessSettings,
    subset: Sequence[int],
    factors: list[dict[str, float]],
    rows: list[dict[str, Any]],
    base: dict[str, Any],
    options: dict,
    run: dict[str, Any],
    progress: bool,
) -> list[dict[str, Any]]:
    """The check sweeps: one executor point per draw of ``subset`` and delay, over the
    loops the linear verdict calls stable (an unstable loop has no steady state)."""
    stable = {(r["draw"], r["delay_periods"], r["controller"]) for r in rows if r["stable"]}
    motor, inverter = MotorParams(**base["motor"]), InverterParams(**base["inverter"])
    points = []
    for i in subset:
        for delay in settings.draws.delays:
            inv = delayed_inverter(inverter, delay)
            names = [
                n
                for n in settings.controllers
                if (i, delay, display_name(n, motor, inv, options)) in stable
            ]
            if names:
                points.append(
                    {
                        "draw": i,
                        "delay": delay,
                        "factors": factors[i],
                        "controllers": names,
                        "options": {n: options_for(n, options) for n in names},
                        "frequencies": list(settings.check_frequencies),
                        **{k: base[k] for k in ("motor", "inverter", "modulation")},
                        **{k: base[k] for k in ("integrator", "version")},
                    }
                )
    outcomes = run_simulation_points(
        check_point, points, progress=progress, desc="robustness checks", **run
    )
    out: list[dict[str, Any]] = []
    for pt, oc in zip(points, outcomes, strict=True):
        if oc.result is not None:
            out.extend(oc.result["rows"])
            continue
        failed = {"draw": pt["draw"], "delay_periods": pt["delay"], "frequency_hz": math.nan}
        out.extend(dict(failed, controller=n, error=oc.error) for n in pt["controllers"])
    return out


def _bench(
    settings: RobustnessSettings,
    rows: list[dict[str, Any]],
    base: dict[str, Any],
    options: dict,
    run: dict[str, Any],
    progress: bool,
) -> list[dict[str, Any]]:
    """The bench-amplitude checks of the stable loops on the nominal plant (draw 0)."""
    nominal = {(r["delay_periods"], r["controller"]): r for r in rows if r["draw"] == 0}
    motor, inverter = MotorParams(**base["motor"]), InverterParams(**base["inverter"])
    points, keys = [], []
    for delay in settings.draws.delays:
        for name in settings.controllers:
            shown = display_name(name, motor, delayed_inverter(inverter, delay), options)
            r = nominal.get((delay, shown))
            if r is None or not r["stable"] or not math.isfinite(r["bandwidth_hz"]):
                continue
            bw = [r["bandwidth_hz"], r["resonance_peak_db"], r["resonance_hz"]]
            points.append(
                {
                    "controller": name,
                    "options": options_for(name, options),
                    "delay": delay,
                    "bandwidth": bw,
                    **{k: base[k] for k in ("motor", "inverter", "integrator", "version")},
                }
            )
            keys.append(
                {
                    "delay_periods": delay,
                    "controller": shown,
                    "bandwidth_hz": bw[0],
                    "resonance_peak_db": bw[1],
                    "resonance_hz": bw[2],
                }
            )
    outcomes = run_simulation_points(
        bench_point, points, progress=progress, desc="bench checks", **run
    )
    return [
        dict(k, **(o.result or {"error": o.error})) for k, o in zip(keys, outcomes, strict=True)
    ]


def curve(row: dict[str, Any], key: str, frequencies: Sequence[float]) -> np.ndarray:
    """The linear curve ``key`` of one row at ``frequencies``.

    Parameters
    ----------
    row : dict
        A row of the study.
    key : str
        A key of :data:`CURVES`.
    frequencies : sequence of float
        The study's frequencies (Hz).
    """
    return np.array([row[f"{key}@{f:.4g}Hz"] for f in frequencies], dtype=float)


def bands(
    rows: list[dict[str, Any]], key: str, frequencies: Sequence[float]
) -> dict[tuple[str, int], dict[str, Any]]:
    """5-95 % band, median, worst case and nominal curve of ``key`` per controller and
    delay, over the stable drawn plants (draw 0, the nominal plant, is the nominal curve and
    not in the band).

    Parameters
    ----------
    rows : list of dict
        The study's rows.
    key : str
        A key of :data:`CURVES`.
    frequencies : sequence of float
        The study's frequencies (Hz).

    Returns
    -------
    dict
        ``{(controller, delay): {"p5", "p50", "p95", "worst", "nominal": list of float,
        "n": int}}``; the worst case is the lowest stiffness or phase, the highest gain, per
        frequency. Groups without a stable drawn plant have NaN curves and ``n = 0``.
    """
    groups: dict[tuple[str, int], dict[str, Any]] = {}
    for r in rows:
        g = groups.setdefault(
            (r["controller"], r["delay_periods"]), {"curves": [], "nominal": None}
        )
        c = curve(r, key, frequencies)
        if r["draw"] == 0:
            g["nominal"] = c
        elif r["stable"]:
            g["curves"].append(c)
    out = {}
    nan = np.full(len(frequencies), math.nan)
    for k, g in groups.items():
        nominal = g["nominal"] if g["nominal"] is not None else nan
        if g["curves"]:
            a = np.vstack(g["curves"])
            p5, p50, p95 = np.percentile(a, [5, 50, 95], axis=0)
            worst = a.min(axis=0) if CURVES[key] == "min" else a.max(axis=0)
        else:
            p5 = p50 = p95 = worst = nan
        out[k] = {
            "p5": p5.tolist(),
            "p50": p50.tolist(),
            "p95": p95.tolist(),
            "worst": worst.tolist(),
            "nominal": nominal.tolist(),
            "n": len(g["curves"]),
        }
    return out


def stable_fractions(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Stable share of the drawn plants per controller and delay (draw 0 left out).

    Parameters
    ----------
    rows : list of dict
        The study's rows.

    Returns
    -------
    list of dict
        ``controller, delay_periods, draws, stable, stable_fraction, sim_settles,
        verdicts_agree`` in the order first met.
    """
    acc: dict[tuple[str, int], list[int]] = {}
    for r in rows:
        if r["draw"] == 0:
            continue
        a = acc.setdefault((r["controller"], r["delay_periods"]), [0, 0, 0, 0])
        a[0] += 1
        a[1] += bool(r["stable"])
        a[2] += bool(r["sim_settles"])
        a[3] += bool(r["verdicts_agree"])
    return [
        {
            "controller": c,
            "delay_periods": d,
            "draws": n,
            "stable": s,
            "stable_fraction": s / n,
            "sim_settles": st,
            "verdicts_agree": ag,
        }
        for (c, d), (n, s, st, ag) in acc.items()
    ]


def settings_dict(settings: RobustnessSettings) -> dict[str, Any]:
    """The study's settings as plain data (for the JSON file).

    Parameters
    ----------
    settings : RobustnessSettings
        The study.
    """
    d = dataclasses.asdict(settings)
    d["draws"]["ranges"] = {k: list(v) for k, v in settings.draws.ranges.items()}
    return d
