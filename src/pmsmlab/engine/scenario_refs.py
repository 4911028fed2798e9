"""What a ``--scenario`` value names (a built-in scenario file, a TOML file, a Python
scenario), and the operating point a sweep holds after a scenario.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from importlib.resources import files
from pathlib import Path
from typing import Any

from pmsmlab.engine.scenario import SCENARIOS, Scenario, get_scenario
from pmsmlab.engine.scenario_file import (
    FileScenario,
    Profile,
    RampsAndTable,
    load_scenario_file,
    parse,
)
from pmsmlab.errors import ParameterError, PmsmlabError
from pmsmlab.params.validation import finite, positive
from pmsmlab.plant.dynamometer import Dynamometer
from pmsmlab.plant.load import LoadTorque


def builtin_scenarios() -> dict[str, Path]:
    """The scenario files shipped with the package, by name (``tracking``, ...).

    Returns
    -------
    dict of str to Path
        Sorted by name; each file lives in the package's ``scenarios/`` folder.
    """
    folder = Path(str(files("pmsmlab") / "scenarios"))
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def _is_file_reference(ref: str) -> bool:
    return ref.endswith(".toml") or "/" in ref or "\\" in ref


def resolve_scenario(ref: str | Scenario, t_end: float | None = None) -> Scenario:
    """The scenario a ``--scenario`` value names: a built-in name or a TOML file.

    Parameters
    ----------
    ref : str or Scenario
        ``"tracking"`` (a file shipped with the package, or else a scenario of
        :data:`pmsmlab.engine.scenario.SCENARIOS`), ``"path/to/file.toml"``, or a scenario.
    t_end : float, optional
        Another duration (s); the parts are kept, cut at the new end.

    Returns
    -------
    Scenario
        A :class:`FileScenario` unless a Python-only scenario or object was given.

    Raises
    ------
    PmsmlabError
        An unknown name, or a file that cannot be read or does not validate.
    """

    if isinstance(ref, Scenario):
        sc = ref
    elif _is_file_reference(str(ref)):
        sc = load_scenario_file(ref)
    else:
        shipped = builtin_scenarios()
        if ref in shipped:
            sc = load_scenario_file(shipped[ref])
            sc = dataclasses.replace(sc, source=f"built-in {ref}")
        elif ref in SCENARIOS:
            return get_scenario(ref, t_end)
        else:
            valid = sorted(set(shipped) | set(SCENARIOS))
            raise PmsmlabError(
                f"scenario: unknown {ref!r} (valid: {', '.join(valid)}, or a FILE.toml)"
            )
    if t_end is None:
        return sc
    t_end = positive("t_end", t_end)
    if isinstance(sc, FileScenario):
        return sc.with_t_end(t_end)
    return dataclasses.replace(sc, t_end=t_end)


def _constant_from(part: Any) -> float:
    """When (s) a speed reference or load stops changing with time (``inf``: never)."""
    if isinstance(part, Profile):
        return part.constant_from()
    if getattr(part, "A", 0.0) != 0.0:
        return math.inf
    func = getattr(part, "func", None)
    if func is not None and not isinstance(func, RampsAndTable):
        return math.inf
    t_c = max([0.0] + [t for t, _ in part.steps])
    return t_c if func is None else max(t_c, func.profile.constant_from())


def sweep_operating_point(scenario: Scenario) -> tuple[float, float]:
    """The operating point a sweep holds after running ``scenario``: ``(w_m, T_L)``.

    The sweep runs the scenario from rest, holds its final reference and load while the
    drive settles, and injects its sinusoid on top (:func:`pmsmlab.analysis.sweep.
    run_sweep`). So both must be constant from ``t_end`` on: no sine, every step, ramp and
    table row by ``t_end``, and no speed-dependent load (the linear prediction takes the
    load as a constant).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    w_m, T_L : float
        Speed reference (rad/s) and load torque (N m) from ``t_end`` on.

    Raises
    ------
    ParameterError
        If the reference or the load still changes after ``t_end``.
    """
    t_end = scenario.t_end
    for what, part in (("speed_ref", scenario.speed_ref), ("load", scenario.load)):
        if _constant_from(part) > t_end:
            raise ParameterError(
                f"{scenario.name}: {what}",
                "must be constant from t_end on "
                "to be a sweep's operating point (no sine; steps, ramps and "
                "table rows by t_end)",
            )
    if scenario.load.b_1 != 0.0 or scenario.load.b_2 != 0.0:
        raise ParameterError(
            f"{scenario.name}: load.b_1, b_2",
            "a speed-dependent load "
            "cannot be a sweep's operating point (its linear prediction "
            "takes the load as a constant)",
        )
    w_m = float(scenario.speed_ref(t_end))
    return w_m, float(scenario.load(t_end, w_m))


def with_dynamometer(sc: Scenario, w: float) -> Scenario:
    """``sc`` with the shaft held at ``w`` (rad/s) by a dynamometer instead of its load
    (``simulate --dyno-speed W``); a file scenario stays one, the dynamometer in its data
    (so that ``--from-result`` repeats it).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    w : float
        Speed (rad/s), finite.
    """

    w = finite("dynamometer.speed", w)
    if isinstance(sc, FileScenario):
        data = copy.deepcopy(sc.data)
        data["load"] = {}
        data["dynamometer"] = {"steps": [[0.0, w]]}
        return parse(data, source=sc.source).with_t_end(sc.t_end)
    return dataclasses.replace(
        sc, load=LoadTorque(), events=(), dynamometer=Dynamometer.constant(w)
    )
