"""What ``run.json`` records of a reproduction run: the settings, the software, the commit."""

from __future__ import annotations

import dataclasses
import os
import platform
import subprocess
import sys
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from pmsmlab import __version__
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.report import claims as cl
from pmsmlab.report import layout
from pmsmlab.report.stages import Run, Sweeps


def run_meta(
    run: Run,
    pipeline: dict[str, Any],
    sw: Sweeps,
    quick: bool,
    command: Sequence[str] | None,
    started: str,
    results: list[cl.ClaimResult],
    plant: tuple[MotorParams, InverterParams, SimulationParams],
) -> dict[str, Any]:
    """The content of ``run.json`` (the stage times and the file list are added last).

    Parameters
    ----------
    run : Run
        The run (executor, cache, figures kept).
    pipeline : dict
        The resolution (:class:`pmsmlab.report.reproduce.PipelineSettings` as a dict).
    sw : Sweeps
        The sweeps' settings and results.
    quick : bool
        A quick run.
    command : sequence of str, optional
        The command line.
    started : str
        Start time (ISO 8601).
    results : list of ClaimResult
        The verdicts.
    plant : (MotorParams, InverterParams, SimulationParams)
        The plant and simulation settings.

    Returns
    -------
    dict
    """
    motor, inverter, sim = plant
    st, bo, hs = (sw.tables[k].result for k in ("stiffness", "bode", "high_speed"))
    return {
        "pmsmlab_version": __version__,
        "git": _git_commit(),
        "started": started,
        "command": list(command) if command is not None else None,
        "quick": quick,
        "pipeline": pipeline,
        "executor": run.executor,
        "workers": run.workers,
        "cache_dir": str(run.cache.directory) if run.cache is not None else None,
        "versions": _versions(),
        "cpu_count": os.cpu_count(),
        "motor": dataclasses.asdict(motor),
        "inverter": dataclasses.asdict(inverter),
        "simulation": dataclasses.asdict(sim),
        "controllers": {
            "tracking": list(layout.TRACKING),
            "stiffness": list(layout.STIFFNESS),
            "bode": list(layout.BODE),
            "controller_options": "registry defaults "
            "(the paper's: PI forward Euler, i_q* limit 20 A, no feed-forward; "
            "MPC N = 8, M = 2, λ_id = 1, λ_ω = 0.1, γ = 0.5/200²; ±200 V)",
        },
        "sweeps": {
            "stiffness": dataclasses.asdict(sw.stiffness),
            "bode": dataclasses.asdict(sw.bode),
            "pi1_amplitude_check": _asdict(sw.amplitude),
            "pi1_high_speed": _asdict(sw.high_speed),
        },
        "operating_points": {"stiffness": st.operating, "bode": bo.operating},
        "cached_points": {"stiffness": st.meta["cached_points"], "bode": bo.meta["cached_points"]},
        "failed_points": sum(r.meta["failed_points"] for r in (st, bo, hs)),
        "counts": cl.counts(results),
        "figures_skipped_unchanged": run.figures_skipped,
    }


def _asdict(settings: Any) -> dict[str, Any] | None:
    return dataclasses.asdict(settings) if settings is not None else None


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("numpy", "scipy", "numba", "matplotlib", "tqdm"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        r = subprocess.run(
            ["git", "-C", str(here), "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() or None if r.returncode == 0 else None
