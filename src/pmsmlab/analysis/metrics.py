"""Figures of merit of a tracking run (paper section III-IV, Figs. 2, 3, 5).

Pure functions: they read the sampled signals of a :class:`~pmsmlab.engine.result.
SimulationResult` (one sample per control period) and the scenario's event times, and
compute nothing else. All definitions are on the samples ``t_k``; where a level is crossed
between two samples the crossing instant is found by linear interpolation between them.

Windows
-------
The run is cut at the speed-step instant ``t_step`` (default: the first sample) and at the
load events ``t_1 < t_2 < ...`` (the scenario's ``events``). The *step window* is
``[t_step, t_1)``; the window of event ``i`` is ``[t_i, t_{i+1})``, the last one ``[t_n,
t_end)``. A sample at exactly ``t_{i+1}`` belongs to the next window (the load changes at
``t >= t_{i+1}``).

Definitions
-----------
rise time (s)
    With ``w_0 = ω_m(t_step)`` (the measured speed at the step) and ``w_f = ω_ref(t_step)``
    (the reference after it), the time between the first crossings of
    ``w_0 + 0.1 (w_f − w_0)`` and ``w_0 + 0.9 (w_f − w_0)`` in the step window. NaN if the
    90 % level is never reached or ``w_f = w_0``. A first-order lag has ``ln 9 τ = 2.197 τ``.
overshoot (%)
    ``100 max(0, max(z) − 1)`` over the step window, ``z = (ω_m − w_0)/(w_f − w_0)``: the
    peak beyond the reference, relative to the size of the step.
settling time (s)
    The recovery time (below) of the step window, measured from ``t_step``.
speed dip (rad/s)
    ``max(0, max(ω_ref − ω_m))`` over an event window: the largest deviation below the
    reference after the load step.
recovery time (s)
    The time after the window's start from which ``|ω_m − ω_ref| <= band |ω_ref|`` holds at
    every sample until the window ends (``band`` = 1 % by default). If ``j`` is the last
    sample outside the band, the recovery instant is the interpolated crossing of the band
    edge between samples ``j`` and ``j + 1``; 0 if no sample is outside. NaN ("not
    recovered") if the window's last sample is outside the band, or if the run stopped
    (``status != "ok"``) inside the window.
event peaks
    ``max |i_q|`` (A) and ``max sqrt(v_d² + v_q²)`` (V) over each event window.
peaks over the run
    ``max sqrt(v_d² + v_q²)``, ``max |v_d|``, ``max |v_q|`` (V) of the dq voltage command
    (after the controller's own ±v_max clipping), ``max |i_q|`` (A).
RMS i_d error (A)
    ``sqrt(mean(i_d²))`` over all samples (the reference is ``i_d* = 0``).
limiter
    Whether any ``LIMIT_*`` bit of :mod:`pmsmlab.control.base` was set in any period, the
    OR of all bits, the number of periods with a bit set and the time of the last one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pmsmlab.control.base import (
    LIMIT_CURRENT,
    LIMIT_OVERMODULATION,
    LIMIT_VOLTAGE,
    QP_FAILED,
)
from pmsmlab.engine.result import SimulationResult

#: Default tolerance band of the settling and recovery times: ±1 % of the reference.
BAND = 0.01

#: The limiter bits of a period and their names.
FLAG_NAMES = (
    (LIMIT_VOLTAGE, "voltage"),
    (LIMIT_CURRENT, "current"),
    (LIMIT_OVERMODULATION, "overmodulation"),
    (QP_FAILED, "qp-failed"),
)


def flag_names(bits: int) -> list[str]:
    """The names (``"voltage"``, ``"current"``, ``"overmodulation"``) of the set bits.

    Parameters
    ----------
    bits : int
        OR of ``LIMIT_*`` bits of :mod:`pmsmlab.control.base`.
    """
    return [name for bit, name in FLAG_NAMES if bits & bit]


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First instant (s) at which ``y`` reaches ``level`` from below, interpolated; NaN if
    it never does."""
    above = np.nonzero(y >= level)[0]
    if above.size == 0:
        return math.nan
    j = int(above[0])
    if j == 0:
        return float(t[0])
    y0, y1 = float(y[j - 1]), float(y[j])
    return float(t[j - 1] + (level - y0) / (y1 - y0) * (t[j] - t[j - 1]))


def rise_time(t: np.ndarray, w: np.ndarray, w_0: float, w_f: float) -> float:
    """10 %→90 % rise time of a step from ``w_0`` to ``w_f``.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times of the step window (s), increasing.
    w : numpy.ndarray
        Response at ``t`` (rad/s or any unit).
    w_0, w_f : float
        Value before the step and the target (same unit as ``w``).

    Returns
    -------
    float
        Time (s) between the first crossings of 10 % and 90 % of the step; NaN if the 90 %
        level is never reached or the step is zero.
    """
    if w_f == w_0:
        return math.nan
    z = (np.asarray(w, dtype=float) - w_0) / (w_f - w_0)
    t = np.asarray(t, dtype=float)
    return _crossing(t, z, 0.9) - _crossing(t, z, 0.1)


def overshoot_pct(w: np.ndarray, w_0: float, w_f: float) -> float:
    """Peak beyond the target, in % of the step ``w_f − w_0`` (0 if there is none).

    Parameters
    ----------
    w : numpy.ndarray
        Response over the step window.
    w_0, w_f : float
        Value before the step and the target.

    Returns
    -------
    float
        ``100 max(0, max((w − w_0)/(w_f − w_0)) − 1)`` (%); NaN for a zero step or no
        samples.
    """
    w = np.asarray(w, dtype=float)
    if w_f == w_0 or w.size == 0:
        return math.nan
    z = (w - w_0) / (w_f - w_0)
    return 100.0 * max(0.0, float(np.max(z)) - 1.0)


def speed_dip(w: np.ndarray, w_ref: np.ndarray) -> float:
    """Largest deviation below the reference, ``max(0, max(w_ref − w))`` (rad/s).

    Parameters
    ----------
    w, w_ref : numpy.ndarray
        Speed and reference over the event window (rad/s).
    """
    w = np.asarray(w, dtype=float)
    if w.size == 0:
        return math.nan
    return max(0.0, float(np.max(np.asarray(w_ref, dtype=float) - w)))


def recovery_time(
    t: np.ndarray, w: np.ndarray, w_ref: np.ndarray, t_start: float, band: float = BAND
) -> float:
    """Time after ``t_start`` from which ``|w − w_ref| <= band |w_ref|`` until the window ends.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times of the window (s), increasing; the window ends with its last sample.
    w, w_ref : numpy.ndarray
        Speed and reference at ``t`` (rad/s).
    t_start : float
        The event instant the time is measured from (s).
    band : float
        Relative tolerance (0.01 = ±1 % of the reference).

    Returns
    -------
    float
        Recovery time (s): 0 if every sample is inside the band; otherwise from ``t_start``
        to the interpolated crossing of the band edge after the last sample outside it.
        NaN ("not recovered") if the last sample is outside, or there are no samples.
    """
    t = np.asarray(t, dtype=float)
    err = np.abs(np.asarray(w, dtype=float) - np.asarray(w_ref, dtype=float))
    tol = band * np.abs(np.asarray(w_ref, dtype=float))
    if t.size == 0:
        return math.nan
    outside = np.nonzero(err > tol)[0]
    if outside.size == 0:
        return 0.0
    j = int(outside[-1])
    if j == t.size - 1:
        return math.nan
    # |err| - tol goes from > 0 at j to <= 0 at j + 1.
    g0 = float(err[j] - tol[j])
    g1 = float(err[j + 1] - tol[j + 1])
    frac = g0 / (g0 - g1) if g0 != g1 else 1.0
    return float(t[j] + frac * (t[j + 1] - t[j]) - t_start)


@dataclass(frozen=True)
class TrackingMetrics:
    """Figures of merit of one tracking run (definitions in :mod:`pmsmlab.analysis.metrics`).

    Attributes
    ----------
    controller : str
        Display name of the controller (``"PI-1"``, ``"MPC-1"``, ...).
    status : str
        ``"ok"`` or the divergence message of the run.
    band : float
        Relative tolerance of the settling and recovery times (0.01 = ±1 %).
    t_step : float
        Instant of the speed step (s).
    rise_time_s : float
        10 %→90 % rise time of the speed step (s); NaN if not reached.
    overshoot_pct : float
        Speed overshoot of the step (% of the step).
    settling_time_s : float
        Time from ``t_step`` until the speed stays within the band until the first event
        (s); NaN if it does not.
    events : tuple of float
        Load-event instants (s).
    dips_rad_s : tuple of float
        Speed dip after each event (rad/s).
    recoveries_s : tuple of float
        Recovery time after each event (s); NaN: not recovered before the next event or the
        end.
    event_peak_i_q_A : tuple of float
        ``max |i_q|`` in each event window (A).
    event_peak_v_V : tuple of float
        ``max sqrt(v_d² + v_q²)`` in each event window (V).
    peak_v_V, peak_v_d_V, peak_v_q_V : float
        Peak voltage magnitude, ``|v_d|`` and ``|v_q|`` over the run (V).
    peak_i_q_A : float
        ``max |i_q|`` over the run (A).
    rms_i_d_A : float
        RMS of the i_d error (``i_d* = 0``) over the run (A).
    limiter_active : bool
        Any limiter bit set in any period.
    limiter_flags : int
        OR of all ``LIMIT_*`` bits of the run.
    limiter_samples : int
        Number of periods with any bit set.
    limiter_last_s : float
        Time of the last period with a bit set (s); NaN if none.
    """

    controller: str
    status: str
    band: float
    t_step: float
    rise_time_s: float
    overshoot_pct: float
    settling_time_s: float
    events: tuple[float, ...]
    dips_rad_s: tuple[float, ...]
    recoveries_s: tuple[float, ...]
    event_peak_i_q_A: tuple[float, ...]
    event_peak_v_V: tuple[float, ...]
    peak_v_V: float
    peak_v_d_V: float
    peak_v_q_V: float
    peak_i_q_A: float
    rms_i_d_A: float
    limiter_active: bool
    limiter_flags: int
    limiter_samples: int
    limiter_last_s: float

    def recovered(self, i: int) -> bool:
        """Whether the speed recovered after event ``i`` (0-based).

        Parameters
        ----------
        i : int
            Load event number, from 0.
        """
        return not math.isnan(self.recoveries_s[i])

    def as_dict(self) -> dict[str, object]:
        """Flat dict, keys named with their units; the event columns numbered from 1
        (``dip_1_rad_s``, ``recovery_1_s``, ``peak_i_q_1_A``, ``peak_v_1_V``, ...). NaN stays
        ``float("nan")``."""
        out: dict[str, object] = {
            "controller": self.controller,
            "rise_time_s": self.rise_time_s,
            "overshoot_pct": self.overshoot_pct,
            "settling_time_s": self.settling_time_s,
        }
        for i, (dip, rec) in enumerate(zip(self.dips_rad_s, self.recoveries_s, strict=True)):
            out[f"dip_{i + 1}_rad_s"] = dip
            out[f"recovery_{i + 1}_s"] = rec
        out.update(
            {
                "peak_v_V": self.peak_v_V,
                "peak_v_d_V": self.peak_v_d_V,
                "peak_v_q_V": self.peak_v_q_V,
                "peak_i_q_A": self.peak_i_q_A,
            }
        )
        for i, (iq, v) in enumerate(zip(self.event_peak_i_q_A, self.event_peak_v_V, strict=True)):
            out[f"peak_i_q_{i + 1}_A"] = iq
            out[f"peak_v_{i + 1}_V"] = v
        out.update(
            {
                "rms_i_d_A": self.rms_i_d_A,
                "limiter_active": self.limiter_active,
                "limiter_flags": self.limiter_flags,
                "limiter_samples": self.limiter_samples,
                "limiter_last_s": self.limiter_last_s,
                "band": self.band,
                "status": self.status,
            }
        )
        return out


def _peak(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else math.nan


def tracking_metrics(
    result: SimulationResult,
    events: Sequence[float] = (),
    t_step: float | None = None,
    band: float = BAND,
) -> TrackingMetrics:
    """Figures of merit of a speed step followed by load steps.

    Parameters
    ----------
    result : SimulationResult
        The run (its ``t, w_ref, w_m, i_d, i_q, v_d, v_q, flags`` and ``status``).
    events : sequence of float
        Load-event instants (s), e.g. ``scenario.events`` (tracking: 1 s and 2 s).
    t_step : float, optional
        Instant of the speed step (s); default the first sample.
    band : float
        Relative tolerance of settling and recovery (0.01 = ±1 % of the reference).

    Returns
    -------
    TrackingMetrics
        See the module docstring for every definition.
    """
    t = np.asarray(result.t, dtype=float)
    w = np.asarray(result.w_m, dtype=float)
    w_ref = np.asarray(result.w_ref, dtype=float)
    events = tuple(sorted(float(e) for e in events))
    ok = result.status == "ok"
    t0 = float(t[0]) if t.size else 0.0
    t_step = t0 if t_step is None else float(t_step)
    edges = (t_step, *events, math.inf)

    def window(i: int) -> np.ndarray:
        return (t >= edges[i]) & (t < edges[i + 1])

    def recovery(sel: np.ndarray, start: float) -> float:
        if not ok and sel.size and sel[-1]:  # the run stopped inside this window
            return math.nan
        return recovery_time(t[sel], w[sel], w_ref[sel], start, band)

    sel = window(0)
    if sel.any():
        k0 = int(np.argmax(sel))
        w_0, w_f = float(w[k0]), float(w_ref[k0])
        rise = rise_time(t[sel], w[sel], w_0, w_f)
        over = overshoot_pct(w[sel], w_0, w_f)
        settle = recovery(sel, t_step)
    else:
        rise = over = settle = math.nan
    dips, recs, ev_iq, ev_v = [], [], [], []
    v_mag = np.hypot(result.v_d, result.v_q)
    i_q = np.asarray(result.i_q, dtype=float)
    for i, t_e in enumerate(events):
        sel = window(i + 1)
        dips.append(speed_dip(w[sel], w_ref[sel]))
        recs.append(recovery(sel, t_e))
        ev_iq.append(_peak(i_q[sel]))
        ev_v.append(_peak(v_mag[sel]))
    flags = np.asarray(result.flags, dtype=np.int64)
    active = np.nonzero(flags)[0]
    return TrackingMetrics(
        controller=str(result.settings.get("controller", {}).get("name", "run")),
        status=result.status,
        band=float(band),
        t_step=t_step,
        rise_time_s=rise,
        overshoot_pct=over,
        settling_time_s=settle,
        events=events,
        dips_rad_s=tuple(dips),
        recoveries_s=tuple(recs),
        event_peak_i_q_A=tuple(ev_iq),
        event_peak_v_V=tuple(ev_v),
        peak_v_V=_peak(v_mag),
        peak_v_d_V=_peak(np.asarray(result.v_d)),
        peak_v_q_V=_peak(np.asarray(result.v_q)),
        peak_i_q_A=_peak(i_q),
        rms_i_d_A=float(np.sqrt(np.mean(np.square(result.i_d)))) if t.size else math.nan,
        limiter_active=bool(active.size),
        limiter_flags=int(np.bitwise_or.reduce(flags)) if flags.size else 0,
        limiter_samples=int(active.size),
        limiter_last_s=float(t[active[-1]]) if active.size else math.nan,
    )


def load_step_rebounds(
    t: ArrayLike, w_m: ArrayLike, w_ref: ArrayLike, events: Sequence[float]
) -> list[float]:
    """Per load event, how far the speed swings *past* the reference after its dip.

    In the window of event ``i`` (``[t_i, t_{i+1})``, the last to the end), after the
    sample of the largest deviation below the reference: ``max(0, max(ω_m − ω_ref))``.

    Parameters
    ----------
    t : sequence of float
        Sample times (s).
    w_m, w_ref : sequence of float
        Speed and its reference at those times (rad/s).
    events : sequence of float
        Load event times (s).

    Returns
    -------
    list of float
        One rebound (rad/s) per event: zero for a response that creeps back without
        crossing the reference, positive for one that oscillates, NaN for an empty window.
    """
    ts = np.asarray(t, dtype=float)
    e = np.asarray(w_m, dtype=float) - np.asarray(w_ref, dtype=float)
    edges = [*sorted(float(x) for x in events), math.inf]
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = np.nonzero((ts >= a) & (ts < b))[0]
        if sel.size == 0:
            out.append(math.nan)
            continue
        k = int(sel[np.argmin(e[sel])])
        out.append(max(0.0, float(np.max(e[k : sel[-1] + 1]))))
    return out


#: The statistics :func:`trace_stats` returns.
TRACE_STATS = ("rms_i_d_A", "max_abs_i_d_A", "rms_i_q_A", "mean_i_q_A", "speed_pp_rad_s")


def trace_stats(trace: Mapping[str, Any]) -> dict[str, float]:
    """Statistics of a sweep point's time trace over its estimation window.

    Parameters
    ----------
    trace : mapping
        ``time_s``, ``i_d_A``, ``i_q_A``, ``speed_rad_s`` (sequences) and
        ``window_start_s`` (s), as a sweep point's trace holds them.

    Returns
    -------
    dict
        :data:`TRACE_STATS`: RMS and largest |i_d|, RMS and mean i_q (A), peak-to-peak speed
        (rad/s) over the samples at or after ``window_start_s``; NaN for an empty window.
    """
    t = np.asarray(trace["time_s"], dtype=float)
    sel = t >= float(trace["window_start_s"]) - 1e-12
    if not sel.any():
        return dict.fromkeys(TRACE_STATS, math.nan)
    i_d = np.asarray(trace["i_d_A"], dtype=float)[sel]
    i_q = np.asarray(trace["i_q_A"], dtype=float)[sel]
    w = np.asarray(trace["speed_rad_s"], dtype=float)[sel]
    return {
        "rms_i_d_A": float(np.sqrt(np.mean(i_d**2))),
        "max_abs_i_d_A": float(np.max(np.abs(i_d))),
        "rms_i_q_A": float(np.sqrt(np.mean(i_q**2))),
        "mean_i_q_A": float(np.mean(i_q)),
        "speed_pp_rad_s": float(np.ptp(w)),
    }
