"""What a run derives from its (frozen) parameters alone, built once per parameter set.

Every ``simulate()`` call with the same parameter objects (the same motor, inverter,
simulation settings, shaft, sensors and scenario, as a benchmark, a sweep over
controllers or a repeated run passes them) derives the same number of periods, time axis,
speed reference, packed plant record and load steps, and the same settings dicts of the
parameter dataclasses. :func:`run_plan` builds these once and keeps them for the
following calls, keyed by the parameter objects' identity (the cache holds the objects,
so an id is never reused while its entry lives) and by the scenario's value, compared
strictly (:func:`strict_key`): nothing here depends on ``__eq__``, for which
``0.0 == -0.0`` and ``1 == 1.0``.

The plan's arrays are read-only; the run takes copies of those it hands to the loop or
the controller (the reference, the record, the steps), so no two runs or results share a
mutable array. The memory check is not cached: its limit can change between calls
(``PMSMLAB_MEMORY_LIMIT``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from pmsmlab.engine.budget import logged_intervals
from pmsmlab.params.plain import ATOMS, plain_dict, plain_values
from pmsmlab.plant.records import pack, plant_record

#: Plans kept (the oldest is dropped first).
MAX_PLANS = 16
#: Largest plan kept (bytes of its arrays, about 90 s of a 1 ms period): a longer run's
#: set-up is a small part of it, and 16 plans of long runs would hold much memory.
MAX_PLAN_BYTES = 2 * 1024**2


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
        Sample times ``(k0 + k) T_s`` (s), ``n + preview + 1`` of them, read-only.
    w_ref : numpy.ndarray
        The speed reference at ``t`` (rad/s), read-only.
    record : PlantRecord
        The kernel's parameter record (:func:`pmsmlab.plant.records.plant_record`).
    packed : numpy.ndarray or None
        ``pack(record)`` for the compiled kernel (None with a Python-callable load),
        read-only.
    packed_bytes : numpy.ndarray or None
        ``packed`` seen as bytes (uint8): copying those and viewing the copy as the record
        takes one NumPy call; ``packed.copy()`` copies field by field (~9 µs).
    steps : numpy.ndarray
        The load steps (:meth:`pmsmlab.plant.load.LoadTorque.packed`), read-only.
    T_L : numpy.ndarray or None
        The load torque at ``t`` (N m) where it does not depend on the speed
        (:meth:`pmsmlab.plant.load.LoadTorque.at_times`), read-only; else None.
    settings : dict
        ``plain_dict`` of the motor, inverter, simulation settings and (when given) shaft
        and enabled sensors, by their settings key (:meth:`settings_of` gives copies).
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
    packed_bytes: np.ndarray | None
    steps: np.ndarray
    T_L: np.ndarray | None
    settings: dict[str, dict[str, Any]]
    flat: frozenset[str]

    @property
    def nbytes(self) -> int:
        """Bytes of the plan's arrays."""
        arrays = (self.t, self.w_ref, self.steps, self.packed, self.T_L)
        return sum(a.nbytes for a in arrays if a is not None)

    def settings_of(self, key: str) -> dict[str, Any]:
        """A new copy of one settings dict.

        Parameters
        ----------
        key : str
            ``"motor"``, ``"inverter"``, ``"simulation"``, ``"sensors"`` or ``"mechanics"``.
        """
        d = self.settings[key]
        return dict(d) if key in self.flat else copy.deepcopy(d)


_plans: dict[tuple, tuple[tuple, RunPlan]] = {}
_scenario_keys: dict[int, tuple[Any, tuple]] = {}
_lock = threading.Lock()


def _new_lock() -> None:  # a fork while another thread held the lock would leave it held
    global _lock
    _lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_new_lock)


def run_plan(
    motor, inverter, sim, mechanics, sensors, scenario, n: int, k0: int, preview: int
) -> RunPlan:
    """The plan of a run with these parameters, from the cache or built.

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
    params = (motor, inverter, sim, mechanics, sensors)
    key = (*map(id, params), scenario_key(scenario), n, k0, preview)
    hit = _plans.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0][:5], params, strict=True)):
        return hit[1]
    plan = _build(motor, inverter, sim, mechanics, sensors, scenario, n, k0, preview)
    if plan.nbytes > MAX_PLAN_BYTES:
        return plan
    with _lock:
        _plans[key] = ((*params, scenario), plan)
        while len(_plans) > MAX_PLANS:
            del _plans[next(iter(_plans))]
    return plan


def scenario_key(scenario) -> tuple:
    """A key equal for two scenarios exactly when every field is the same value of the same
    type, bit for bit (:func:`strict_key`); remembered per scenario object (most runs pass
    the same one), so a new but identical scenario (``tracking()`` built for every run)
    finds the plan of the first.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.
    """
    hit = _scenario_keys.get(id(scenario))
    if hit is not None and hit[0] is scenario:
        return hit[1]
    key = strict_key(scenario)
    with _lock:
        _scenario_keys[id(scenario)] = (scenario, key)  # held: its id is not reused
        while len(_scenario_keys) > MAX_PLANS:
            del _scenario_keys[next(iter(_scenario_keys))]
    return key


def strict_key(value: Any) -> Any:
    """A hashable key of a frozen dataclass (or a tuple, a number ...) that, unlike ``==``,
    tells ``0.0`` from ``-0.0``, ``1`` from ``1.0`` and ``True`` from ``1``: floats by
    value and sign, other numbers, strings and None by type and value, tuples and
    dataclasses field by field, anything else (a load's callable) by identity (the plan
    cache holds the scenario, so the object lives while the key does).

    Parameters
    ----------
    value : object
        E.g. a :class:`~pmsmlab.engine.scenario.Scenario`.
    """
    kind = type(value)
    if kind is float:
        return (value, math.copysign(1.0, value))
    if kind in ATOMS:
        return (kind, value)
    if kind is tuple:
        return tuple(strict_key(v) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (kind, tuple(strict_key(v) for v in plain_values(value)))
    return (kind, id(value))


def _build(motor, inverter, sim, mechanics, sensors, scenario, n, k0, preview) -> RunPlan:
    t = (k0 + np.arange(n + preview + 1)) * inverter.T_s
    w_ref = scenario.speed_ref(t)
    load, steps = scenario.load.packed()
    record = plant_record(motor, inverter, sim, load, mechanics)
    packed = pack(record) if scenario.load.func is None else None
    T_L = scenario.load.at_times(t)
    settings = {"motor": plain_dict(motor), "inverter": plain_dict(inverter)}
    settings["simulation"] = plain_dict(sim)
    if sensors.enabled:
        settings["sensors"] = plain_dict(sensors)
    if mechanics is not None:
        settings["mechanics"] = plain_dict(mechanics)
    flat = frozenset(k for k, d in settings.items() if all(type(v) in ATOMS for v in d.values()))
    for a in (t, w_ref, steps, packed, T_L):
        if a is not None:
            a.flags.writeable = False
    n_int = logged_intervals(inverter, sim)
    packed_bytes = None if packed is None else packed.view(np.uint8)
    return RunPlan(n, n_int, t, w_ref, record, packed, packed_bytes, steps, T_L, settings, flat)


def clear() -> None:
    """Drop every plan."""
    with _lock:
        _plans.clear()
        _scenario_keys.clear()
