"""The paper's statements, each with an explicit criterion evaluated on the measured tables.

Every statement of Negri et al. (2018) that this project's experiments can test is one
:class:`Claim`: the paper's words (quoted verbatim from the paper's text, LaTeX rendered as
Unicode), a short statement, the criterion in words, and a *check*: a pure function of the
measured tables that returns a :class:`Verdict` — ``"holds"``, ``"does not hold"`` or
``"not comparable"`` (the data needed are not in the run, e.g. no measured frequency in the
band) — with the numbers it looked at and a one-line reason. Nothing here simulates: the
checks read plain rows (dicts) such as :func:`pmsmlab.report.sweeps.rows` and
:meth:`pmsmlab.analysis.metrics.TrackingMetrics.as_dict` produce, so each criterion can be
unit-tested on small synthetic tables.

The tables (fields of :class:`Measured`)
----------------------------------------
``table2``
    Rows ``{"loop", "quantity", "computed", "printed", "rel_diff"}`` (Table II).
``tracking``
    ``{display name: row}``: the metrics row of the tracking run plus the per-event
    rebound (:func:`load_step_rebounds`) as ``rebound_{i}_rad_s`` and ``w_ref_rad_s``.
``stiffness``, ``bode``
    Sweep rows (``controller``, ``frequency_hz``, ``stiffness_db`` or ``gain_db``,
    ``phase_deg``, ``limiters``, ``flag`` ...); trace-only points excluded.
``stiffness_traces``, ``bode_traces``
    The same rows for the time-trace points (10 Hz stiffness, 15 Hz Bode) with the
    statistics of :func:`trace_stats` added.
``peak``
    :func:`peak_analysis` of the paper's PI-1 design plus the linear prediction's peak.
``bode_amplitude``
    PI-1 Bode rows at a larger amplitude (5 rad/s) around PI-1's peak: does a limiter act?
``bode_high_speed``
    PI-1 Bode rows at a higher operating speed (10 rad/s), 10-25 Hz.
``motor``
    ``{"J", "B_m", "k_e"}`` and the PI design (``w_ci``, ``w_cw``, ``w_z_factor``).

Frequencies are matched across controllers by their value rounded to 1e-9 Hz (the sweeps
use the same grid for every controller); points that failed (NaN) count as not measured.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

HOLDS = "holds"
FAILS = "does not hold"
NOT_COMPARABLE = "not comparable"
VERDICTS = (HOLDS, FAILS, NOT_COMPARABLE)

# ---------------------------------------------------------------- criteria, as numbers
#: Table II: computed values within this relative difference of the printed ones (the
#: printed values carry four significant digits, and mix ω_ci = 628 and 2π·100 rad/s).
TABLE2_REL_TOL = 5e-3
#: "regulate i_d to zero" (tracking): RMS of i_d over the run at most this fraction of the
#: run's peak |i_q|.
ID_ZERO_FRACTION = 0.01
#: "regulated to zero" (15 Hz traces): RMS of i_d in the estimation window at most this
#: fraction of the RMS of i_q there.
ID_ZERO_TRACE_FRACTION = 0.05
#: "much faster": rise time at most this fraction of the other's.
MUCH_FASTER_RATIO = 2.0 / 3.0
#: "slow convergence": recovery at least this many times PI-1's, or none before the next
#: event.
SLOW_RECOVERY_RATIO = 3.0
#: "similar tracking dynamics": rise times within this relative difference.
SIMILAR_RISE_REL = 0.25
#: "more attenuation" at 10 Hz: stiffness larger by at least this (dB).
MORE_ATTENUATION_DB = 1.0
#: Low-frequency stiffness band (Hz) where "the controller is the main responsible".
LOW_BAND_HZ = (2.0, 4.0)
#: The paper's medium band (Hz), and how much greater "slightly greater" may be (dB).
MID_BAND_HZ = (30.0, 100.0)
SLIGHTLY_DB = 3.0
#: "All controllers result in the same stiffness" (inertia): within this of |jωJ + B_m| (dB)
#: at the highest measured frequency, which must be at least HIGH_FREQ_MIN_HZ.
INERTIA_TOL_DB = 1.0
HIGH_FREQ_MIN_HZ = 100.0
#: "practically unitary gain": within ±UNITY_TOL_DB of 0 dB; "amplified": above AMPLIFIED_DB.
UNITY_TOL_DB = 1.0
AMPLIFIED_DB = 1.0
#: Bandwidth: the first downward crossing of this gain level (dB), interpolated in log f.
BANDWIDTH_LEVEL_DB = -3.0
#: PI-1 peak: the paper's value and how close "approximately" is (dB).
PAPER_PEAK_DB = 7.88
PEAK_TOL_DB = 1.0
#: "very similar responses" above 30 Hz: gains within ALIKE_DB at every frequency > ALIKE_HZ.
ALIKE_HZ = 30.0
ALIKE_DB = 1.0
#: "significant phase delay reduction": MPC-2 lags at most LAG_RATIO of MPC-1's lag at every
#: measured frequency up to LAG_UP_TO_HZ.
LAG_RATIO = 0.5
LAG_UP_TO_HZ = 50.0
#: PI phases "starting at nearly 0, moving towards −180°": |phase| at the lowest frequency
#: at most START_PHASE_DEG, never rising by more than PHASE_RISE_TOL_DEG between neighbours,
#: and at most END_PHASE_DEG at the highest (which must be >= HIGH_FREQ_MIN_HZ).
START_PHASE_DEG = 15.0
PHASE_RISE_TOL_DEG = 2.0
END_PHASE_DEG = -135.0
#: MPC-2 phase "positive slope starting from 50 Hz".
SLOPE_FROM_HZ = 50.0
#: "attenuation almost total" at high frequency: gain at most this (dB).
ALMOST_TOTAL_DB = -20.0

_NAN = float("nan")


# ---------------------------------------------------------------- results
@dataclass(frozen=True)
class Verdict:
    """The outcome of one claim's check.

    Attributes
    ----------
    verdict : str
        :data:`HOLDS`, :data:`FAILS` or :data:`NOT_COMPARABLE`.
    measured : str
        This project's numbers the verdict rests on, short.
    reason : str
        One line: why the criterion is met or not.
    evidence_rows : tuple of dict
        The rows of the measured table that contradict the statement (or, for a claim that
        holds, none); shown in the report beside links to the figure and the CSV.
    evidence_table : str
        Which table ``evidence_rows`` come from (``"stiffness"``, ``"bode"``, ...).
    values : dict
        The numbers, for ``claims.json``.
    """

    verdict: str
    measured: str
    reason: str
    evidence_rows: tuple[dict, ...] = ()
    evidence_table: str = ""
    values: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")


@dataclass
class Measured:
    """The measured tables the checks read (module docstring); None = not measured."""

    table2: list[dict] | None = None
    tracking: dict[str, dict] | None = None
    stiffness: list[dict] | None = None
    bode: list[dict] | None = None
    stiffness_traces: list[dict] | None = None
    bode_traces: list[dict] | None = None
    peak: dict | None = None
    bode_amplitude: list[dict] | None = None
    bode_high_speed: list[dict] | None = None
    motor: dict | None = None


@dataclass(frozen=True)
class Claim:
    """One statement of the paper and how it is checked.

    Attributes
    ----------
    id : str
        ``"C1"``, ``"C2"``, ... in the paper's order.
    slug : str
        Stable short name (file anchors, tests).
    section : str
        Where in the paper (``"III"``, ``"V-A"``, ...).
    figures : str
        The paper's table or figures the statement is about.
    statement : str
        The statement, short, in this project's words.
    quote : str
        The paper's words.
    criterion : str
        The criterion, in words (the numbers are the module constants).
    needs : tuple of str
        The :class:`Measured` fields the check reads; if one is None the claim is
        "not comparable".
    check : callable
        ``check(*tables) -> Verdict``, the tables in the order of ``needs``.
    artifacts : tuple of str
        Keys of the files that show the evidence (resolved to paths by the report).
    """

    id: str
    slug: str
    section: str
    figures: str
    statement: str
    quote: str
    criterion: str
    needs: tuple[str, ...]
    check: Callable[..., Verdict]
    artifacts: tuple[str, ...] = ()


@dataclass(frozen=True)
class ClaimResult:
    """A claim with its verdict."""

    claim: Claim
    verdict: Verdict

    def row(self) -> dict[str, str]:
        """The ``claims.csv`` row (text)."""
        c, v = self.claim, self.verdict
        return {"id": c.id, "slug": c.slug, "section": c.section, "figures": c.figures,
                "statement": c.statement, "quote": c.quote, "criterion": c.criterion,
                "measured": v.measured, "verdict": v.verdict, "reason": v.reason}


# ---------------------------------------------------------------- helpers
def _finite(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _fkey(f: float) -> float:
    return round(float(f), 9)


def curve(rows: Iterable[Mapping], controller: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz, increasing) and finite values of ``key`` of one controller."""
    pts = sorted((float(r["frequency_hz"]), float(r[key])) for r in rows
                 if r["controller"] == controller and _finite(r.get(key)))
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


def common(rows: Iterable[Mapping], names: Sequence[str], key: str,
           band: tuple[float, float] = (0.0, math.inf)) -> dict[float, dict[str, float]]:
    """``{f: {name: value}}`` at the frequencies in ``band`` (inclusive) where every one of
    ``names`` has a finite ``key``; ordered by frequency."""
    by_f: dict[float, dict[str, float]] = {}
    for r in rows:
        f = float(r["frequency_hz"])
        if r["controller"] in names and band[0] <= f <= band[1] and _finite(r.get(key)):
            by_f.setdefault(_fkey(f), {})[r["controller"]] = float(r[key])
    return {f: v for f, v in sorted(by_f.items()) if all(n in v for n in names)}


def _rows_at(rows: Iterable[Mapping], names: Sequence[str], freqs: Iterable[float],
             cols: Sequence[str]) -> tuple[dict, ...]:
    fs = {_fkey(f) for f in freqs}
    out = [{c: r.get(c) for c in ("controller", "frequency_hz", *cols)} for r in rows
           if r["controller"] in names and _fkey(r["frequency_hz"]) in fs]
    return tuple(sorted(out, key=lambda r: (r["frequency_hz"], names.index(r["controller"]))))


def _missing(what: str) -> Verdict:
    return Verdict(NOT_COMPARABLE, "-", f"not measured in this run: {what}")


def _fmt(x: float, spec: str = ".2f") -> str:
    return "n/a" if not _finite(x) else format(x, spec)


def _range(vals: Sequence[float], unit: str = "dB") -> str:
    vals = [v for v in vals if _finite(v)]
    if not vals:
        return "n/a"
    if len(vals) == 1:
        return f"{vals[0]:.1f} {unit}"
    return f"{vals[0]:.1f}…{vals[-1]:.1f} {unit}"


def _band_text(f: Sequence[float]) -> str:
    return f"{len(f)} frequencies, {min(f):.3g}-{max(f):.3g} Hz" if len(f) > 1 \
        else f"{f[0]:.3g} Hz"


def inertia_db(f_hz: float, J: float, B_m: float) -> float:
    """Stiffness of the bare inertia ``|jωJ + B_m|`` in dB re 1 N m/(rad/s)."""
    return 20.0 * math.log10(abs(2j * math.pi * f_hz * J + B_m))


def unwrap_deg(phase_deg: Sequence[float]) -> np.ndarray:
    """Unwrapped phase (deg), starting in (−180, 180]."""
    return np.degrees(np.unwrap(np.radians(np.asarray(phase_deg, dtype=float))))


#: Largest wrapped phase change between neighbouring frequencies that is unwrapped without
#: ambiguity (deg); a coarser grid makes the phase claims "not comparable".
UNWRAP_MAX_STEP_DEG = 120.0


def unwrap_ambiguous(phase_deg: Sequence[float]) -> bool:
    """True if some neighbouring phases differ (wrapped) by more than
    :data:`UNWRAP_MAX_STEP_DEG`: the grid is too coarse to tell a lead from a lag."""
    p = np.asarray(phase_deg, dtype=float)
    if p.size < 2:
        return False
    steps = (np.diff(p) + 180.0) % 360.0 - 180.0
    return bool(np.any(np.abs(steps) > UNWRAP_MAX_STEP_DEG))


def bandwidth_hz(f: Sequence[float], gain_db: Sequence[float],
                 level_db: float = BANDWIDTH_LEVEL_DB) -> tuple[float, str]:
    """The frequency where the gain first falls through ``level_db``, by linear
    interpolation of the gain (dB) against log10 f between the two measured neighbours.

    Returns
    -------
    (float, str)
        ``(f, "=")`` for a crossing; ``(f_max, ">")`` if the gain never falls below the level
        in the measured range (a lower bound); ``(f_min, "<")`` if it is already below at the
        lowest frequency (an upper bound); ``(nan, "")`` for no data.
    """
    f = np.asarray(f, dtype=float)
    g = np.asarray(gain_db, dtype=float)
    if f.size == 0:
        return _NAN, ""
    if g[0] < level_db:
        return float(f[0]), "<"
    below = np.nonzero(g < level_db)[0]
    if below.size == 0:
        return float(f[-1]), ">"
    j = int(below[0])
    x0, x1 = math.log10(f[j - 1]), math.log10(f[j])
    frac = (g[j - 1] - level_db) / (g[j - 1] - g[j])
    return float(10.0 ** (x0 + frac * (x1 - x0))), "="


def _bw_text(bw: tuple[float, str]) -> str:
    v, k = bw
    return "n/a" if not k else f"{'' if k == '=' else k}{v:.3g} Hz"


def load_step_rebounds(t: Sequence[float], w_m: Sequence[float], w_ref: Sequence[float],
                       events: Sequence[float]) -> list[float]:
    """Per load event, how far the speed swings *past* the reference after its dip.

    In the window of event ``i`` (``[t_i, t_{i+1})``, the last to the end), after the
    sample of the largest deviation below the reference: ``max(0, max(ω_m − ω_ref))``
    (rad/s). Zero for a response that creeps back without crossing the reference; positive
    for one that oscillates. NaN for an empty window.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(w_m, dtype=float) - np.asarray(w_ref, dtype=float)
    edges = [*sorted(float(x) for x in events), math.inf]
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = np.nonzero((t >= a) & (t < b))[0]
        if sel.size == 0:
            out.append(_NAN)
            continue
        k = int(sel[np.argmin(e[sel])])
        after = e[k:sel[-1] + 1]
        out.append(max(0.0, float(np.max(after))))
    return out


def trace_stats(trace: Mapping[str, Sequence[float]]) -> dict[str, float]:
    """Statistics of a sweep point's time trace over its estimation window.

    Returns ``rms_i_d_A``, ``max_abs_i_d_A``, ``rms_i_q_A``, ``mean_i_q_A`` and
    ``speed_pp_rad_s`` (peak-to-peak speed) over the samples at or after
    ``trace["window_start_s"]``.
    """
    t = np.asarray(trace["time_s"], dtype=float)
    sel = t >= float(trace["window_start_s"]) - 1e-12
    i_d = np.asarray(trace["i_d_A"], dtype=float)[sel]
    i_q = np.asarray(trace["i_q_A"], dtype=float)[sel]
    w = np.asarray(trace["speed_rad_s"], dtype=float)[sel]
    if not sel.any():
        return {k: _NAN for k in ("rms_i_d_A", "max_abs_i_d_A", "rms_i_q_A", "mean_i_q_A",
                                  "speed_pp_rad_s")}
    return {"rms_i_d_A": float(np.sqrt(np.mean(i_d ** 2))),
            "max_abs_i_d_A": float(np.max(np.abs(i_d))),
            "rms_i_q_A": float(np.sqrt(np.mean(i_q ** 2))),
            "mean_i_q_A": float(np.mean(i_q)),
            "speed_pp_rad_s": float(np.ptp(w))}


# ---------------------------------------------------------------- continuous-time analysis
def ct_closed_loop(f_hz: Sequence[float] | float, J: float, B_m: float, k_e: float,
                   w_ci: float, w_cw: float, w_z_factor: float,
                   delay_s: float = 0.0) -> np.ndarray:
    """ω_m/ω_ref of the paper's cascade in continuous time with an *ideal* current loop.

    The current loop is what the IMC design makes it, ``ω_ci/(s + ω_ci)``; the speed PI
    ``K_p + K_i/s`` with ``K_p = ω_cω J/(1.5 k_e)``, ``K_i = K_p ω_z``, ``ω_z = w_z_factor
    B_m/J`` (eq. 8, Table II); the mechanics ``1.5 k_e/(sJ + B_m)`` (eq. 6); an optional
    pure delay ``e^{−s delay_s}`` in the loop. Returns ``T = L/(1 + L)`` at ``f_hz``
    (complex).
    """
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    K_p = w_cw * J / (1.5 * k_e)
    K_i = K_p * w_z_factor * B_m / J
    loop = ((K_p + K_i / s) * w_ci / (s + w_ci) * 1.5 * k_e / (s * J + B_m)
            * np.exp(-s * delay_s))
    return loop / (1.0 + loop)


def ct_peak(J: float, B_m: float, k_e: float, w_ci: float, w_cw: float, w_z_factor: float,
            delay_s: float = 0.0, f_range: tuple[float, float] = (0.05, 500.0)
            ) -> tuple[float, float]:
    """Peak gain (dB) of :func:`ct_closed_loop` and its frequency (Hz): the maximum on a
    2000-point log grid, refined by a bounded scalar search between the grid neighbours."""
    from scipy.optimize import minimize_scalar

    def gain_db(f: float) -> float:
        return float(20.0 * np.log10(np.abs(ct_closed_loop(f, J, B_m, k_e, w_ci, w_cw,
                                                           w_z_factor, delay_s))))
    grid = np.geomspace(*f_range, 2000)
    g = 20.0 * np.log10(np.abs(ct_closed_loop(grid, J, B_m, k_e, w_ci, w_cw, w_z_factor,
                                              delay_s)))
    i = int(np.argmax(g))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(lambda f: -gain_db(f), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-6})
    if -res.fun >= g[i]:
        return float(-res.fun), float(res.x)
    return float(g[i]), float(grid[i])


def _solve_monotone(fn: Callable[[float], float], lo: float, hi: float, n: int = 60) -> float:
    """Smallest root of ``fn`` on [lo, hi] found by scanning ``n`` log/lin-spaced points
    and refining the first sign change with brentq; NaN if there is none."""
    from scipy.optimize import brentq

    xs = np.geomspace(lo, hi, n) if lo > 0 else np.linspace(lo, hi, n)
    vals = [fn(float(x)) for x in xs]
    for a, b, fa, fb in zip(xs[:-1], xs[1:], vals[:-1], vals[1:], strict=True):
        if fa == 0.0:
            return float(a)
        if fa < 0.0 < fb or fb < 0.0 < fa:
            return float(brentq(fn, a, b, xtol=1e-9 * max(1.0, abs(b))))
    return _NAN


def peak_analysis(J: float, B_m: float, k_e: float, w_ci: float = 628.0, w_cw: float = 62.8,
                  w_z_factor: float = 6000.0, target_db: float = PAPER_PEAK_DB) -> dict:
    """What the paper's PI-1 design gives for the closed-loop peak in continuous time, and
    what it would take to reach ``target_db``.

    Returns
    -------
    dict
        ``ct_peak_db``, ``ct_peak_hz``: :func:`ct_peak` of the design as printed;
        ``zero_factor_for_target``: the ω_z/(B_m/J) that gives ``target_db`` (other settings
        unchanged) and ``zero_factor_peak_hz``, where that peak lies;
        ``delay_for_target_s``: the extra pure loop delay that gives it, and
        ``delay_peak_hz``; ``target_db``; and the design inputs. NaN where no value in the
        searched range (factor up to 50×, delay up to 50 ms) reaches the target.
    """
    peak_db, peak_hz = ct_peak(J, B_m, k_e, w_ci, w_cw, w_z_factor)

    def by_factor(x: float) -> float:
        return ct_peak(J, B_m, k_e, w_ci, w_cw, x)[0] - target_db

    def by_delay(d: float) -> float:
        return ct_peak(J, B_m, k_e, w_ci, w_cw, w_z_factor, delay_s=d)[0] - target_db
    factor = _solve_monotone(by_factor, w_z_factor, 50.0 * w_z_factor, 40)
    delay = _solve_monotone(by_delay, 0.0, 0.05, 51)
    f_factor = (ct_peak(J, B_m, k_e, w_ci, w_cw, factor)[1] if math.isfinite(factor)
                else _NAN)
    f_delay = (ct_peak(J, B_m, k_e, w_ci, w_cw, w_z_factor, delay_s=delay)[1]
               if math.isfinite(delay) else _NAN)
    return {"ct_peak_db": peak_db, "ct_peak_hz": peak_hz, "target_db": target_db,
            "zero_factor_for_target": factor, "zero_factor_peak_hz": f_factor,
            "delay_for_target_s": delay, "delay_peak_hz": f_delay,
            "J": J, "B_m": B_m, "k_e": k_e, "w_ci": w_ci, "w_cw": w_cw,
            "w_z_factor": w_z_factor}


# ---------------------------------------------------------------- checks: Table II
def check_table2(table2: Sequence[Mapping]) -> Verdict:
    """Holds if every computed value of Table II is within :data:`TABLE2_REL_TOL` of the
    printed one (relative)."""
    rows = [r for r in table2 if _finite(r.get("rel_diff"))]
    if not rows:
        return _missing("Table II")
    worst = max(rows, key=lambda r: abs(r["rel_diff"]))
    bad = tuple(dict(r) for r in rows if abs(r["rel_diff"]) > TABLE2_REL_TOL)
    measured = (f"largest difference {100 * worst['rel_diff']:+.3f} % ({worst['loop']} "
                f"{worst['quantity']}: {worst['computed']:.5g} vs {worst['printed']:.5g})")
    if bad:
        return Verdict(FAILS, measured, f"{len(bad)} value(s) differ by more than "
                       f"{100 * TABLE2_REL_TOL:g} %", bad, "table2")
    return Verdict(HOLDS, measured, f"all {len(rows)} values within "
                   f"{100 * TABLE2_REL_TOL:g} % of the printed ones",
                   values={"max_rel_diff": worst["rel_diff"]})


# ---------------------------------------------------------------- checks: tracking
def _get(tracking: Mapping[str, Mapping], name: str) -> Mapping | None:
    return tracking.get(name)


def _events(row: Mapping, prefix: str, suffix: str) -> list[float]:
    out, i = [], 1
    while f"{prefix}_{i}_{suffix}" in row:
        out.append(float(row[f"{prefix}_{i}_{suffix}"]))
        i += 1
    return out


def check_pi_id_zero(tracking: Mapping[str, Mapping], names: Sequence[str] = ("PI-1", "PI-2")
                     ) -> Verdict:
    """Holds if, for every PI, RMS(i_d) over the run <= :data:`ID_ZERO_FRACTION` × peak |i_q|."""
    rows = {n: _get(tracking, n) for n in names}
    if any(r is None for r in rows.values()):
        return _missing("tracking runs of " + ", ".join(names))
    parts, bad = [], []
    for n, r in rows.items():
        frac = r["rms_i_d_A"] / r["peak_i_q_A"] if r["peak_i_q_A"] else _NAN
        parts.append(f"{n} RMS i_d {r['rms_i_d_A']:.4f} A ({100 * frac:.2f} % of peak i_q "
                     f"{r['peak_i_q_A']:.2f} A)")
        if not (frac <= ID_ZERO_FRACTION):
            bad.append(n)
    measured = "; ".join(parts)
    if bad:
        return Verdict(FAILS, measured, f"{', '.join(bad)}: i_d RMS above "
                       f"{100 * ID_ZERO_FRACTION:g} % of the i_q peak",
                       tuple({"controller": n, **rows[n]} for n in bad), "tracking")
    return Verdict(HOLDS, measured, f"i_d RMS below {100 * ID_ZERO_FRACTION:g} % of the i_q "
                   "peak for both")


def _inf(x: float) -> float:
    return math.inf if not _finite(x) else float(x)


def check_pi1_faster(tracking: Mapping[str, Mapping]) -> Verdict:
    """Holds if rise(PI-1) <= :data:`MUCH_FASTER_RATIO` × rise(PI-2) and PI-1 settles
    (±band) sooner than PI-2 (not settled = never)."""
    a, b = _get(tracking, "PI-1"), _get(tracking, "PI-2")
    if a is None or b is None:
        return _missing("tracking runs of PI-1 and PI-2")
    ra, rb = _inf(a["rise_time_s"]), _inf(b["rise_time_s"])
    sa, sb = _inf(a["settling_time_s"]), _inf(b["settling_time_s"])
    measured = (f"rise PI-1 {_fmt(1e3 * ra, '.1f')} ms vs PI-2 {_fmt(1e3 * rb, '.1f')} ms; "
                f"settling {_fmt(1e3 * sa, '.0f')} vs {_fmt(1e3 * sb, '.0f')} ms")
    ratio = ra / rb if rb and math.isfinite(rb) else _NAN
    if ratio <= MUCH_FASTER_RATIO and sa < sb:
        return Verdict(HOLDS, measured, f"PI-1 rises in {ratio:.2f}× PI-2's time and settles "
                       "sooner", values={"rise_ratio": ratio})
    return Verdict(FAILS, measured, f"rise-time ratio {_fmt(ratio)} (needs <= "
                   f"{MUCH_FASTER_RATIO:.2f}) or PI-1 does not settle sooner",
                   ({"controller": "PI-1", **a}, {"controller": "PI-2", **b}), "tracking")


def check_pi1_peaks(tracking: Mapping[str, Mapping]) -> Verdict:
    """Holds if at every load step PI-1's peak |i_q| and peak |v| exceed PI-2's."""
    a, b = _get(tracking, "PI-1"), _get(tracking, "PI-2")
    if a is None or b is None:
        return _missing("tracking runs of PI-1 and PI-2")
    ia, ib = _events(a, "peak_i_q", "A"), _events(b, "peak_i_q", "A")
    va, vb = _events(a, "peak_v", "V"), _events(b, "peak_v", "V")
    if not ia or len(ia) != len(ib):
        return _missing("load-step windows")
    measured = "; ".join(f"step {i + 1}: i_q {ia[i]:.2f} vs {ib[i]:.2f} A, |v| {va[i]:.1f} vs "
                         f"{vb[i]:.1f} V" for i in range(len(ia)))
    bad = [i + 1 for i in range(len(ia)) if not (ia[i] > ib[i] and va[i] > vb[i])]
    if bad:
        return Verdict(FAILS, measured, f"PI-1's peaks not above PI-2's at step(s) {bad}",
                       ({"controller": "PI-1", **a}, {"controller": "PI-2", **b}), "tracking")
    return Verdict(HOLDS, measured, "PI-1 draws more current and voltage than PI-2 at every "
                   "load step")


def check_pi1_oscillations(tracking: Mapping[str, Mapping]) -> Verdict:
    """Holds if at every load step PI-1's rebound past the reference (after the dip,
    :func:`load_step_rebounds`) exceeds PI-2's."""
    a, b = _get(tracking, "PI-1"), _get(tracking, "PI-2")
    if a is None or b is None:
        return _missing("tracking runs of PI-1 and PI-2")
    ra, rb = _events(a, "rebound", "rad_s"), _events(b, "rebound", "rad_s")
    da, db_ = _events(a, "dip", "rad_s"), _events(b, "dip", "rad_s")
    if not ra or len(ra) != len(rb):
        return _missing("load-step rebounds")
    measured = "; ".join(f"step {i + 1}: rebound {ra[i]:.3f} vs {rb[i]:.3f} rad/s (dip "
                         f"{da[i]:.2f} vs {db_[i]:.2f})" for i in range(len(ra)))
    bad = [i + 1 for i in range(len(ra)) if not ra[i] > rb[i]]
    if bad:
        return Verdict(FAILS, measured, f"PI-1 does not swing past the reference more than "
                       f"PI-2 at step(s) {bad}",
                       ({"controller": "PI-1", **a}, {"controller": "PI-2", **b}), "tracking")
    extra = ("; PI-2's dip is the larger one" if all(d2 > d1 for d1, d2 in zip(da, db_,
                                                                                strict=True))
             else "")
    return Verdict(HOLDS, measured, "PI-1 swings past the reference after each step, PI-2 "
                   "less or not at all" + extra)


def check_pi2_slow(tracking: Mapping[str, Mapping]) -> Verdict:
    """Holds if after every load step PI-2 does not recover (±band) before the next event,
    or takes at least :data:`SLOW_RECOVERY_RATIO` × PI-1's recovery time."""
    a, b = _get(tracking, "PI-1"), _get(tracking, "PI-2")
    if a is None or b is None:
        return _missing("tracking runs of PI-1 and PI-2")
    ra, rb = _events(a, "recovery", "s"), _events(b, "recovery", "s")
    if not rb or len(ra) != len(rb):
        return _missing("load-step recoveries")

    def ms(x: float) -> str:
        return "not recovered" if not _finite(x) else f"{1e3 * x:.0f} ms"
    measured = "; ".join(f"step {i + 1}: PI-2 {ms(rb[i])} vs PI-1 {ms(ra[i])}"
                         for i in range(len(rb)))
    bad = [i + 1 for i in range(len(rb)) if _finite(rb[i])
           and not rb[i] >= SLOW_RECOVERY_RATIO * _inf(ra[i])]
    if bad:
        return Verdict(FAILS, measured, f"PI-2 recovers within {SLOW_RECOVERY_RATIO:g}× PI-1's "
                       f"time at step(s) {bad}", ({"controller": "PI-2", **b},), "tracking")
    return Verdict(HOLDS, measured, "PI-2 does not re-enter the ±1 % band before the next "
                   f"event, or takes >= {SLOW_RECOVERY_RATIO:g}× PI-1's time")


def check_mpc_similar(tracking: Mapping[str, Mapping], mpc: str = "MPC-1") -> Verdict:
    """Holds if the MPC's rise time is within :data:`SIMILAR_RISE_REL` of PI-1's."""
    a, m = _get(tracking, "PI-1"), _get(tracking, mpc)
    if a is None or m is None:
        return _missing(f"tracking runs of PI-1 and {mpc}")
    rel = m["rise_time_s"] / a["rise_time_s"] - 1.0
    measured = (f"rise {mpc} {1e3 * m['rise_time_s']:.1f} ms vs PI-1 "
                f"{1e3 * a['rise_time_s']:.1f} ms; overshoot {m['overshoot_pct']:.1f} vs "
                f"{a['overshoot_pct']:.1f} %; settling {_fmt(1e3 * m['settling_time_s'], '.0f')}"
                f" vs {_fmt(1e3 * a['settling_time_s'], '.0f')} ms")
    if abs(rel) <= SIMILAR_RISE_REL:
        return Verdict(HOLDS, measured, f"rise times differ by {100 * rel:+.0f} % (the MPC "
                       "without PI-1's overshoot)", values={"rise_rel": rel})
    return Verdict(FAILS, measured, f"rise times differ by {100 * rel:+.0f} % (more than "
                   f"{100 * SIMILAR_RISE_REL:g} %)",
                   ({"controller": "PI-1", **a}, {"controller": mpc, **m}), "tracking")


def check_mpc_smaller_oscillations(tracking: Mapping[str, Mapping], mpc: str = "MPC-1"
                                   ) -> Verdict:
    """Holds if at every load step the MPC's speed dip is smaller than PI-1's and its
    rebound past the reference no larger."""
    a, m = _get(tracking, "PI-1"), _get(tracking, mpc)
    if a is None or m is None:
        return _missing(f"tracking runs of PI-1 and {mpc}")
    da, dm = _events(a, "dip", "rad_s"), _events(m, "dip", "rad_s")
    ra, rm = _events(a, "rebound", "rad_s"), _events(m, "rebound", "rad_s")
    if not dm or len(da) != len(dm) or len(ra) != len(rm):
        return _missing("load-step dips")
    measured = "; ".join(f"step {i + 1}: dip {dm[i]:.3f} vs {da[i]:.3f} rad/s, rebound "
                         f"{rm[i]:.3f} vs {ra[i]:.3f}" for i in range(len(dm)))
    bad = [i + 1 for i in range(len(dm)) if not (dm[i] < da[i] and rm[i] <= ra[i])]
    if bad:
        return Verdict(FAILS, measured, f"{mpc} does not deviate less than PI-1 at step(s) "
                       f"{bad}", ({"controller": "PI-1", **a}, {"controller": mpc, **m}),
                       "tracking")
    ratio = max(dm[i] / da[i] for i in range(len(dm)))
    return Verdict(HOLDS, measured, f"{mpc}'s dips are at most {ratio:.2f}× PI-1's",
                   values={"max_dip_ratio": ratio})


def check_mpc_lower_peaks(tracking: Mapping[str, Mapping], mpc: str = "MPC-1") -> Verdict:
    """Holds if at every load step the MPC's peak |i_q| and peak |v| are below PI-1's."""
    a, m = _get(tracking, "PI-1"), _get(tracking, mpc)
    if a is None or m is None:
        return _missing(f"tracking runs of PI-1 and {mpc}")
    ia, im = _events(a, "peak_i_q", "A"), _events(m, "peak_i_q", "A")
    va, vm = _events(a, "peak_v", "V"), _events(m, "peak_v", "V")
    if not im or len(ia) != len(im):
        return _missing("load-step windows")
    measured = "; ".join(f"step {i + 1}: i_q {im[i]:.2f} vs {ia[i]:.2f} A, |v| {vm[i]:.1f} vs "
                         f"{va[i]:.1f} V" for i in range(len(im)))
    bad_i = [i + 1 for i in range(len(im)) if not im[i] < ia[i]]
    bad_v = [i + 1 for i in range(len(im)) if not vm[i] < va[i]]
    if bad_i or bad_v:
        what = []
        if bad_v:
            what.append(f"voltage peak higher at step(s) {bad_v}")
        if bad_i:
            what.append(f"current peak not lower at step(s) {bad_i}")
        return Verdict(FAILS, measured, f"{mpc}: " + "; ".join(what),
                       ({"controller": "PI-1", **a}, {"controller": mpc, **m}), "tracking")
    return Verdict(HOLDS, measured, f"{mpc}'s current and voltage peaks below PI-1's at every "
                   "load step")


# ---------------------------------------------------------------- checks: stiffness
def check_mpc_10hz(stiffness_traces: Sequence[Mapping], mpc: str = "MPC-1") -> Verdict:
    """Holds if at 10 Hz stiffness_db(MPC) − stiffness_db(PI-1) >= :data:`MORE_ATTENUATION_DB`
    (a smaller speed oscillation for the same 5 N m)."""
    pts = common(stiffness_traces, ("PI-1", mpc), "stiffness_db")
    if not pts:
        return _missing(f"10 Hz stiffness traces of PI-1 and {mpc}")
    f, v = next(iter(pts.items()))
    d = v[mpc] - v["PI-1"]
    measured = f"{f:g} Hz: {mpc} {v[mpc]:.1f} dB, PI-1 {v['PI-1']:.1f} dB"
    if d >= MORE_ATTENUATION_DB:
        return Verdict(HOLDS, measured, f"{mpc} {d:.1f} dB stiffer: its speed oscillation is "
                       f"{10 ** (d / 20):.1f}× smaller", values={"difference_db": d})
    return Verdict(FAILS, measured, f"{mpc} only {d:+.1f} dB against PI-1",
                   _rows_at(stiffness_traces, ("PI-1", mpc), [f], ("stiffness_db",)),
                   "stiffness_traces")


def check_low_frequency_stiffness(stiffness: Sequence[Mapping], mpc: str = "MPC-1",
                                  band: tuple[float, float] = LOW_BAND_HZ) -> Verdict:
    """Holds if stiffness_db(MPC) > stiffness_db(PI-1) > stiffness_db(PI-2) at every measured
    frequency in ``band`` (default :data:`LOW_BAND_HZ`)."""
    names = (mpc, "PI-1", "PI-2")
    pts = common(stiffness, names, "stiffness_db", band)
    if not pts:
        return _missing(f"stiffness of {', '.join(names)} in {band[0]:g}-{band[1]:g} Hz")
    fs = list(pts)
    measured = (f"{band[0]:g}-{band[1]:g} Hz ({_band_text(fs)}): " + ", ".join(
        f"{n} {_range([pts[f][n] for f in fs])}" for n in names))
    bad = [f for f in fs if not pts[f][mpc] > pts[f]["PI-1"] > pts[f]["PI-2"]]
    # Where does the order first break above the band (information for the reason)?
    above = common(stiffness, names, "stiffness_db", (band[1], math.inf))
    breaks = next((f for f, v in above.items() if not v[mpc] > v["PI-1"] > v["PI-2"]), None)
    tail = f"; above the band the order holds up to {breaks:.3g} Hz (exclusive)" if breaks \
        else ""
    if bad:
        return Verdict(FAILS, measured, f"order MPC > PI-1 > PI-2 broken at "
                       f"{', '.join(f'{f:.3g}' for f in bad)} Hz",
                       _rows_at(stiffness, names, bad, ("stiffness_db",)), "stiffness")
    return Verdict(HOLDS, measured, f"MPC > PI-1 > PI-2 at every measured frequency in the "
                   f"band{tail}", values={"order_breaks_hz": breaks})


def check_mid_frequency_stiffness(stiffness: Sequence[Mapping], mpc: str = "MPC-1",
                                  band: tuple[float, float] = MID_BAND_HZ) -> Verdict:
    """Holds if at every measured frequency in ``band`` both PIs are stiffer than the MPC
    and by at most :data:`SLIGHTLY_DB` ("slightly greater")."""
    names = ("PI-1", "PI-2", mpc)
    pts = common(stiffness, names, "stiffness_db", band)
    if not pts:
        return _missing(f"stiffness in {band[0]:g}-{band[1]:g} Hz")
    fs = list(pts)
    diffs = {f: (min(v["PI-1"], v["PI-2"]) - v[mpc], max(v["PI-1"], v["PI-2"]) - v[mpc])
             for f, v in pts.items()}
    measured = (f"{band[0]:g}-{band[1]:g} Hz ({_band_text(fs)}): PI − MPC from "
                f"{min(d[0] for d in diffs.values()):+.1f} to "
                f"{max(d[1] for d in diffs.values()):+.1f} dB")
    not_stiffer = [f for f in fs if not diffs[f][0] > 0.0]
    too_much = [f for f in fs if diffs[f][1] > SLIGHTLY_DB]
    if not_stiffer or too_much:
        parts = []
        if not_stiffer:
            where = (f"{min(not_stiffer):.3g} Hz" if len(not_stiffer) == 1 else
                     f"{min(not_stiffer):.3g}-{max(not_stiffer):.3g} Hz")
            parts.append(f"{mpc} as stiff or stiffer at {where} ({len(not_stiffer)} of "
                         f"{len(fs)} frequencies, by up to "
                         f"{max(-diffs[f][0] for f in not_stiffer):.1f} dB)")
        if too_much:
            parts.append(f"PIs more than {SLIGHTLY_DB:g} dB stiffer at "
                         f"{', '.join(f'{f:.3g}' for f in too_much)} Hz")
        bad = sorted(set(not_stiffer) | set(too_much))
        return Verdict(FAILS, measured, "; ".join(parts),
                       _rows_at(stiffness, names, bad, ("stiffness_db", "predicted_stiffness_db",
                                                        "flag")), "stiffness")
    return Verdict(HOLDS, measured, f"both PIs stiffer than {mpc} by 0-{SLIGHTLY_DB:g} dB "
                   "throughout the band")


def check_high_frequency_inertia(stiffness: Sequence[Mapping], J: float, B_m: float,
                                 names: Sequence[str] = ("PI-1", "PI-2", "MPC-1")) -> Verdict:
    """Holds if at the highest measured frequency (>= :data:`HIGH_FREQ_MIN_HZ`) every
    controller's stiffness is within :data:`INERTIA_TOL_DB` of |jωJ + B_m|."""
    pts = common(stiffness, names, "stiffness_db")
    if not pts or max(pts) < HIGH_FREQ_MIN_HZ:
        return _missing(f"stiffness of every controller at >= {HIGH_FREQ_MIN_HZ:g} Hz")
    f = max(pts)
    ref = inertia_db(f, J, B_m)
    dev = {n: pts[f][n] - ref for n in names}
    measured = (f"{f:.3g} Hz: |jωJ+B_m| {ref:.1f} dB; " +
                ", ".join(f"{n} {pts[f][n]:.1f} dB ({dev[n]:+.1f})" for n in names))
    bad = [n for n in names if abs(dev[n]) > INERTIA_TOL_DB]
    if bad:
        worst = max(abs(dev[n]) for n in bad)
        return Verdict(FAILS, measured, f"{', '.join(bad)} still {worst:.1f} dB off the "
                       f"inertia line at {f:.3g} Hz (the controller still acts)",
                       _rows_at(stiffness, names, [f], ("stiffness_db",
                                                        "predicted_stiffness_db")),
                       "stiffness", values={"deviation_db": dev})
    return Verdict(HOLDS, measured, f"all within {INERTIA_TOL_DB:g} dB of the bare inertia",
                   values={"deviation_db": dev})


# ---------------------------------------------------------------- checks: Bode
def check_id_zero_15hz(bode_traces: Sequence[Mapping], names: Sequence[str] = ("MPC-1", "PI-1")
                       ) -> Verdict:
    """Holds if in every named 15 Hz trace RMS(i_d) <= :data:`ID_ZERO_TRACE_FRACTION` ×
    RMS(i_q) over the estimation window."""
    rows = {r["controller"]: r for r in bode_traces if r["controller"] in names}
    if any(n not in rows for n in names):
        return _missing("15 Hz Bode traces of " + ", ".join(names))
    frac = {n: rows[n]["rms_i_d_A"] / rows[n]["rms_i_q_A"] for n in names}
    measured = "; ".join(f"{n}: RMS i_d {rows[n]['rms_i_d_A']:.3f} A, max "
                         f"{rows[n]['max_abs_i_d_A']:.3f} A ({100 * frac[n]:.1f} % of RMS i_q)"
                         for n in names)
    bad = [n for n in names if not frac[n] <= ID_ZERO_TRACE_FRACTION]
    if bad:
        return Verdict(FAILS, measured, f"{', '.join(bad)}: i_d above "
                       f"{100 * ID_ZERO_TRACE_FRACTION:g} % of i_q",
                       tuple(dict(rows[n]) for n in bad), "bode_traces")
    return Verdict(HOLDS, measured, f"i_d below {100 * ID_ZERO_TRACE_FRACTION:g} % of i_q in "
                   "both")


def check_unit_gain_15hz(bode_traces: Sequence[Mapping], mpc: str = "MPC-1") -> Verdict:
    """Holds if at the trace frequency |gain_db(MPC)| <= :data:`UNITY_TOL_DB` and
    gain_db(PI-1) > :data:`AMPLIFIED_DB`."""
    pts = common(bode_traces, (mpc, "PI-1"), "gain_db")
    if not pts:
        return _missing(f"15 Hz Bode traces of {mpc} and PI-1")
    f, v = next(iter(pts.items()))
    measured = f"{f:g} Hz: {mpc} {v[mpc]:+.2f} dB, PI-1 {v['PI-1']:+.2f} dB"
    unit = abs(v[mpc]) <= UNITY_TOL_DB
    amp = v["PI-1"] > AMPLIFIED_DB
    if unit and amp:
        return Verdict(HOLDS, measured, f"{mpc} within ±{UNITY_TOL_DB:g} dB, PI-1 amplifies")
    parts = []
    if not unit:
        parts.append(f"{mpc} not within ±{UNITY_TOL_DB:g} dB")
    if not amp:
        parts.append(f"PI-1 {'attenuates' if v['PI-1'] < 0 else 'barely amplifies'} "
                     f"({v['PI-1']:+.2f} dB): its resonance is lower than the paper's and "
                     "below 15 Hz (see C18)")
    return Verdict(FAILS, measured, "; ".join(parts),
                   _rows_at(bode_traces, (mpc, "PI-1"), [f], ("gain_db", "phase_deg")),
                   "bode_traces")


def check_bandwidth(bode: Sequence[Mapping], mpcs: Sequence[str] = ("MPC-1", "MPC-2"),
                    pis: Sequence[str] = ("PI-1", "PI-2")) -> Verdict:
    """Holds if min over the MPCs of the −3 dB bandwidth (:func:`bandwidth_hz`) exceeds the
    max over the PIs; "not comparable" if the bounds cannot decide."""
    bws = {n: bandwidth_hz(*curve(bode, n, "gain_db")) for n in (*mpcs, *pis)}
    if any(not k for _, k in bws.values()):
        return _missing("Bode gain of " + ", ".join(n for n, (_, k) in bws.items() if not k))
    measured = ", ".join(f"{n} {_bw_text(bws[n])}" for n in (*mpcs, *pis))
    lo_mpc = min(v for v, _ in (bws[n] for n in mpcs))
    hi_pi = max(v for v, _ in (bws[n] for n in pis))
    mpc_lower_known = all(k in ("=", ">") for _, k in (bws[n] for n in mpcs))
    pi_upper_known = all(k in ("=", "<") for _, k in (bws[n] for n in pis))
    values = {n: {"bandwidth_hz": v, "bound": k} for n, (v, k) in bws.items()}
    if mpc_lower_known and pi_upper_known and lo_mpc > hi_pi:
        return Verdict(HOLDS, measured, f"the narrowest MPC ({lo_mpc:.3g} Hz) is "
                       f"{lo_mpc / hi_pi:.1f}× the widest PI ({hi_pi:.3g} Hz)", values=values)
    mpc_upper_known = all(k in ("=", "<") for _, k in (bws[n] for n in mpcs))
    pi_lower_known = all(k in ("=", ">") for _, k in (bws[n] for n in pis))
    if mpc_upper_known and pi_lower_known and lo_mpc <= hi_pi:
        near = tuple({k: r.get(k) for k in ("controller", "frequency_hz", "gain_db")}
                     for r in bode if r["controller"] in (*mpcs, *pis)
                     and _finite(r.get("gain_db")) and -6.0 <= r["gain_db"] <= 0.0)
        return Verdict(FAILS, measured, "an MPC's bandwidth does not exceed a PI's", near,
                       "bode", values=values)
    return Verdict(NOT_COMPARABLE, measured, "the measured range does not bound the "
                   "bandwidths tightly enough to compare", values=values)


def check_pi1_starts_higher(bode: Sequence[Mapping]) -> Verdict:
    """Holds if at the lowest measured frequency gain_db(PI-1) > gain_db(PI-2)."""
    pts = common(bode, ("PI-1", "PI-2"), "gain_db")
    if not pts:
        return _missing("Bode gain of PI-1 and PI-2")
    f = min(pts)
    v = pts[f]
    measured = f"{f:.3g} Hz: PI-1 {v['PI-1']:+.2f} dB, PI-2 {v['PI-2']:+.2f} dB"
    if v["PI-1"] > v["PI-2"]:
        return Verdict(HOLDS, measured, f"PI-1 {v['PI-1'] - v['PI-2']:.2f} dB above PI-2")
    return Verdict(FAILS, measured, "PI-1 not above PI-2 at the lowest frequency",
                   _rows_at(bode, ("PI-1", "PI-2"), [f], ("gain_db",)), "bode")


def check_pi1_peak(bode: Sequence[Mapping], peak: Mapping | None = None,
                   bode_amplitude: Sequence[Mapping] | None = None) -> Verdict:
    """Holds if |max measured gain_db(PI-1) − 7.88| <= :data:`PEAK_TOL_DB`.

    The verdict rests on the measurement alone; ``peak`` (:func:`peak_analysis` plus
    ``linear_peak_db``/``linear_peak_hz``, the sampled-data linear prediction on a dense
    grid) and ``bode_amplitude`` (PI-1 rows at a larger amplitude) only explain it.
    """
    f, g = curve(bode, "PI-1", "gain_db")
    if f.size == 0:
        return _missing("Bode gain of PI-1")
    i = int(np.argmax(g))
    measured = f"measured peak {g[i]:.2f} dB at {f[i]:.3g} Hz"
    values: dict[str, Any] = {"measured_peak_db": float(g[i]), "measured_peak_hz": float(f[i])}
    notes = []
    if peak:
        values.update(peak)
        if _finite(peak.get("linear_peak_db")):
            notes.append(f"linear prediction {peak['linear_peak_db']:.2f} dB")
        notes.append(f"continuous time, ideal current loop {peak['ct_peak_db']:.2f} dB")
        if _finite(peak.get("zero_factor_for_target")):
            notes.append(f"{PAPER_PEAK_DB:g} dB needs ω_z ≈ {peak['zero_factor_for_target']:.0f}"
                         f" B_m/J (peak at {peak.get('zero_factor_peak_hz', _NAN):.1f} Hz)")
        if _finite(peak.get("delay_for_target_s")):
            notes.append(f"or {1e3 * peak['delay_for_target_s']:.1f} ms extra loop delay "
                         f"(peak at {peak.get('delay_peak_hz', _NAN):.1f} Hz)")
    if bode_amplitude:
        lims = sorted({r["limiters"] for r in bode_amplitude if r.get("limiters")})
        amps = sorted({r.get("amplitude_rad_s") for r in bode_amplitude
                       if r.get("amplitude_rad_s") is not None})
        amp_txt = "/".join(f"{a:g}" for a in amps) or "larger"
        lim_main = sorted({r["limiters"] for r in bode if r["controller"] == "PI-1"
                           and r.get("limiters")})
        if not lims and not lim_main:
            notes.append(f"no limiter acts at 1 or {amp_txt} rad/s")
        else:
            notes.append(f"limiter active: {', '.join(lim_main + lims)}")
        values["limiters_at_amplitude"] = lims
    if abs(g[i] - PAPER_PEAK_DB) <= PEAK_TOL_DB:
        return Verdict(HOLDS, measured, f"within {PEAK_TOL_DB:g} dB of {PAPER_PEAK_DB:g} dB",
                       values=values)
    reason = f"{g[i] - PAPER_PEAK_DB:+.2f} dB from the paper's {PAPER_PEAK_DB:g} dB"
    if notes:
        reason += " (" + "; ".join(notes) + ")"
    near = [float(x) for x in f[max(i - 2, 0):i + 3]]
    return Verdict(FAILS, measured, reason,
                   _rows_at(bode, ("PI-1",), near, ("gain_db", "predicted_gain_db",
                                                    "limiters")), "bode", values=values)


def check_pi_alike_above_30(bode: Sequence[Mapping]) -> Verdict:
    """Holds if |gain_db(PI-1) − gain_db(PI-2)| <= :data:`ALIKE_DB` at every measured frequency
    above :data:`ALIKE_HZ` (the sentence is about the gain curves, Fig. 11; the largest phase
    difference there is reported too)."""
    pts = common(bode, ("PI-1", "PI-2"), "gain_db", (ALIKE_HZ, math.inf))
    pts = {f: v for f, v in pts.items() if f > ALIKE_HZ}
    if not pts:
        return _missing(f"Bode gain of PI-1 and PI-2 above {ALIKE_HZ:g} Hz")
    d = {f: v["PI-1"] - v["PI-2"] for f, v in pts.items()}
    ph = common(bode, ("PI-1", "PI-2"), "phase_deg", (ALIKE_HZ, math.inf))
    dph = [abs((v["PI-1"] - v["PI-2"] + 180.0) % 360.0 - 180.0) for f, v in ph.items()
           if f > ALIKE_HZ]
    measured = (f"> {ALIKE_HZ:g} Hz ({_band_text(list(pts))}): gain difference up to "
                f"{max(abs(x) for x in d.values()):.2f} dB, phase up to "
                f"{max(dph) if dph else _NAN:.1f}°")
    bad = [f for f, x in d.items() if abs(x) > ALIKE_DB]
    if bad:
        return Verdict(FAILS, measured, f"gains differ by more than {ALIKE_DB:g} dB at "
                       f"{', '.join(f'{f:.3g}' for f in bad)} Hz",
                       _rows_at(bode, ("PI-1", "PI-2"), bad, ("gain_db", "phase_deg")), "bode")
    return Verdict(HOLDS, measured, f"gains within {ALIKE_DB:g} dB everywhere above "
                   f"{ALIKE_HZ:g} Hz")


def check_mpc2_less_lag(bode: Sequence[Mapping]) -> Verdict:
    """Holds if at every measured frequency up to :data:`LAG_UP_TO_HZ` MPC-1 lags and MPC-2
    lags at most :data:`LAG_RATIO` of MPC-1's lag (lag = −unwrapped phase; a lead counts as
    negative lag)."""
    f1, p1 = curve(bode, "MPC-1", "phase_deg")
    f2, p2 = curve(bode, "MPC-2", "phase_deg")
    if f1.size == 0 or f2.size == 0:
        return _missing("Bode phase of MPC-1 and MPC-2")
    if unwrap_ambiguous(p1[f1 <= LAG_UP_TO_HZ]) or unwrap_ambiguous(p2[f2 <= LAG_UP_TO_HZ]):
        return Verdict(NOT_COMPARABLE, "-", "frequency grid too coarse to unwrap the phase")
    lag1 = dict(zip(map(_fkey, f1), -unwrap_deg(p1), strict=True))
    lag2 = dict(zip(map(_fkey, f2), -unwrap_deg(p2), strict=True))
    fs = sorted(f for f in lag1 if f in lag2 and f <= LAG_UP_TO_HZ)
    if not fs:
        return _missing(f"MPC phases up to {LAG_UP_TO_HZ:g} Hz")
    measured = (f"up to {LAG_UP_TO_HZ:g} Hz ({_band_text(fs)}): MPC-1 lags "
                f"{_range([lag1[f] for f in fs], '°')}, MPC-2 {_range([lag2[f] for f in fs], '°')}"
                " (negative: a lead)")
    bad = [f for f in fs if not (lag1[f] > 0.0 and lag2[f] <= LAG_RATIO * lag1[f])]
    if bad:
        return Verdict(FAILS, measured, f"MPC-2's lag not below {LAG_RATIO:g}× MPC-1's at "
                       f"{', '.join(f'{f:.3g}' for f in bad)} Hz",
                       _rows_at(bode, ("MPC-1", "MPC-2"), bad, ("phase_deg",)), "bode")
    return Verdict(HOLDS, measured, f"MPC-2 lags at most {LAG_RATIO:g}× MPC-1 (it leads from "
                   "some frequency on)")


def check_pi_phase_path(bode: Sequence[Mapping], names: Sequence[str] = ("PI-1", "PI-2")
                        ) -> Verdict:
    """Holds if for every PI the phase at the lowest measured frequency is within
    ±:data:`START_PHASE_DEG` of 0, the unwrapped phase never rises by more than
    :data:`PHASE_RISE_TOL_DEG` between neighbours, and at the highest measured frequency
    (>= :data:`HIGH_FREQ_MIN_HZ`) it is at most :data:`END_PHASE_DEG`."""
    parts, bad, values = [], [], {}
    for n in names:
        f, p = curve(bode, n, "phase_deg")
        if f.size < 2 or f[-1] < HIGH_FREQ_MIN_HZ:
            return _missing(f"Bode phase of {n} up to >= {HIGH_FREQ_MIN_HZ:g} Hz")
        if unwrap_ambiguous(p):
            return Verdict(NOT_COMPARABLE, "-", f"frequency grid too coarse to unwrap {n}'s "
                           "phase")
        u = unwrap_deg(p)
        rise = float(np.max(np.diff(u)))
        parts.append(f"{n} {u[0]:+.1f}° at {f[0]:.3g} Hz → {u[-1]:+.1f}° at {f[-1]:.3g} Hz")
        values[n] = {"start_deg": float(u[0]), "end_deg": float(u[-1]), "max_rise_deg": rise}
        if not (abs(u[0]) <= START_PHASE_DEG and rise <= PHASE_RISE_TOL_DEG
                and u[-1] <= END_PHASE_DEG):
            bad.append(n)
    measured = "; ".join(parts)
    if bad:
        return Verdict(FAILS, measured, f"{', '.join(bad)}: does not start near 0° or does not "
                       "fall towards −180°", values=values, evidence_table="bode",
                       evidence_rows=tuple(r for r in bode if r["controller"] in bad))
    return Verdict(HOLDS, measured, "both start within "
                   f"±{START_PHASE_DEG:g}° of 0 and fall monotonically past {END_PHASE_DEG:g}°",
                   values=values)


def check_mpc2_phase_rises(bode: Sequence[Mapping]) -> Verdict:
    """Holds if MPC-2's unwrapped phase increases between every pair of neighbouring measured
    frequencies from :data:`SLOPE_FROM_HZ` on (at least two of them)."""
    f, p = curve(bode, "MPC-2", "phase_deg")
    if f.size == 0:
        return _missing("Bode phase of MPC-2")
    u = unwrap_deg(p)
    sel = f >= SLOPE_FROM_HZ
    if sel.sum() < 2:
        return _missing(f"two MPC-2 phases at >= {SLOPE_FROM_HZ:g} Hz")
    if unwrap_ambiguous(p):
        return Verdict(NOT_COMPARABLE, "-", "frequency grid too coarse to unwrap MPC-2's "
                       "phase (a neighbouring step exceeds "
                       f"{UNWRAP_MAX_STEP_DEG:g}°)")
    fs, us = f[sel], u[sel]
    steps = np.diff(us)
    # Where does the rise start (first frequency from which it only increases)?
    start = f[0]
    for k in range(f.size - 1, 0, -1):
        if u[k] <= u[k - 1]:
            start = f[k]
            break
    measured = (f"MPC-2 phase {us[0]:+.1f}° at {fs[0]:.3g} Hz → {us[-1]:+.1f}° at "
                f"{fs[-1]:.3g} Hz (unwrapped)")
    if np.all(steps > 0.0):
        return Verdict(HOLDS, measured, f"rising at every step above {SLOPE_FROM_HZ:g} Hz "
                       f"(rising without a break from {start:.3g} Hz)",
                       values={"rising_from_hz": float(start)})
    bad = [float(fs[k + 1]) for k in range(steps.size) if steps[k] <= 0.0]
    return Verdict(FAILS, measured, f"phase falls at {', '.join(f'{x:.3g}' for x in bad)} Hz",
                   _rows_at(bode, ("MPC-2",), bad, ("phase_deg",)), "bode")


def check_mpc2_attenuation(bode: Sequence[Mapping]) -> Verdict:
    """Holds if MPC-2's gain at the highest measured frequency (>= :data:`HIGH_FREQ_MIN_HZ`)
    is at most :data:`ALMOST_TOTAL_DB`."""
    f, g = curve(bode, "MPC-2", "gain_db")
    if f.size == 0 or f[-1] < HIGH_FREQ_MIN_HZ:
        return _missing(f"Bode gain of MPC-2 at >= {HIGH_FREQ_MIN_HZ:g} Hz")
    measured = f"MPC-2 {g[-1]:.1f} dB at {f[-1]:.3g} Hz ({100 * 10 ** (g[-1] / 20):.1f} %)"
    if g[-1] <= ALMOST_TOTAL_DB:
        return Verdict(HOLDS, measured, f"below {ALMOST_TOTAL_DB:g} dB")
    return Verdict(FAILS, measured, f"above {ALMOST_TOTAL_DB:g} dB",
                   _rows_at(bode, ("MPC-2",), [float(f[-1])], ("gain_db",)), "bode")


def check_high_speed_instability(bode_high_speed: Sequence[Mapping]) -> Verdict:
    """Holds if at any measured frequency of the PI-1 sweep at the higher operating speed a
    point failed (diverged), or a limiter acted and the response departs from the linear
    prediction (flagged). Does not hold if every point is measured, no limiter acts and every
    point agrees with the linear (stable) prediction; otherwise not comparable."""
    rows = [r for r in bode_high_speed if r["controller"] == "PI-1"]
    if not rows:
        return _missing("PI-1 Bode sweep at the higher operating speed")
    fs = sorted(r["frequency_hz"] for r in rows)
    speed = rows[0].get("speed_rad_s")
    where = f" at {speed:g} rad/s" if speed is not None else ""
    failed = [r for r in rows if str(r.get("flag", "")).startswith("failed")]
    sat = [r for r in rows if r.get("limiters") and r.get("flag")]
    gains = [r["gain_db"] for r in sorted(rows, key=lambda r: r["frequency_hz"])]
    lims = ", ".join(sorted({r["limiters"] for r in rows if r.get("limiters")})) or "none"
    measured = f"PI-1{where}, {_band_text(fs)}: gains {_range(gains)}; limiters: {lims}"
    if failed or sat:
        return Verdict(HOLDS, measured, f"{len(failed)} diverged, {len(sat)} saturated and "
                       "nonlinear")
    if all(not r.get("limiters") and not r.get("flag") for r in rows):
        return Verdict(FAILS, measured, "stable and linear: no limiter acts and every point "
                       "matches the linear prediction",
                       tuple({k: r.get(k) for k in ("controller", "frequency_hz", "gain_db",
                                                    "predicted_gain_db", "limiters", "flag")}
                             for r in rows), "bode_high_speed")
    return Verdict(NOT_COMPARABLE, measured, "points differ from the linear prediction "
                   "without a limiter or a divergence")


# ---------------------------------------------------------------- the list
def _q(text: str) -> str:
    return " ".join(text.split())


CLAIMS: tuple[Claim, ...] = (
    Claim("C1", "table2", "III", "Table II",
          "The IMC design gives Table II",
          _q("Two different tunings for the speed PI and the current loop PI tuning are shown "
             "in Table II."),
          f"holds if every K_p, K_i, ω_z and ω_c computed from Table I by the IMC design is "
          f"within {100 * TABLE2_REL_TOL:g} % of the printed value",
          ("table2",), check_table2, ("table2_csv",)),
    Claim("C2", "pi-id-zero", "III", "Figs. 2, 3",
          "Both PIs regulate i_d to zero",
          _q("As it can be observed, in both cases the controllers were able to regulate i_d "
             "current to zero."),
          f"holds if for PI-1 and PI-2 the RMS of i_d over the 3 s run is at most "
          f"{100 * ID_ZERO_FRACTION:g} % of the run's peak |i_q|",
          ("tracking",), check_pi_id_zero, ("fig2", "fig3", "tracking_metrics")),
    Claim("C3", "pi1-faster", "III", "Figs. 2, 3",
          "PI-1 has a much faster speed response than PI-2",
          _q("PI-1 presented a much faster speed response"),
          f"holds if PI-1's 10-90 % rise time is at most {MUCH_FASTER_RATIO:.2f}× PI-2's and "
          "PI-1 settles within ±1 % sooner",
          ("tracking",), check_pi1_faster, ("fig2", "fig3", "tracking_metrics")),
    Claim("C4", "pi1-peaks", "III", "Figs. 2, 3",
          "PI-1 has greater control peaks at the load steps than PI-2",
          _q("but with greater control peaks and oscillations in the application of loads at "
             "1 s (20 Nm) and 2 s (30 Nm)."),
          "holds if in the window of each load step PI-1's peak |i_q| and peak "
          "sqrt(v_d² + v_q²) both exceed PI-2's",
          ("tracking",), check_pi1_peaks, ("fig2", "fig3", "tracking_metrics")),
    Claim("C5", "pi1-oscillations", "III", "Figs. 2, 3",
          "PI-1 oscillates more at the load steps than PI-2",
          _q("but with greater control peaks and oscillations in the application of loads at "
             "1 s (20 Nm) and 2 s (30 Nm)."),
          "holds if after each load step PI-1's speed swings past the reference (max of "
          "ω_m − ω_ref after the dip) by more than PI-2's does",
          ("tracking",), check_pi1_oscillations, ("fig2", "fig3", "tracking_load_steps")),
    Claim("C6", "pi2-slow", "III", "Fig. 3",
          "PI-2 (ω_z = 300 B_m/J) converges slowly after the load steps",
          _q("values smaller than ω_z = 300 B_m/J resulted in slow convergence for motor "
             "speed."),
          f"holds if after each load step PI-2 does not re-enter ±1 % of the reference before "
          f"the next event, or takes at least {SLOW_RECOVERY_RATIO:g}× PI-1's time",
          ("tracking",), check_pi2_slow, ("fig3", "tracking_metrics")),
    Claim("C7", "mpc-similar", "IV", "Figs. 2, 5",
          "MPC tracks the speed step like PI-1",
          _q("Comparing to PI-1, the obtained reference tracking dynamics was similar."),
          f"holds if the MPC's 10-90 % rise time is within ±{100 * SIMILAR_RISE_REL:g} % of "
          "PI-1's",
          ("tracking",), check_mpc_similar, ("fig2", "fig5", "tracking_metrics")),
    Claim("C8", "mpc-smaller-oscillations", "IV", "Figs. 2, 5",
          "MPC has smaller speed oscillations than PI-1 at the load steps",
          _q("The speed oscillations when load torque steps were applied were, however, "
             "smaller for MPC,"),
          "holds if at each load step the MPC's speed dip is smaller than PI-1's and its "
          "rebound past the reference no larger",
          ("tracking",), check_mpc_smaller_oscillations,
          ("fig2", "fig5", "tracking_metrics", "tracking_load_steps")),
    Claim("C9", "mpc-lower-peaks", "IV", "Figs. 2, 5",
          "MPC has lower current and voltage peaks than PI-1 at the load steps",
          _q("with also lower current and voltage peaks."),
          "holds if in the window of each load step the MPC's peak |i_q| and peak "
          "sqrt(v_d² + v_q²) are both below PI-1's",
          ("tracking",), check_mpc_lower_peaks, ("fig2", "fig5", "tracking_metrics")),
    Claim("C10", "mpc-10hz", "V-A", "Figs. 6, 7",
          "At 10 Hz the MPC attenuates the load disturbance more than PI-1",
          _q("MPC rejected the disturbance with more attenuation than PI-I at 10 Hz, due to "
             "its higher speed bandwidth."),
          f"holds if the 10 Hz stiffness of the MPC exceeds PI-1's by at least "
          f"{MORE_ATTENUATION_DB:g} dB",
          ("stiffness_traces",), check_mpc_10hz, ("fig6", "fig7", "stiffness_traces_csv")),
    Claim("C11", "low-frequency-stiffness", "V-A", "Fig. 8",
          "Low frequency: MPC stiffest, PI-1 stiffer than PI-2",
          _q("It is possible to observe that, at low frequencies, in which the controller is "
             "the main responsible for the stiffness, MPC presented the best result, while "
             "PI-1 over-performed PI-2."),
          f"holds if stiffness_db(MPC-1) > stiffness_db(PI-1) > stiffness_db(PI-2) at every "
          f"measured frequency in {LOW_BAND_HZ[0]:g}-{LOW_BAND_HZ[1]:g} Hz",
          ("stiffness",), check_low_frequency_stiffness, ("fig8", "stiffness_csv")),
    Claim("C12", "mid-frequency-stiffness", "V-A", "Fig. 8",
          "30-100 Hz: the PIs slightly stiffer than MPC",
          _q("At medium frequencies (from 30 Hz to 100 Hz), the PI controllers presented a "
             "slightly greater stiffness than MPC"),
          f"holds if at every measured frequency in {MID_BAND_HZ[0]:g}-{MID_BAND_HZ[1]:g} Hz "
          f"both PIs are stiffer than MPC-1, by at most {SLIGHTLY_DB:g} dB",
          ("stiffness",), check_mid_frequency_stiffness, ("fig8", "stiffness_csv")),
    Claim("C13", "high-frequency-inertia", "V-A", "Fig. 8",
          "High frequency: all meet at the inertia |jωJ + B_m|",
          _q("as the frequency increases, all controllers result in the same stiffness. This "
             "occurs because at high frequencies the controllers do not have enough bandwidth "
             "to reject the disturbance, but the motor inertia attenuates the oscillations"),
          f"holds if at the highest measured frequency (>= {HIGH_FREQ_MIN_HZ:g} Hz) every "
          f"controller is within {INERTIA_TOL_DB:g} dB of 20 log10 |j2πf J + B_m|",
          ("stiffness", "motor"), lambda st, m: check_high_frequency_inertia(st, m["J"],
                                                                            m["B_m"]),
          ("fig8", "stiffness_csv")),
    Claim("C14", "id-zero-15hz", "V-B", "Figs. 9, 10",
          "During the 15 Hz reference sweep both regulate i_d to zero",
          _q("It can be observed that i_d was regulated to zero in both approaches."),
          f"holds if in the 15 Hz traces of MPC-1 and PI-1 the RMS of i_d over the estimation "
          f"window is at most {100 * ID_ZERO_TRACE_FRACTION:g} % of the RMS of i_q",
          ("bode_traces",), check_id_zero_15hz, ("fig9", "fig10", "bode_traces_csv")),
    Claim("C15", "unit-gain-15hz", "V-B", "Figs. 9, 10",
          "At 15 Hz MPC-1 has practically unit gain, PI-1 amplifies",
          _q("The obtained speed with MPC-1 presented a practically unitary gain, while with "
             "PI-1 the speed was amplified in relation to the reference."),
          f"holds if at 15 Hz |gain(MPC-1)| <= {UNITY_TOL_DB:g} dB and gain(PI-1) > "
          f"{AMPLIFIED_DB:g} dB (measured on the trace points)",
          ("bode_traces",), check_unit_gain_15hz, ("fig9", "fig10", "bode_traces_csv")),
    Claim("C16", "bandwidth", "V-B", "Fig. 11",
          "MPC bandwidth larger than PI bandwidth",
          _q("Firstly, it can be observed that the MPC controllers presented a larger bandwidth "
             "than the PIs."),
          f"holds if the smaller of the MPCs' bandwidths exceeds the larger of the PIs' "
          f"(bandwidth: first fall of the measured gain through {BANDWIDTH_LEVEL_DB:g} dB, "
          "interpolated in log f)",
          ("bode",), check_bandwidth, ("fig11", "bode_csv")),
    Claim("C17", "pi1-starts-higher", "V-B", "Fig. 11",
          "PI-1 starts with a higher gain than PI-2",
          _q("PI-1 started with a higher gain than PI-2,"),
          "holds if at the lowest measured frequency gain(PI-1) > gain(PI-2)",
          ("bode",), check_pi1_starts_higher, ("fig11", "bode_csv")),
    Claim("C18", "pi1-peak", "V-B", "Fig. 11",
          f"PI-1 closed-loop gain peaks near {PAPER_PEAK_DB:g} dB",
          _q("presenting a maximum value of approximately 7.88 dB."),
          f"holds if the largest measured gain of PI-1 is within ±{PEAK_TOL_DB:g} dB of "
          f"{PAPER_PEAK_DB:g} dB",
          ("bode",), check_pi1_peak,
          ("fig11", "bode_csv", "peak_figure", "peak_json")),
    Claim("C19", "pi-alike-above-30", "V-B", "Fig. 11",
          "Above 30 Hz PI-1 and PI-2 are alike",
          _q("For frequencies higher than 30 Hz, PI-1 and PI-2 presented very similar "
             "responses."),
          f"holds if the gains of PI-1 and PI-2 differ by at most {ALIKE_DB:g} dB at every "
          f"measured frequency above {ALIKE_HZ:g} Hz",
          ("bode",), check_pi_alike_above_30, ("fig11", "bode_csv")),
    Claim("C20", "mpc2-less-lag", "V-B", "Fig. 12",
          "MPC-2 (preview) has much less phase lag than MPC-1",
          _q("Observing the phase plot, it is possible to conclude that the reference "
             "anticipation resulted in a significantly phase delay reduction for MPC-2, when "
             "compared to MPC-1."),
          f"holds if at every measured frequency up to {LAG_UP_TO_HZ:g} Hz MPC-2's phase lag is"
          f" at most {LAG_RATIO:g}× MPC-1's",
          ("bode",), check_mpc2_less_lag, ("fig12", "bode_csv")),
    Claim("C21", "pi-phase-path", "V-B", "Fig. 12",
          "PI phases start near 0° and fall towards −180°",
          _q("PI-1 and PI-2 presented similar characteristics, starting at nearly 0, moving "
             "towards -180°."),
          f"holds if for both PIs |phase| <= {START_PHASE_DEG:g}° at the lowest frequency, the "
          f"unwrapped phase never rises by more than {PHASE_RISE_TOL_DEG:g}° between measured "
          f"neighbours, and it is <= {END_PHASE_DEG:g}° at the highest (>= "
          f"{HIGH_FREQ_MIN_HZ:g} Hz)",
          ("bode",), check_pi_phase_path, ("fig12", "bode_csv")),
    Claim("C22", "mpc2-phase-rises", "V-B", "Fig. 12",
          "MPC-2's phase rises from 50 Hz on",
          _q("It is interesting to notice that MPC-2 had a positive slope in phase starting "
             "from 50 Hz."),
          f"holds if MPC-2's unwrapped phase increases between all neighbouring measured "
          f"frequencies from {SLOPE_FROM_HZ:g} Hz on",
          ("bode",), check_mpc2_phase_rises, ("fig12", "bode_csv")),
    Claim("C23", "mpc2-attenuation", "V-B", "Fig. 11",
          "At high frequency MPC-2's attenuation is almost total",
          _q("However, at higher frequencies, the attenuation of MPC-2 was almost total."),
          f"holds if MPC-2's gain at the highest measured frequency (>= {HIGH_FREQ_MIN_HZ:g} Hz)"
          f" is at most {ALMOST_TOTAL_DB:g} dB",
          ("bode",), check_mpc2_attenuation, ("fig11", "bode_csv")),
    Claim("C24", "high-speed-instability", "V-B", "—",
          "At ω̂ > 5 rad/s PI-1 saturates and goes unstable at 10-25 Hz",
          _q("Using a higher operating point than ω̂_m = 5 rad/s for the AC reference sweep "
             "caused instability problems between 10 Hz and 25 Hz with PI-1 due to control "
             "saturation."),
          "PI-1 swept at 10 rad/s (1 rad/s amplitude, 10-25 Hz): holds if a point diverges, "
          "or a limiter acts and the response departs from the linear prediction; does not "
          "hold if no limiter acts and every point matches the (stable) linear prediction",
          ("bode_high_speed",), check_high_speed_instability,
          ("high_speed_csv", "high_speed_figure")),
)

#: Optional tables a check accepts after its required ones (by claim slug).
OPTIONAL: dict[str, tuple[str, ...]] = {"pi1-peak": ("peak", "bode_amplitude")}


def evaluate(measured: Measured, claims: Sequence[Claim] = CLAIMS) -> list[ClaimResult]:
    """Check every claim on ``measured``; a claim whose tables are missing is
    "not comparable"."""
    out = []
    for c in claims:
        tables = [getattr(measured, n) for n in c.needs]
        if any(t is None for t in tables):
            missing = [n for n, t in zip(c.needs, tables, strict=True) if t is None]
            out.append(ClaimResult(c, _missing(", ".join(missing))))
            continue
        extra = [getattr(measured, n) for n in OPTIONAL.get(c.slug, ())]
        out.append(ClaimResult(c, c.check(*tables, *extra)))
    return out


def counts(results: Iterable[ClaimResult]) -> dict[str, int]:
    """How many claims hold, do not hold, are not comparable."""
    out = dict.fromkeys(VERDICTS, 0)
    for r in results:
        out[r.verdict.verdict] += 1
    return out


def format_claims(results: Sequence[ClaimResult], width: int = 100) -> str:
    """The claims as a plain-text table for the terminal: id, verdict, statement, then the
    measured numbers and the reason indented on the following lines."""
    lines = [f"{'id':<4} {'verdict':<15} statement", f"{'-' * 4} {'-' * 15} {'-' * 60}"]
    for r in results:
        c, v = r.claim, r.verdict
        lines.append(f"{c.id:<4} {v.verdict:<15} {c.statement} [{c.figures}]")
        for label, text in (("measured", v.measured), ("reason", v.reason)):
            lines.extend(_wrap(f"{label}: {text}", width, " " * 21))
    n = counts(results)
    lines.append(f"{n[HOLDS]} hold, {n[FAILS]} do not hold, {n[NOT_COMPARABLE]} not comparable")
    return "\n".join(lines)


def _wrap(text: str, width: int, indent: str) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width=width, initial_indent=indent, subsequent_indent=indent
                         + "  ", break_on_hyphens=False) or [indent]
