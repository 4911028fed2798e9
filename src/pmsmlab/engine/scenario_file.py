"""Scenario files: a speed reference and a load written as data (TOML).

Format (every section but ``[scenario]`` optional, every part optional, unknown keys
refused)::

    [scenario]
    name = "my-test"
    t_end = 2.0               # s, a whole number of control periods
    [speed_ref]               # mechanical, rad/s; the parts are summed
    steps = [[0.0, 10.0], [1.0, 20.0]]   # [t, value]: from t the step part IS value
    ramps = [[0.5, 0.8, 10.0, 20.0]]     # [t_start, t_end, from, to]
    sine = { amplitude = 1.0, frequency = 5.0, phase = 0.0 }   # rad/s, Hz, rad
    table = "profile.csv"     # columns time_s,value; linear interpolation
    [load]                    # N m, the same parts, plus
    steps = [[1.0, 20.0]]
    b_1 = 0.0                 # N m s/rad:   + b_1 ω_m
    b_2 = 0.0                 # N m s²/rad²: + b_2 ω_m |ω_m|
    [dynamometer]             # rad/s, the same parts as [speed_ref]: the shaft's speed
    ramps = [[0.0, 0.5, 0.0, 100.0]]     # (instead of [load]: it takes the drive's torque)

Each part is a function of time and the profile is their sum:

* ``steps``: 0 before the first time, then the value of the last step whose time has come
  (totals, not increments; times strictly increasing, none after ``t_end``);
* each ramp: 0 before ``t_start``, then linear from ``from`` to ``to`` until ``t_end``,
  ``to`` after it (``t_end > t_start``; it may not start after the scenario's ``t_end``);
* ``sine``: ``amplitude sin(2π frequency t + phase)`` at every t;
* ``table``: linear interpolation of the ``time_s,value`` rows (times strictly increasing),
  the first value before the first row and the last after the last (:func:`numpy.interp`).
  A path is relative to the scenario file; ``{time_s = [...], value = [...]}`` gives the
  rows inline (that is how a result's JSON holds them, so a run repeats from its output).

The load's steps, sine and speed terms run inside the compiled plant
(:class:`pmsmlab.plant.load.LoadTorque`); its ramps and table are a Python callable added to
them, which the engine runs through the interpreted kernel (about 80 times slower:
``benchmarks/bench_scenario_load.py``).

The load events (step times and ramp starts of the load after t = 0) are the scenario's
``events``, where the figures of merit are cut.

``[dynamometer]`` makes the shaft follow its profile whatever torque the drive makes
(:mod:`pmsmlab.plant.dynamometer`); a file gives it or ``[load]``, not both.
"""

from __future__ import annotations

import bisect
import copy
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.engine.scenario import Scenario
from pmsmlab.errors import ParameterError, PmsmlabError
from pmsmlab.params.validation import finite, non_negative, positive
from pmsmlab.plant.dynamometer import Dynamometer
from pmsmlab.plant.load import LoadTorque

PART_KEYS = ("steps", "ramps", "sine", "table")


SINE_KEYS = ("amplitude", "frequency", "phase")


SECTIONS = {
    "scenario": ("name", "t_end"),
    "speed_ref": PART_KEYS,
    "load": PART_KEYS + ("b_1", "b_2"),
    "dynamometer": PART_KEYS,
}


@dataclass(frozen=True)
class Profile:
    """A function of time as the sum of steps, ramps, a sine and a table.

    Parameters
    ----------
    steps : tuple of (float, float)
        ``(t_i, value_i)``: from ``t_i`` (s) the step part is ``value_i``; 0 before the first.
    ramps : tuple of (float, float, float, float)
        ``(t_start, t_end, from, to)``: 0 before ``t_start`` (s), linear from ``from`` to
        ``to`` over ``[t_start, t_end]``, ``to`` after.
    sine : tuple of (float, float, float) or None
        ``(amplitude, frequency, phase)``: ``amplitude sin(2π frequency t + phase)``
        (frequency in Hz, phase in rad).
    table : tuple of (tuple of float, tuple of float) or None
        Times (s, strictly increasing) and values, linearly interpolated, held at the ends.
    """

    steps: tuple[tuple[float, float], ...] = ()
    ramps: tuple[tuple[float, float, float, float], ...] = ()
    sine: tuple[float, float, float] | None = None
    table: tuple[tuple[float, ...], tuple[float, ...]] | None = None

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """Evaluate the sum of the parts.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s) (s).
        """
        t = np.asarray(t, dtype=float)
        y = np.zeros(t.shape)
        for t_i, v in self.steps:
            y = np.where(t >= t_i, v, y)
        y = y + self.ramps_and_table(t)
        if self.sine is not None:
            A, f, phi = self.sine
            y = y + A * np.sin(2 * math.pi * f * t + phi)
        return y

    def ramps_and_table(self, t: np.ndarray | float) -> np.ndarray:
        """The ramps and the table alone.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s) (s).
        """
        t = np.asarray(t, dtype=float)
        y = np.zeros(t.shape)
        for t0, t1, a, b in self.ramps:
            y = y + np.where(t < t0, 0.0, a + (b - a) * np.clip((t - t0) / (t1 - t0), 0, 1))
        if self.table is not None:
            y = y + np.interp(t, self.table[0], self.table[1])
        return y

    def constant_from(self) -> float:
        """The time (s) from which the profile is constant (``inf`` with a sine)."""
        if self.sine is not None and self.sine[0] != 0.0:
            return math.inf
        times = [0.0] + [t for t, _ in self.steps] + [r[1] for r in self.ramps]
        if self.table is not None:
            times.append(self.table[0][-1])
        return max(times)

    def data(self) -> dict[str, Any]:
        """The profile in the file's form (table inline), readable by :func:`parse`."""
        d: dict[str, Any] = {}
        if self.steps:
            d["steps"] = [list(s) for s in self.steps]
        if self.ramps:
            d["ramps"] = [list(r) for r in self.ramps]
        if self.sine is not None:
            d["sine"] = dict(zip(SINE_KEYS, self.sine, strict=True))
        if self.table is not None:
            d["table"] = {"time_s": list(self.table[0]), "value": list(self.table[1])}
        return d

    def describe(self) -> dict[str, Any]:
        """JSON-able description (the file form)."""
        return self.data()


@dataclass(frozen=True)
class RampsAndTable:
    """The ramps and table of a load profile as a load callable ``f(t, w_m)`` (N m).

    Scalar arithmetic (``bisect`` on the table) because the interpreted kernel calls it at
    every Runge-Kutta stage. It pickles, so a scenario built from a file can be shipped.

    Parameters
    ----------
    profile : Profile
        The load profile; its steps and sine are left to the compiled plant.
    """

    profile: Profile

    def __call__(self, t: float, w_m: float) -> float:
        """Ramps plus table (N m).

        Parameters
        ----------
        t : float
            Time (s).
        w_m : float
            Speed (rad/s); not used.
        """
        y = 0.0
        for t0, t1, a, b in self.profile.ramps:
            if t >= t0:
                y += a + (b - a) * min(1.0, (t - t0) / (t1 - t0))
        table = self.profile.table
        if table is not None:
            ts, vs = table
            i = bisect.bisect_right(ts, t)
            if i == 0:
                y += vs[0]
            elif i == len(ts):
                y += vs[-1]
            else:
                w = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
                y += vs[i - 1] + w * (vs[i] - vs[i - 1])
        return y


@dataclass(frozen=True)
class FileScenario(Scenario):
    """A :class:`~pmsmlab.engine.scenario.Scenario` read from a scenario file.

    Parameters
    ----------
    data : dict
        The scenario in the file's form with the table inline (what :func:`parse` reads
        back); written into every result's JSON as ``scenario.data``. Its ``t_end`` is the
        file's; the run's own (``--t-end``) is the scenario's :attr:`t_end`.
    source : str
        Where it was read from (a path, or ``"built-in NAME"``).
    """

    data: dict = field(default_factory=dict, compare=False)
    source: str = ""

    def describe(self) -> dict:
        """JSON-able description, with the file form under ``data``."""
        d = super().describe()
        d.update(data=copy.deepcopy(self.data), source=self.source)
        return d

    def with_t_end(self, t_end: float) -> FileScenario:
        """The same scenario over another duration ``t_end`` (s), parts and data unchanged.

        Parameters
        ----------
        t_end : float
            New duration (s), > 0.
        """
        t_end = positive("t_end", t_end)
        return FileScenario(
            name=self.name,
            t_end=t_end,
            speed_ref=self.speed_ref,
            load=self.load,
            events=self.events,
            dynamometer=self.dynamometer,
            data=self.data,
            source=self.source,
        )


def _check_keys(table: Any, valid: tuple[str, ...], where: str) -> dict:
    if not isinstance(table, dict):
        raise ParameterError(where, f"must be a table, got {table!r}")
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise ParameterError(
            f"{where}.{unknown[0]}", f"unknown key (valid keys: {', '.join(valid)})"
        )
    return table


def _rows(value: Any, width: int, where: str) -> list[tuple[float, ...]]:
    if not isinstance(value, list):
        raise ParameterError(where, f"must be a list of [{width} numbers], got {value!r}")
    out = []
    for i, row in enumerate(value):
        if not isinstance(row, list | tuple) or len(row) != width:
            raise ParameterError(f"{where}[{i}]", f"must be {width} numbers, got {row!r}")
        out.append(tuple(finite(f"{where}[{i}]", v) for v in row))
    return out


def _steps(value: Any, t_end: float, where: str) -> tuple[tuple[float, float], ...]:
    rows = _rows(value, 2, where)
    for i, (t, _) in enumerate(rows):
        non_negative(f"{where}[{i}] time", t)
        if t > t_end:
            raise ParameterError(
                f"{where}[{i}]", f"time {t:g} s is after the scenario's t_end = {t_end:g} s"
            )
        if i and t <= rows[i - 1][0]:
            raise ParameterError(
                f"{where}[{i}]",
                f"times must increase strictly, got {rows[i - 1][0]:g} then {t:g} s",
            )
    return tuple(rows)  # type: ignore[arg-type]  # rows of two, checked above


def _ramps(value: Any, t_end: float, where: str) -> tuple:
    rows = _rows(value, 4, where)
    for i, (t0, t1, _, _) in enumerate(rows):
        non_negative(f"{where}[{i}] t_start", t0)
        if t1 <= t0:
            raise ParameterError(
                f"{where}[{i}]",
                f"t_end must be > t_start, got t_start = {t0:g} s, t_end = {t1:g} s",
            )
        if t0 > t_end:
            raise ParameterError(
                f"{where}[{i}]", f"starts at {t0:g} s, after the scenario's t_end = {t_end:g} s"
            )
    return tuple(rows)


def _sine(value: Any, where: str) -> tuple[float, float, float]:
    d = _check_keys(value, SINE_KEYS, where)
    return (
        finite(f"{where}.amplitude", d.get("amplitude", 0.0)),
        non_negative(f"{where}.frequency", d.get("frequency", 0.0)),
        finite(f"{where}.phase", d.get("phase", 0.0)),
    )


def read_table_csv(path: Path, where: str) -> tuple[list, list]:
    """Read a ``time_s,value`` CSV file (header line, then one row per time).

    Parameters
    ----------
    path : Path
        The file.
    where : str
        The field named in errors (``"load.table"``).
    """
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ParameterError(
            where, f"cannot read table file {str(path)!r} ({exc.strerror or exc})"
        ) from None
    rows = [ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows or [c.strip() for c in rows[0].split(",")] != ["time_s", "value"]:
        raise ParameterError(where, f"{path}: the first line must be the header 'time_s,value'")
    ts, vs = [], []
    for n, line in enumerate(rows[1:], start=2):
        cells = line.split(",")
        try:
            t, v = (float(c) for c in cells)
        except ValueError:
            raise ParameterError(where, f"{path}: row {n} is not two numbers: {line!r}") from None
        ts.append(t)
        vs.append(v)
    return ts, vs


def _table(value: Any, base: Path | None, where: str) -> tuple[tuple, tuple]:
    if isinstance(value, str):
        path = Path(value) if base is None else base / value
        ts, vs = read_table_csv(path, where)
    elif isinstance(value, dict):
        d = _check_keys(value, ("time_s", "value"), where)
        ts, vs = d.get("time_s", []), d.get("value", [])
        if not isinstance(ts, list) or not isinstance(vs, list) or len(ts) != len(vs):
            raise ParameterError(where, "time_s and value must be lists of equal length")
    else:
        raise ParameterError(where, f"must be a CSV file name or {{time_s, value}}, got {value!r}")
    ts = [finite(f"{where} time", t) for t in ts]
    vs = [finite(f"{where} value", v) for v in vs]
    if not ts:
        raise ParameterError(where, "the table has no rows")
    for i in range(1, len(ts)):
        if ts[i] <= ts[i - 1]:
            raise ParameterError(
                where,
                f"times must increase strictly (non-monotone at row "
                f"{i + 1}: {ts[i - 1]:g} then {ts[i]:g} s)",
            )
    return tuple(ts), tuple(vs)


def _profile(d: dict, t_end: float, base: Path | None, where: str) -> Profile:
    return Profile(
        steps=_steps(d.get("steps", []), t_end, f"{where}.steps"),
        ramps=_ramps(d.get("ramps", []), t_end, f"{where}.ramps"),
        sine=_sine(d["sine"], f"{where}.sine") if "sine" in d else None,
        table=_table(d["table"], base, f"{where}.table") if "table" in d else None,
    )


def _load(profile: Profile, d: dict) -> LoadTorque:
    A, f, phi = profile.sine or (0.0, 0.0, 0.0)
    func = RampsAndTable(profile) if (profile.ramps or profile.table) else None
    return LoadTorque(
        T_0=0.0,
        steps=profile.steps,
        A=A,
        f=f,
        phi=phi,
        b_1=finite("load.b_1", d.get("b_1", 0.0)),
        b_2=finite("load.b_2", d.get("b_2", 0.0)),
        func=func,
    )


def _events(load: Profile) -> tuple[float, ...]:
    times = {t for t, _ in load.steps} | {r[0] for r in load.ramps}
    return tuple(sorted(t for t in times if t > 0.0))


def _canonical(
    name: str, t_end: float, speed: Profile, load: Profile, d_load: dict, dyno: Profile | None
) -> dict:
    load_data = load.data()
    for k in ("b_1", "b_2"):
        if k in d_load:
            load_data[k] = float(d_load[k])
    out = {
        "scenario": {"name": name, "t_end": t_end},
        "speed_ref": speed.data(),
        "load": load_data,
    }
    if dyno is not None:
        out["dynamometer"] = dyno.data()
    return out


def parse(data: dict, base: Path | None = None, source: str = "") -> FileScenario:
    """Build a scenario from the file's mapping, validating everything.

    Parameters
    ----------
    data : dict
        The parsed TOML (or the ``data`` of a result's scenario).
    base : Path, optional
        Directory that relative table paths are read from.
    source : str
        Recorded as :attr:`FileScenario.source`.

    Returns
    -------
    FileScenario

    Raises
    ------
    ParameterError
        Naming the field and the reason: an unknown key, a bad number, steps not
        increasing or after ``t_end``, a ramp with ``t_end <= t_start``, a table that is
        missing, unreadable or not strictly increasing in time.
    """
    _check_keys(data, tuple(SECTIONS), "scenario file")
    if "scenario" not in data:
        raise ParameterError("scenario", "missing the [scenario] table (name, t_end)")
    head = _check_keys(data["scenario"], SECTIONS["scenario"], "scenario")
    name = head.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ParameterError("scenario.name", f"must be a non-empty string, got {name!r}")
    t_end = positive("scenario.t_end", head.get("t_end"))
    d_speed = _check_keys(data.get("speed_ref", {}), SECTIONS["speed_ref"], "speed_ref")
    d_load = _check_keys(data.get("load", {}), SECTIONS["load"], "load")
    speed = _profile(d_speed, t_end, base, "speed_ref")
    load_profile = _profile(d_load, t_end, base, "load")
    dyno = None
    if "dynamometer" in data:
        d_dyno = _check_keys(data["dynamometer"], SECTIONS["dynamometer"], "dynamometer")
        dyno = _profile(d_dyno, t_end, base, "dynamometer")
    return FileScenario(
        name=name,
        t_end=t_end,
        speed_ref=speed,  # type: ignore[arg-type]
        load=_load(load_profile, d_load),
        events=_events(load_profile),
        dynamometer=None
        if dyno is None
        else Dynamometer.from_parts(dyno.steps, dyno.ramps, dyno.sine, dyno.table),
        data=_canonical(name, t_end, speed, load_profile, d_load, dyno),
        source=source,
    )


def load_scenario_file(path: str | Path) -> FileScenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or Path
        The TOML file; table paths inside it are relative to its directory.

    Raises
    ------
    PmsmlabError
        One line naming the file and the reason.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PmsmlabError(f"{path}: cannot read scenario file ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PmsmlabError(f"{path}: not valid TOML ({exc})") from None
    try:
        return parse(data, base=path.parent, source=str(path))
    except ParameterError as exc:
        raise ParameterError(exc.field, f"{exc.reason} (in {path})") from None
