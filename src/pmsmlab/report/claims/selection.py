"""Shared helpers of the checks: rows of the measured tables, curves, bandwidths, phases,
and the short texts of the measured numbers.

The helpers that select data raise :class:`~pmsmlab.report.study.NotComparableError` (via
:func:`~pmsmlab.report.study.not_measured`) when the data are not there, so a check reads only its
criterion.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pmsmlab.report.claims.criteria import BANDWIDTH_LEVEL_DB, UNWRAP_MAX_STEP_DEG
from pmsmlab.report.study import not_measured


def finite(x: Any) -> bool:
    """True for a finite int or float (not a bool).

    Parameters
    ----------
    x : object
        Anything.
    """
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def fkey(f: float) -> float:
    """A frequency as a matching key: rounded to 1e-9 Hz.

    Parameters
    ----------
    f : float
        Frequency (Hz).
    """
    return round(float(f), 9)


def as_inf(x: float) -> float:
    """``x``, or +inf if it is not finite (a time never reached).

    Parameters
    ----------
    x : float
        A time (s) or NaN.
    """
    return math.inf if not finite(x) else float(x)


# ---------------------------------------------------------------- tracking rows
def runs(tracking: Mapping[str, Mapping], *names: str) -> list[Mapping]:
    """The tracking rows of ``names``.

    Parameters
    ----------
    tracking : mapping
        ``{display name: row}``.
    *names : str
        The controllers needed.

    Returns
    -------
    list of mapping
        One row per name, in order.

    Raises
    ------
    NotComparableError
        If one of them was not run.
    """
    if any(n not in tracking for n in names):
        raise not_measured("tracking runs of " + " and ".join(names))
    return [tracking[n] for n in names]


def tagged(tracking: Mapping[str, Mapping], *names: str) -> tuple[dict, ...]:
    """The tracking rows of ``names`` with a ``controller`` column (evidence rows).

    Parameters
    ----------
    tracking : mapping
        ``{display name: row}``.
    *names : str
        The controllers.

    Returns
    -------
    tuple of dict
    """
    return tuple({"controller": n, **tracking[n]} for n in names)


def events(rows: Sequence[Mapping], prefix: str, suffix: str, what: str) -> list[list[float]]:
    """The per-event values ``{prefix}_{i}_{suffix}`` (i = 1, 2, ...) of every row.

    Parameters
    ----------
    rows : sequence of mapping
        Tracking rows.
    prefix, suffix : str
        E.g. ``"dip"``, ``"rad_s"``.
    what : str
        What they are, for the "not measured" reason.

    Returns
    -------
    list of list of float
        One list per row, all of the same non-zero length.

    Raises
    ------
    NotComparableError
        If a row has none, or the rows have different numbers of events.
    """
    out = []
    for row in rows:
        vals, i = [], 1
        while f"{prefix}_{i}_{suffix}" in row:
            vals.append(float(row[f"{prefix}_{i}_{suffix}"]))
            i += 1
        out.append(vals)
    if not out or not out[0] or any(len(v) != len(out[0]) for v in out):
        raise not_measured(what)
    return out


# ---------------------------------------------------------------- sweep rows
def curve(rows: Iterable[Mapping], controller: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz, increasing) and finite values of ``key`` of one controller.

    Parameters
    ----------
    rows : iterable of mapping
        Sweep rows.
    controller : str
        Display name.
    key : str
        Column, e.g. ``"gain_db"``.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Possibly empty.
    """
    pts = sorted(
        (float(r["frequency_hz"]), float(r[key]))
        for r in rows
        if r["controller"] == controller and finite(r.get(key))
    )
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


def measured_curve(
    rows: Iterable[Mapping],
    controller: str,
    key: str,
    what: str,
    min_points: int = 1,
    up_to_hz: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`curve`, required to have ``min_points`` and to reach ``up_to_hz``.

    Parameters
    ----------
    rows, controller, key
        As for :func:`curve`.
    what : str
        What is needed, for the "not measured" reason.
    min_points : int
        Fewest frequencies.
    up_to_hz : float
        The highest frequency must be at least this (Hz).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)

    Raises
    ------
    NotComparableError
        If the curve falls short.
    """
    f, v = curve(rows, controller, key)
    if f.size < min_points or (f.size and f[-1] < up_to_hz):
        raise not_measured(what)
    return f, v


def common(
    rows: Iterable[Mapping],
    names: Sequence[str],
    key: str,
    band: tuple[float, float] = (0.0, math.inf),
) -> dict[float, dict[str, float]]:
    """``{f: {name: value}}`` at the frequencies in ``band`` (inclusive) where every one of
    ``names`` has a finite ``key``; ordered by frequency.

    Parameters
    ----------
    rows : iterable of mapping
        Sweep rows.
    names : sequence of str
        Display names.
    key : str
        Column.
    band : (float, float)
        Frequency band (Hz).
    """
    by_f: dict[float, dict[str, float]] = {}
    for r in rows:
        f = float(r["frequency_hz"])
        if r["controller"] in names and band[0] <= f <= band[1] and finite(r.get(key)):
            by_f.setdefault(fkey(f), {})[r["controller"]] = float(r[key])
    return {f: v for f, v in sorted(by_f.items()) if all(n in v for n in names)}


def measured_common(
    rows: Iterable[Mapping],
    names: Sequence[str],
    key: str,
    what: str,
    band: tuple[float, float] = (0.0, math.inf),
) -> dict[float, dict[str, float]]:
    """:func:`common`, required to be non-empty.

    Parameters
    ----------
    rows, names, key, band
        As for :func:`common`.
    what : str
        What is needed, for the "not measured" reason.

    Returns
    -------
    dict

    Raises
    ------
    NotComparableError
        If no frequency has all of ``names``.
    """
    pts = common(rows, names, key, band)
    if not pts:
        raise not_measured(what)
    return pts


def rows_at(
    rows: Iterable[Mapping], names: Sequence[str], freqs: Iterable[float], cols: Sequence[str]
) -> tuple[dict, ...]:
    """Evidence rows: ``controller``, ``frequency_hz`` and ``cols`` of ``names`` at ``freqs``.

    Parameters
    ----------
    rows : iterable of mapping
        Sweep rows.
    names : sequence of str
        Display names (their order sorts rows of one frequency).
    freqs : iterable of float
        Frequencies (Hz).
    cols : sequence of str
        Columns to keep.

    Returns
    -------
    tuple of dict
        Sorted by frequency, then by the order of ``names``.
    """
    fs = {fkey(f) for f in freqs}
    out = [
        {c: r.get(c) for c in ("controller", "frequency_hz", *cols)}
        for r in rows
        if r["controller"] in names and fkey(r["frequency_hz"]) in fs
    ]
    return tuple(sorted(out, key=lambda r: (r["frequency_hz"], names.index(r["controller"]))))


# ---------------------------------------------------------------- texts
def fmt(x: float, spec: str = ".2f") -> str:
    """``x`` formatted, ``"n/a"`` if not finite.

    Parameters
    ----------
    x : float
        A number.
    spec : str
        Format spec.
    """
    return "n/a" if not finite(x) else format(x, spec)


def value_range(vals: Sequence[float], unit: str = "dB") -> str:
    """``"first…last unit"`` of the finite values (one value: itself).

    Parameters
    ----------
    vals : sequence of float
        Values in frequency order.
    unit : str
        Unit text.
    """
    vals = [v for v in vals if finite(v)]
    if not vals:
        return "n/a"
    if len(vals) == 1:
        return f"{vals[0]:.1f} {unit}"
    return f"{vals[0]:.1f}…{vals[-1]:.1f} {unit}"


def band_text(f: Sequence[float]) -> str:
    """``"n frequencies, lo-hi Hz"`` (one: ``"f Hz"``).

    Parameters
    ----------
    f : sequence of float
        Frequencies (Hz).
    """
    return f"{len(f)} frequencies, {min(f):.3g}-{max(f):.3g} Hz" if len(f) > 1 else f"{f[0]:.3g} Hz"


# ---------------------------------------------------------------- physics of the curves
def inertia_db(f_hz: float, J: float, B_m: float) -> float:
    """Stiffness of the bare inertia ``|jωJ + B_m|`` in dB re 1 N m/(rad/s).

    Parameters
    ----------
    f_hz : float
        Frequency (Hz).
    J : float
        Inertia (kg m²).
    B_m : float
        Viscous friction (N m s/rad).
    """
    return 20.0 * math.log10(abs(2j * math.pi * f_hz * J + B_m))


def unwrap_deg(phase_deg: ArrayLike) -> np.ndarray:
    """Unwrapped phase (deg), starting in (−180, 180].

    Parameters
    ----------
    phase_deg : sequence of float
        Wrapped phases (deg) in frequency order.
    """
    return np.degrees(np.unwrap(np.radians(np.asarray(phase_deg, dtype=float))))


def unwrap_ambiguous(phase_deg: ArrayLike) -> bool:
    """True if some neighbouring phases differ (wrapped) by more than
    :data:`~.criteria.UNWRAP_MAX_STEP_DEG`: the grid is too coarse to tell a lead from a lag.

    Parameters
    ----------
    phase_deg : sequence of float
        Wrapped phases (deg) in frequency order.
    """
    p = np.asarray(phase_deg, dtype=float)
    if p.size < 2:
        return False
    steps = (np.diff(p) + 180.0) % 360.0 - 180.0
    return bool(np.any(np.abs(steps) > UNWRAP_MAX_STEP_DEG))


def bandwidth_hz(
    f: ArrayLike, gain_db: ArrayLike, level_db: float = BANDWIDTH_LEVEL_DB
) -> tuple[float, str]:
    """The frequency where the gain first falls through ``level_db``, by linear
    interpolation of the gain (dB) against log10 f between the two measured neighbours.

    Parameters
    ----------
    f : sequence of float
        Frequencies (Hz), increasing.
    gain_db : sequence of float
        Gains (dB).
    level_db : float
        The level (dB).

    Returns
    -------
    (float, str)
        ``(f, "=")`` for a crossing; ``(f_max, ">")`` if the gain never falls below the level
        in the measured range (a lower bound); ``(f_min, "<")`` if it is already below at the
        lowest frequency (an upper bound); ``(nan, "")`` for no data.
    """
    fa = np.asarray(f, dtype=float)
    g = np.asarray(gain_db, dtype=float)
    if fa.size == 0:
        return math.nan, ""
    if g[0] < level_db:
        return float(fa[0]), "<"
    below = np.nonzero(g < level_db)[0]
    if below.size == 0:
        return float(fa[-1]), ">"
    j = int(below[0])
    x0, x1 = math.log10(fa[j - 1]), math.log10(fa[j])
    frac = (g[j - 1] - level_db) / (g[j - 1] - g[j])
    return float(10.0 ** (x0 + frac * (x1 - x0))), "="


def bandwidth_text(bw: tuple[float, str]) -> str:
    """A :func:`bandwidth_hz` result as text (``">200 Hz"``, ``"34.3 Hz"``).

    Parameters
    ----------
    bw : (float, str)
        The bandwidth and its bound.
    """
    v, k = bw
    return "n/a" if not k else f"{'' if k == '=' else k}{v:.3g} Hz"
