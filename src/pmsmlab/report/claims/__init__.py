"""The paper's statements, each with an explicit criterion evaluated on the measured tables.

A package of small modules with one job each: :mod:`.criteria` (the numbers of the
criteria), :mod:`.selection` (the helpers that select rows, curves and bandwidths), the
checks by experiment (:mod:`.tracking`, :mod:`.stiffness`, :mod:`.bode`, :mod:`.phase`,
:mod:`.peak`) and :mod:`.catalogue` (the 24 claims and the :class:`Measured` tables).
Everything is re-exported here, with the study model's names
(:mod:`pmsmlab.report.study`).

Every statement of Negri et al. (2018) that this project's experiments can test is one
:class:`~pmsmlab.report.study.Claim` of the study model: the paper's words (quoted
verbatim from the paper's text, LaTeX rendered as Unicode), a short statement, the
criterion in words, and a *check*: a pure function of the measured tables that returns a
:class:`~pmsmlab.report.study.Verdict` — ``"holds"``, ``"does not hold"`` or ``"not
comparable"`` (the data needed are not in the run, e.g. no measured frequency in the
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
    rebound (:func:`pmsmlab.analysis.metrics.load_step_rebounds`) as
    ``rebound_{i}_rad_s`` and ``w_ref_rad_s``.
``stiffness``, ``bode``
    Sweep rows (``controller``, ``frequency_hz``, ``stiffness_db`` or ``gain_db``,
    ``phase_deg``, ``limiters``, ``flag`` ...); trace-only points excluded.
``stiffness_traces``, ``bode_traces``
    The same rows for the time-trace points (10 Hz stiffness, 15 Hz Bode) with the
    statistics of :func:`pmsmlab.analysis.metrics.trace_stats` added.
``peak``
    :func:`pmsmlab.analysis.design.peak_analysis` of the paper's PI-1 design plus the linear
    prediction's peak.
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

from pmsmlab.report.claims.bode import (
    check_bandwidth,
    check_id_zero_15hz,
    check_mpc2_attenuation,
    check_pi1_starts_higher,
    check_pi_alike_above_30,
    check_unit_gain_15hz,
)
from pmsmlab.report.claims.catalogue import CLAIMS, Measured
from pmsmlab.report.claims.criteria import *  # noqa: F403 -- the criteria constants, by name
from pmsmlab.report.claims.criteria import criteria_constants
from pmsmlab.report.claims.peak import check_high_speed_instability, check_pi1_peak, peak_notes
from pmsmlab.report.claims.phase import (
    check_mpc2_less_lag,
    check_mpc2_phase_rises,
    check_pi_phase_path,
)
from pmsmlab.report.claims.selection import (
    bandwidth_hz,
    common,
    curve,
    inertia_db,
    unwrap_ambiguous,
    unwrap_deg,
)
from pmsmlab.report.claims.stiffness import (
    check_high_frequency_inertia,
    check_low_frequency_stiffness,
    check_mid_frequency_stiffness,
    check_mpc_10hz,
)
from pmsmlab.report.claims.tracking import (
    check_mpc_lower_peaks,
    check_mpc_similar,
    check_mpc_smaller_oscillations,
    check_pi1_faster,
    check_pi1_oscillations,
    check_pi1_peaks,
    check_pi2_slow,
    check_pi_id_zero,
    check_table2,
)
from pmsmlab.report.study import (
    FAILS,
    HOLDS,
    NOT_COMPARABLE,
    VERDICTS,
    Claim,
    ClaimResult,
    NotComparableError,
    Verdict,
    counts,
    evaluate,
    format_claims,
)

__all__ = [  # noqa: F405 -- with the criteria constants
    "CLAIMS",
    "FAILS",
    "HOLDS",
    "NOT_COMPARABLE",
    "VERDICTS",
    "Claim",
    "ClaimResult",
    "Measured",
    "NotComparableError",
    "Verdict",
    "bandwidth_hz",
    "check_bandwidth",
    "check_high_frequency_inertia",
    "check_high_speed_instability",
    "check_id_zero_15hz",
    "check_low_frequency_stiffness",
    "check_mid_frequency_stiffness",
    "check_mpc2_attenuation",
    "check_mpc2_less_lag",
    "check_mpc2_phase_rises",
    "check_mpc_10hz",
    "check_mpc_lower_peaks",
    "check_mpc_similar",
    "check_mpc_smaller_oscillations",
    "check_pi1_faster",
    "check_pi1_oscillations",
    "check_pi1_peak",
    "check_pi1_peaks",
    "check_pi1_starts_higher",
    "check_pi2_slow",
    "check_pi_alike_above_30",
    "check_pi_id_zero",
    "check_pi_phase_path",
    "check_table2",
    "check_unit_gain_15hz",
    "common",
    "counts",
    "criteria_constants",
    "curve",
    "evaluate",
    "format_claims",
    "inertia_db",
    "peak_notes",
    "unwrap_ambiguous",
    "unwrap_deg",
]
