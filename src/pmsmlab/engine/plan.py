"""What a run derives from its (frozen) parameters alone, built in one place.

:func:`run_plan` gathers what ``simulate()`` needs before the loop and what depends only
on the parameters: the number of periods, the time axis, the speed reference, the packed
plant record and load steps, and the settings dicts of the parameter dataclasses
(:func:`pmsmlab.params.plain.plain_dict`, a faster ``dataclasses.asdict``). Built afresh
for every run.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

from pmsmlab.engine.budget import logged_intervals
from pmsmlab.packed import pack
from pmsmlab.params.plain import ATOMS, plain_dict
from pmsmlab.plant.records import plant_record


@dataclass(frozen=True)
class RunPlan:
    """The parameter-only part of a run.

    Attributes
    ----------
    n : int
        Control periods.
    n_int : int
        Phase-current rows per period (:func:`pmsmlab.engine.budget.logged_intervals`).
    t : numpy.ndarray
        Sample times ``(k0 + k) T_s`` (s), ``n + preview + 1`` of them.
    w_ref : numpy.ndarray
        The speed reference at ``t`` (rad/s).
    record : PlantRecord
        The kernel's parameter record (:func:`pmsmlab.plant.records.plant_record`).
    packed : numpy.ndarray or None
        ``pack(record)`` for the compiled kernel (None with a Python-callable load).
    steps : numpy.ndarray
        The load steps (:meth:`pmsmlab.plant.load.LoadTorque.packed`), with a dynamometer
        its segments too (:meth:`pmsmlab.plant.dynamometer.Dynamometer.table`).
    settings : dict
        ``plain_dict`` of the motor, inverter, simulation settings and (when given) shaft
        and enabled sensors, by their settings key (:meth:`settings_of` gives copies: a
        run may make more than one result, each owning its dicts).
    flat : frozenset
        The keys of :attr:`settings` whose dicts hold only numbers, strings and None
        (a shallow copy is a full copy).
    """

    n: int
    n_int: int
    t: np.ndarray
    w_ref: np.ndarray
    record: Any
    packed: np.ndarray | None
    steps: np.ndarray
    settings: dict[str, dict[str, Any]]
    flat: frozenset[str]

    def settings_of(self, key: str) -> dict[str, Any]:
        """A new copy of one settings dict.

        Parameters
        ----------
        key : str
            ``"motor"``, ``"inverter"``, ``"simulation"``, ``"sensors"`` or ``"mechanics"``.
        """
        d = self.settings[key]
        return dict(d) if key in self.flat else copy.deepcopy(d)


def run_plan(
    motor, inverter, sim, mechanics, sensors, scenario, n: int, k0: int, preview: int
) -> RunPlan:
    """The plan of a run with these parameters.

    Parameters
    ----------
    motor, inverter, sim, mechanics, sensors
        The run's parameters (``mechanics`` may be None), defaults filled in.
    scenario : Scenario
        Duration, speed reference and load.
    n : int
        The run's periods, checked (:func:`pmsmlab.engine.budget.check_run_memory`).
    k0 : int
        Sample index of the run's first period.
    preview : int
        Reference samples the controller reads beyond the run.
    """
    t = (k0 + np.arange(n + preview + 1)) * inverter.T_s
    w_ref = scenario.speed_ref(t)
    load, steps = scenario.load.packed()
    dyno = scenario.dynamometer
    if dyno is not None:  # its segments ride in the kernel's table, its sine in the record
        steps = dyno.table(steps)
    record = plant_record(
        motor, inverter, sim, load, mechanics, dyno=None if dyno is None else dyno.record()
    )
    packed = pack(record) if scenario.load.func is None else None
    settings = {"motor": plain_dict(motor), "inverter": plain_dict(inverter)}
    settings["simulation"] = plain_dict(sim)
    if sensors.enabled:
        settings["sensors"] = plain_dict(sensors)
    if mechanics is not None:
        settings["mechanics"] = plain_dict(mechanics)
    flat = frozenset(k for k, d in settings.items() if all(type(v) in ATOMS for v in d.values()))
    n_int = logged_intervals(inverter, sim.modulation)
    return RunPlan(n, n_int, t, w_ref, record, packed, steps, settings, flat)
