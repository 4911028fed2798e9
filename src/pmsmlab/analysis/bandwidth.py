"""The closed-loop speed bandwidth with its resonance peak, small-signal and at the bench
amplitude.

Small signal (:func:`speed_bandwidth`): the gain ``|T(f)| = |δω_m/δω_ref|`` of the exact
sampled-data linearization (:class:`~pmsmlab.analysis.linear.ClosedLoop`) on a log grid of
:data:`GRID_POINTS` frequencies up to ``f_max``. The bandwidth is its first downward
crossing of :data:`BANDWIDTH_DB` (−3 dB), refined by ``brentq`` in log f; NaN if the gain
starts below the level or never falls to it. The resonance peak is the largest gain on the
grid, refined on a finer grid between its neighbours and by a parabola in log f (dB). With a
peak above :data:`RESONANT_DB` the −3 dB point alone misrepresents the loop (it can sit
above a +10 dB resonance), so :meth:`Bandwidth.text` always states the peak then.

At the bench amplitude (:func:`bench_check`): a simulated reference sweep
(:func:`pmsmlab.analysis.sweep.run_sweep`) at the amplitude a bench would use (the paper's
1 rad/s, at the Bode sweep's operating point) on :data:`CHECK_POINTS` log-spaced
frequencies from a third of the small-signal −3 dB point (or of a resonance below it) up to
1.25 times it. The measured gain between the checked frequencies is the linear gain plus the
measured departure from it, ``Δ = measured − predicted`` (dB), interpolated linearly in log
f: with no limiter acting Δ ≈ 0 and the bench bandwidth is the small-signal one. The
measured −3 dB point is the first downward crossing of that gain (``brentq`` in log f); the
frequencies at which a limiter acts in the estimation window are where the linear answer
stops describing the loop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pmsmlab.analysis.linear import ClosedLoop, linear_closed_loop
from pmsmlab.analysis.sweep import run_sweep
from pmsmlab.analysis.sweep_settings import DEFAULTS, SweepSettings
from pmsmlab.control.registry import make_controller
from pmsmlab.params import InverterParams, MotorParams

#: The gain level of the bandwidth (dB).
BANDWIDTH_DB = -3.0
#: A resonance peak above this (dB) is stated with every bandwidth taken from its curve.
RESONANT_DB = 3.0
#: Log-spaced frequencies of the small-signal scan.
GRID_POINTS = 400
#: Frequencies of the bench-amplitude check.
CHECK_POINTS = 7


@dataclass(frozen=True)
class Bandwidth:
    """A closed-loop speed bandwidth with the resonance peak of its curve.

    Attributes
    ----------
    f_3db_hz : float
        First downward crossing of −3 dB (Hz), NaN if none.
    peak_db : float
        Largest gain ``20 log10 |T|`` below the scan's upper end (dB).
    peak_hz : float
        Where it is (Hz).
    """

    f_3db_hz: float
    peak_db: float
    peak_hz: float

    @property
    def resonant(self) -> bool:
        """True when the peak exceeds :data:`RESONANT_DB`."""
        return self.peak_db > RESONANT_DB

    def text(self) -> str:
        """``"39.6 Hz"``, or with a resonance ``"122.5 Hz (peak +10.1 dB at 89 Hz)"``."""
        return bandwidth_text(self.f_3db_hz, self.peak_db, self.peak_hz)


def bandwidth_text(f_3db_hz: float, peak_db: float, peak_hz: float) -> str:
    """A bandwidth as text, with its resonance peak when above :data:`RESONANT_DB`.

    Parameters
    ----------
    f_3db_hz : float
        The −3 dB point (Hz); NaN reads "none".
    peak_db, peak_hz : float
        The peak of its curve (dB, Hz).
    """
    bw = f"{f_3db_hz:.1f} Hz" if math.isfinite(f_3db_hz) else "none"
    if math.isfinite(peak_db) and peak_db > RESONANT_DB:
        return f"{bw} (peak {peak_db:+.1f} dB at {peak_hz:.3g} Hz)"
    return bw


def gains_db(cl: ClosedLoop, f_hz: np.ndarray) -> np.ndarray:
    """``20 log10 |δω_m/δω_ref|`` at every frequency of ``f_hz`` (dB), in one batched solve.

    Parameters
    ----------
    cl : ClosedLoop
        The linear closed loop.
    f_hz : numpy.ndarray
        Frequencies (Hz).
    """
    z = np.exp(2j * np.pi * np.asarray(f_hz) * cl.T_s)
    b = (z[:, None] ** np.arange(cl.B_ref.shape[1])[None, :]) @ cl.B_ref.T
    m = z[:, None, None] * np.eye(cl.A.shape[0])[None] - cl.A[None]
    return 20.0 * np.log10(np.abs(np.linalg.solve(m, b[:, :, None])[:, 2, 0]))


def speed_bandwidth(
    cl: ClosedLoop, f_max: float, f_min: float = 0.05, points: int = GRID_POINTS
) -> Bandwidth:
    """The small-signal bandwidth and resonance peak of ``cl`` (module docstring).

    Parameters
    ----------
    cl : ClosedLoop
        The linear closed loop (stable).
    f_max : float
        Upper end of the scan (Hz), at most the Nyquist frequency ``1/(2 T_s)``; the scan
        stops at 0.999 of it.
    f_min : float
        Lower end (Hz).
    points : int
        Scan points.
    """
    from scipy.optimize import brentq

    log_f = np.linspace(math.log(f_min), math.log(0.999 * f_max), points)
    g = gains_db(cl, np.exp(log_f))
    peak_db, peak_hz = _peak(cl, log_f, g)

    def above(x: float) -> float:
        return 20.0 * math.log10(abs(cl.speed_per_reference(math.exp(x)))) - BANDWIDTH_DB

    f_3db = math.nan
    crossing = np.nonzero((g[:-1] > BANDWIDTH_DB) & (g[1:] <= BANDWIDTH_DB))[0]
    if g[0] > BANDWIDTH_DB and crossing.size:
        i = int(crossing[0])
        f_3db = math.exp(brentq(above, log_f[i], log_f[i + 1], xtol=1e-12))
    return Bandwidth(f_3db, peak_db, peak_hz)


def _peak(cl: ClosedLoop, log_f: np.ndarray, g: np.ndarray) -> tuple[float, float]:
    """The largest gain (dB) and where (Hz): the grid's maximum, refined on 65 points
    between its neighbours and by the parabola through the three around the best of them."""
    k = int(np.argmax(g))
    if not 0 < k < g.size - 1:
        return float(g[k]), float(math.exp(log_f[k]))
    x = np.linspace(log_f[k - 1], log_f[k + 1], 65)
    y = gains_db(cl, np.exp(x))
    j = min(max(int(np.argmax(y)), 1), x.size - 2)
    a, b, c = y[j - 1 : j + 2]
    d = 0.5 * (a - c) / (a - 2 * b + c) if a - 2 * b + c < 0 else 0.0
    return float(b - 0.25 * (a - c) * d), float(math.exp(x[j] + d * (x[1] - x[0])))


def check_frequencies(bw: Bandwidth, f_nyquist: float, points: int = CHECK_POINTS) -> list[float]:
    """The frequencies of the bench-amplitude check (module docstring), below 0.45 of
    ``2 f_nyquist`` (the sweep's own margin to Nyquist).

    Parameters
    ----------
    bw : Bandwidth
        The small-signal bandwidth (its −3 dB point finite).
    f_nyquist : float
        Half the control rate (Hz).
    points : int
        How many.
    """
    lo = min(bw.f_3db_hz, bw.peak_hz if bw.resonant else math.inf) / 3.0
    hi = min(1.25 * bw.f_3db_hz, 0.9 * f_nyquist)
    return [float(f) for f in np.geomspace(lo, hi, points)]


def measured_crossing(cl: ClosedLoop, f_hz: list[float], delta_db: list[float]) -> float:
    """The bench −3 dB point (Hz, module docstring): the first downward crossing of the
    linear gain plus the interpolated departure ``delta_db``; NaN if the gain is already
    below −3 dB at the first checked frequency or does not fall to it by the last.

    Parameters
    ----------
    cl : ClosedLoop
        The linear closed loop.
    f_hz : list of float
        The checked frequencies (Hz), increasing.
    delta_db : list of float
        Measured minus predicted gain at each (dB); NaN for a failed point.
    """
    from scipy.optimize import brentq

    ok = [(math.log(f), d) for f, d in zip(f_hz, delta_db, strict=True) if math.isfinite(d)]
    if not ok:
        return math.nan
    xs, ds = np.array([x for x, _ in ok]), np.array([d for _, d in ok])

    def above(x: np.ndarray) -> np.ndarray:
        return gains_db(cl, np.exp(x)) + np.interp(x, xs, ds) - BANDWIDTH_DB

    grid = np.linspace(xs[0], xs[-1], GRID_POINTS)
    h = above(grid)
    if h[0] <= 0.0:
        return math.nan
    down = np.nonzero((h[:-1] > 0.0) & (h[1:] <= 0.0))[0]
    if not down.size:
        return math.nan
    i = int(down[0])
    root = brentq(lambda x: float(above(np.array([x]))[0]), grid[i], grid[i + 1], xtol=1e-12)
    return float(math.exp(root))


def bench_check(
    controller: str,
    options: dict[str, Any],
    motor: MotorParams,
    inverter: InverterParams,
    bw: Bandwidth,
    *,
    integrator: str = "exact",
    plant_motor: MotorParams | None = None,
) -> dict[str, Any]:
    """The bench-amplitude check of a small-signal bandwidth (module docstring).

    Parameters
    ----------
    controller : str
        Registry name.
    options : dict
        Its settings (:func:`pmsmlab.control.registry.make_controller`).
    motor : MotorParams
        The design motor.
    inverter : InverterParams
        The inverter (its rate bounds the frequencies).
    bw : Bandwidth
        The small-signal bandwidth of the same loop.
    integrator : str
        Interval integrator of the simulations.
    plant_motor : MotorParams, optional
        The simulated plant, if not ``motor``.

    Returns
    -------
    dict
        ``bench_amplitude_rad_s``, ``bench_bandwidth_hz`` (measured −3 dB point, NaN if not
        crossed in the checked band), ``bench_gain_max_db``, ``bench_limiters`` (the
        limiters seen, ``""`` if none), ``bench_limiter_from_hz``, ``bench_limiter_to_hz``
        (lowest and highest checked frequency with a limiter acting; NaN if none) and
        ``bench_points`` (per checked frequency: ``frequency_hz``, ``gain_db``,
        ``predicted_gain_db``, ``limiters``, ``error``).
    """
    amplitude = DEFAULTS["bode"]["amplitude"]
    out: dict[str, Any] = {
        "bench_amplitude_rad_s": amplitude,
        "bench_bandwidth_hz": math.nan,
        "bench_gain_max_db": math.nan,
        "bench_limiters": "",
        "bench_limiter_from_hz": math.nan,
        "bench_limiter_to_hz": math.nan,
        "bench_points": [],
    }
    if not math.isfinite(bw.f_3db_hz):
        return out
    freqs = check_frequencies(bw, 0.5 / inverter.T_s)
    settings = SweepSettings(kind="bode", frequencies=tuple(freqs), integrator=integrator)
    ctrl = make_controller(controller, motor, inverter, **options)
    cl = linear_closed_loop(ctrl, plant_motor or motor, inverter, *settings.operating_point())
    res = run_sweep(
        settings,
        [controller],
        motor,
        inverter,
        options,
        executor="serial",
        progress=False,
        plant_motor=plant_motor,
    )
    pts = [p for p in res.points if not p.trace_only]
    gains = [20 * math.log10(abs(p.measured)) if not p.error else math.nan for p in pts]
    predicted = [20 * math.log10(abs(p.predicted)) for p in pts]
    limited = [p for p in pts if p.limiters]
    delta = [g - q for g, q in zip(gains, predicted, strict=True)]
    out.update(
        bench_bandwidth_hz=measured_crossing(cl, freqs, delta),
        bench_gain_max_db=max((g for g in gains if math.isfinite(g)), default=math.nan),
        bench_limiters="+".join(dict.fromkeys(n for p in limited for n in p.limiters.split("+"))),
        bench_points=[
            {
                "frequency_hz": p.frequency_hz,
                "gain_db": g,
                "predicted_gain_db": q,
                "limiters": p.limiters,
                "error": p.error or "",
            }
            for p, g, q in zip(pts, gains, predicted, strict=True)
        ],
    )
    if limited:
        out["bench_limiter_from_hz"] = min(p.frequency_hz for p in limited)
        out["bench_limiter_to_hz"] = max(p.frequency_hz for p in limited)
    return out


def bench_text(row: Mapping[str, Any]) -> str:
    """The bench-amplitude check of a row in words: the measured −3 dB point and where a
    limiter acts.

    Parameters
    ----------
    row : dict
        With the keys :func:`bench_check` returns.
    """
    if not row.get("bench_points"):
        return "not checked"
    bw = row["bench_bandwidth_hz"]
    text = f"{bw:.1f} Hz" if math.isfinite(bw) else "not crossed in the checked band"
    text = f"at ±{row['bench_amplitude_rad_s']:g} rad/s: −3 dB {text}"
    if row["bench_limiters"]:
        lo, hi = row["bench_limiter_from_hz"], row["bench_limiter_to_hz"]
        text += f"; {row['bench_limiters']} limiter acts at {lo:.3g}-{hi:.3g} Hz"
    else:
        text += "; no limiter acts"
    return text
