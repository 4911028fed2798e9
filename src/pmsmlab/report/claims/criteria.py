"""The criteria of the claims as numbers: what "much faster", "slightly greater" or
"approximately 7.88 dB" mean in this project. Every public name here is a constant of a
criterion, written to ``claims.json`` (:func:`criteria_constants`).
"""

from __future__ import annotations

from typing import Any

from pmsmlab.analysis.design import PAPER_PEAK_DB as _PAPER_PEAK_DB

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
PAPER_PEAK_DB = _PAPER_PEAK_DB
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


#: Largest wrapped phase change between neighbouring frequencies that is unwrapped without
#: ambiguity (deg); a coarser grid makes the phase claims "not comparable".
UNWRAP_MAX_STEP_DEG = 120.0


def criteria_constants() -> dict[str, Any]:
    """The numeric constants of the criteria, in the order they are defined.

    Returns
    -------
    dict
        ``{name: value}`` for every upper-case number (or tuple of numbers) of this module.
    """

    def numeric(v: Any) -> bool:
        if isinstance(v, tuple):
            return all(numeric(x) for x in v)
        return isinstance(v, int | float) and not isinstance(v, bool)

    return {
        k: v for k, v in globals().items() if k.isupper() and not k.startswith("_") and numeric(v)
    }
