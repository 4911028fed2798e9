"""A run as data: what a result's JSON records so that the run can be repeated from it.

Every ``simulation.json`` (and each ``<name>.json`` of ``compare``) holds, besides the
engine's own record (``motor``: the plant simulated, ``inverter``, ``simulation``,
``scenario`` with its file form under ``scenario.data``, ``controller``), the section
``run``::

    "run": {"controller": "pi-1" | "/abs/my_ctrl.py:make",
            "controller_options": {...},          # the options given
            "controller_source_sha256": "..." | null,
            "design_motor": {...}}                # the nominal model the controller used

:func:`replay_arguments` reads it back into the arguments of
:func:`pmsmlab.api.run_simulation`; the repeated run is identical to the bit.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from pmsmlab.control.user_controller import canonical, is_reference, source_hash
from pmsmlab.engine.scenario_file import parse
from pmsmlab.errors import PmsmlabError
from pmsmlab.params import InverterParams, MotorParams, SimulationParams, from_mapping


def run_record(controller: str, options: dict[str, Any], design_motor: Any) -> dict[str, Any]:
    """The ``run`` section of a result's JSON.

    Parameters
    ----------
    controller : str
        Registry name or user reference, as run.
    options : dict
        Controller options given (None values are dropped).
    design_motor : MotorParams
        The nominal model the controller was designed from.
    """
    ref = canonical(controller) if is_reference(controller) else controller
    given = {k: v for k, v in options.items() if v is not None}
    if isinstance(given.get("replay"), str | Path):  # repeatable from another folder
        given["replay"] = str(Path(given["replay"]).resolve())
    return {
        "controller": ref,
        "controller_options": given,
        "controller_source_sha256": source_hash(ref) if is_reference(ref) else None,
        "design_motor": dataclasses.asdict(design_motor),
    }


def _read(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise PmsmlabError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise PmsmlabError(f"{path}: not valid JSON ({exc})") from None
    missing = [k for k in ("run", "scenario", "motor", "inverter", "simulation") if k not in data]
    if missing or "data" not in data.get("scenario", {}):
        what = missing[0] if missing else "scenario.data"
        raise PmsmlabError(
            f"{path}: not a result this version can repeat (no {what!r}; "
            "written by an older pmsmlab or from a Python scenario)"
        )
    return data


def replay_arguments(path: str | Path) -> dict[str, Any]:
    """The arguments of :func:`pmsmlab.api.run_simulation` that repeat a recorded run.

    Parameters
    ----------
    path : str or Path
        A ``simulation.json`` (or a ``compare`` run's ``<name>.json``).

    Returns
    -------
    dict
        ``scenario, controller, motor, plant_motor, inverter, sim`` and the options.

    Raises
    ------
    PmsmlabError
        The file is not a repeatable result, or a user controller's file has changed
        since (its SHA-256 differs), which would not repeat the run.
    """
    path = Path(path)
    data = _read(path)
    run = data["run"]
    ref = run["controller"]
    if is_reference(ref) and source_hash(ref) != run.get("controller_source_sha256"):
        raise PmsmlabError(
            f"{path}: controller file of {ref} has changed since the run "
            "(SHA-256 differs); it would not repeat"
        )
    try:
        scenario = parse(data["scenario"]["data"], source=f"{path}")
        scenario = scenario.with_t_end(data["scenario"]["t_end"])
        return {
            "scenario": scenario,
            "controller": ref,
            "motor": from_mapping(MotorParams, run["design_motor"], "design_motor"),
            "plant_motor": from_mapping(MotorParams, data["motor"], "motor"),
            "inverter": from_mapping(InverterParams, data["inverter"], "inverter"),
            "sim": from_mapping(SimulationParams, data["simulation"], "simulation"),
            **run["controller_options"],
        }
    except PmsmlabError as exc:
        raise PmsmlabError(f"{path}: {exc}") from None
