"""Tables over the rows of a robustness study: the check sweeps (measurement against the
linear prediction on a subset of the draws), the bands of the linear responses and the stable
fraction per controller."""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pmsmlab.analysis.robustness_draws import delayed_inverter, perturbed_motor
from pmsmlab.errors import PmsmlabWarning
from pmsmlab.params import InverterParams, MotorParams

if TYPE_CHECKING:
    from pmsmlab.analysis.robustness import RobustnessSettings

#: The kinds of linear curve in a row, and which end of a band is the worst case.
CURVES = {"stiffness_db": "min", "bode_gain_db": "max", "bode_phase_deg": "min"}


def run_checks(
    settings: RobustnessSettings,
    subset: Sequence[int],
    factors: list[dict[str, float]],
    rows: list[dict[str, Any]],
    motor: MotorParams,
    inverter: InverterParams,
    options: dict,
    *,
    executor: str = "process",
    workers: int | None = None,
    cache_dir: str | Path | None = None,
) -> list[dict[str, Any]]:
    """Stiffness sweeps by simulation on the drawn plants of ``subset``.

    Only the (draw, delay, controller) combinations the linear verdict calls stable are
    swept (an unstable loop has no steady state to measure; its tracking run shows the
    divergence). One executor point per draw and delay (:func:`check_point`: a serial
    :func:`pmsmlab.analysis.sweep.run_sweep` with ``plant_motor``), so that a process pool
    or a Dask cluster is started once for the whole subset.

    Parameters
    ----------
    settings : RobustnessSettings
        The study (check frequencies, modulation, controllers, delays).
    subset : sequence of int
        Draw numbers.
    factors : list of dict
        Every draw's factors.
    rows : list of dict
        The study's rows (``draw``, ``delay_periods``, ``controller``, ``stable``).
    motor : MotorParams
        Nominal motor.
    inverter : InverterParams
        Inverter without delay.
    options : dict
        Controller settings.
    executor, workers : str, int
        See :func:`pmsmlab.analysis.executor.run_points`.
    cache_dir : path, optional
        Point cache (None: none).

    Returns
    -------
    list of dict
        One per swept point: ``draw, delay_periods, controller, frequency_hz``, measured and
        predicted stiffness (dB) and phase (deg), ``delta_db``, ``delta_deg``, ``thd``,
        ``limiters``, ``error``.
    """
    from pmsmlab import __version__
    from pmsmlab.analysis.executor import run_simulation_points
    from pmsmlab.control.registry import options_for

    stable = {(r["draw"], r["delay_periods"], r["controller"]) for r in rows if r["stable"]}
    points: list[dict[str, Any]] = []
    for i in subset:
        for delay in settings.draws.delays:
            inv = delayed_inverter(inverter, delay)
            names = [
                n
                for n in settings.controllers
                if (i, delay, _display(n, motor, inv, options)) in stable
            ]
            if names:
                points.append(
                    {
                        "draw": i,
                        "delay": delay,
                        "factors": factors[i],
                        "controllers": names,
                        "options": {n: options_for(n, options) for n in names},
                        "motor": dataclasses.asdict(motor),
                        "inverter": dataclasses.asdict(inverter),
                        "frequencies": list(settings.check_frequencies),
                        "modulation": settings.modulation,
                        "integrator": settings.integrator,
                        "version": __version__,
                    }
                )
    if not points:
        return []
    outcomes = run_simulation_points(
        check_point,
        points,
        cache_dir=cache_dir,
        executor=executor,
        workers=workers,
        progress=False,
        desc="robustness checks",
    )
    out: list[dict[str, Any]] = []
    for pt, oc in zip(points, outcomes, strict=True):
        if oc.result is None:
            out.extend(
                {
                    "draw": pt["draw"],
                    "delay_periods": pt["delay"],
                    "controller": n,
                    "frequency_hz": math.nan,
                    "error": oc.error,
                }
                for n in pt["controllers"]
            )
        else:
            out.extend(oc.result["rows"])
    return out


def check_point(point: dict[str, Any]) -> dict[str, Any]:
    """The stiffness sweep of one drawn plant and delay (serial, in this process).

    Top-level so that it pickles by name for worker processes and Dask.

    Parameters
    ----------
    point : dict
        ``draw, delay, factors, controllers, options, motor, inverter, frequencies,
        modulation, integrator``.

    Returns
    -------
    dict
        ``{"rows": [...]}`` as :func:`run_checks` returns them.
    """
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep

    motor = MotorParams(**point["motor"])
    inv = delayed_inverter(InverterParams(**point["inverter"]), point["delay"])
    sw = SweepSettings(
        kind="stiffness",
        frequencies=tuple(point["frequencies"]),
        modulation=point["modulation"],
        integrator=point["integrator"],
    )
    opts: dict[str, Any] = {}
    for o in point["options"].values():
        opts.update(o)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PmsmlabWarning)
        res = run_sweep(
            sw,
            point["controllers"],
            motor,
            inv,
            opts,
            executor="serial",
            progress=False,
            plant_motor=perturbed_motor(motor, point["factors"]),
        )
    return {
        "rows": [
            _check_row(point["draw"], point["delay"], p) for p in res.points if not p.trace_only
        ]
    }


def _display(name: str, motor: MotorParams, inverter: InverterParams, options: dict) -> str:
    from pmsmlab.control.registry import make_controller, options_for

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PmsmlabWarning)
        return make_controller(name, motor, inverter, **options_for(name, options)).name


def _check_row(draw: int, delay: int, p: Any) -> dict[str, Any]:
    meas = 1.0 / p.measured if p.measured and not np.isnan(p.measured) else complex(math.nan)
    pred = 1.0 / p.predicted
    m_db = 20 * math.log10(abs(meas)) if abs(meas) > 0 else math.nan
    p_db = 20 * math.log10(abs(pred))
    d_deg = (math.degrees(np.angle(meas) - np.angle(pred)) + 180.0) % 360.0 - 180.0
    return {
        "draw": draw,
        "delay_periods": delay,
        "controller": p.controller,
        "frequency_hz": p.frequency_hz,
        "stiffness_db": m_db,
        "predicted_stiffness_db": p_db,
        "phase_deg": math.degrees(np.angle(meas)),
        "predicted_phase_deg": math.degrees(np.angle(pred)),
        "delta_db": m_db - p_db,
        "delta_deg": d_deg,
        "thd": p.thd,
        "limiters": p.limiters,
        "error": p.error or "",
    }


def curve(row: dict[str, Any], key: str, frequencies: Sequence[float]) -> np.ndarray:
    """The linear curve ``key`` of one row at ``frequencies``.

    Parameters
    ----------
    row : dict
        A row of the study (:func:`pmsmlab.analysis.robustness.run_robustness`).
    key : str
        ``"stiffness_db"``, ``"bode_gain_db"`` or ``"bode_phase_deg"``.
    frequencies : sequence of float
        The study's frequencies (Hz).

    Returns
    -------
    numpy.ndarray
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


def nominal_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of draw 0 (the nominal plant).

    Parameters
    ----------
    rows : list of dict
        The study's rows.

    Returns
    -------
    list of dict
    """
    return [r for r in rows if r["draw"] == 0]


def settings_dict(settings: RobustnessSettings) -> dict[str, Any]:
    """The study's settings as plain data (for the JSON file).

    Parameters
    ----------
    settings : RobustnessSettings
        The study.

    Returns
    -------
    dict
    """
    d = dataclasses.asdict(settings)
    d["draws"]["ranges"] = {k: list(v) for k, v in settings.draws.ranges.items()}
    return d
