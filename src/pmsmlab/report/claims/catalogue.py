"""The paper's statements: its words, this project's criterion, the check and the files that
show the evidence (the 24 claims, in the paper's order), and the tables they read
(:class:`Measured`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pmsmlab.report import layout
from pmsmlab.report.claims.bode import (
    check_bandwidth,
    check_id_zero_15hz,
    check_mpc2_attenuation,
    check_pi1_starts_higher,
    check_pi_alike_above_30,
    check_unit_gain_15hz,
)
from pmsmlab.report.claims.criteria import (
    ALIKE_DB,
    ALIKE_HZ,
    ALMOST_TOTAL_DB,
    AMPLIFIED_DB,
    BANDWIDTH_LEVEL_DB,
    END_PHASE_DEG,
    HIGH_FREQ_MIN_HZ,
    ID_ZERO_FRACTION,
    ID_ZERO_TRACE_FRACTION,
    INERTIA_TOL_DB,
    LAG_RATIO,
    LAG_UP_TO_HZ,
    LOW_BAND_HZ,
    MID_BAND_HZ,
    MORE_ATTENUATION_DB,
    MUCH_FASTER_RATIO,
    PAPER_PEAK_DB,
    PEAK_TOL_DB,
    PHASE_RISE_TOL_DEG,
    SIMILAR_RISE_REL,
    SLIGHTLY_DB,
    SLOPE_FROM_HZ,
    SLOW_RECOVERY_RATIO,
    START_PHASE_DEG,
    TABLE2_REL_TOL,
    UNITY_TOL_DB,
)
from pmsmlab.report.claims.peak import check_high_speed_instability, check_pi1_peak, peak_notes
from pmsmlab.report.claims.phase import (
    check_mpc2_less_lag,
    check_mpc2_phase_rises,
    check_pi_phase_path,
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
from pmsmlab.report.study import Claim, Verdict


@dataclass
class Measured:
    """The measured tables the checks read (package docstring); None = not measured."""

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


def _paper(
    id: str,
    slug: str,
    section: str,
    figures: str,
    statement: str,
    quote: str,
    criterion: str,
    needs: tuple[str, ...],
    check: Callable[..., Verdict],
    artifacts: tuple[Path, ...] = (),
    optional: tuple[str, ...] = (),
    explain: Callable[[dict], list[str]] | None = None,
) -> Claim:
    """A claim of the paper whose check reads the :class:`Measured` fields ``needs`` and
    then ``optional`` (None when not measured) as positional arguments."""

    def on_tables(m: Measured) -> Verdict:
        return check(*(getattr(m, n) for n in (*needs, *optional)))

    return Claim(
        id,
        statement,
        criterion,
        on_tables,
        needs=needs,
        quote=quote,
        section=section,
        figures=figures,
        slug=slug,
        artifacts=artifacts,
        explain=explain,
    )


def _q(text: str) -> str:
    """The paper's words on one line (the source text wraps them)."""
    return " ".join(text.split())


CLAIMS: tuple[Claim, ...] = (
    _paper(
        "C1",
        "table2",
        "III",
        "Table II",
        "The IMC design gives Table II",
        _q(
            "Two different tunings for the speed PI and the current loop PI tuning are shown "
            "in Table II."
        ),
        f"holds if every K_p, K_i, ω_z and ω_c computed from Table I by the IMC design is "
        f"within {100 * TABLE2_REL_TOL:g} % of the printed value",
        ("table2",),
        check_table2,
        (layout.TABLE2_CSV,),
    ),
    _paper(
        "C2",
        "pi-id-zero",
        "III",
        "Figs. 2, 3",
        "Both PIs regulate i_d to zero",
        _q(
            "As it can be observed, in both cases the controllers were able to regulate i_d "
            "current to zero."
        ),
        f"holds if for PI-1 and PI-2 the RMS of i_d over the 3 s run is at most "
        f"{100 * ID_ZERO_FRACTION:g} % of the run's peak |i_q|",
        ("tracking",),
        check_pi_id_zero,
        (layout.FIG2, layout.FIG3, layout.TRACKING_METRICS),
    ),
    _paper(
        "C3",
        "pi1-faster",
        "III",
        "Figs. 2, 3",
        "PI-1 has a much faster speed response than PI-2",
        _q("PI-1 presented a much faster speed response"),
        f"holds if PI-1's 10-90 % rise time is at most {MUCH_FASTER_RATIO:.2f}× PI-2's and "
        "PI-1 settles within ±1 % sooner",
        ("tracking",),
        check_pi1_faster,
        (layout.FIG2, layout.FIG3, layout.TRACKING_METRICS),
    ),
    _paper(
        "C4",
        "pi1-peaks",
        "III",
        "Figs. 2, 3",
        "PI-1 has greater control peaks at the load steps than PI-2",
        _q(
            "but with greater control peaks and oscillations in the application of loads at "
            "1 s (20 Nm) and 2 s (30 Nm)."
        ),
        "holds if in the window of each load step PI-1's peak |i_q| and peak "
        "sqrt(v_d² + v_q²) both exceed PI-2's",
        ("tracking",),
        check_pi1_peaks,
        (layout.FIG2, layout.FIG3, layout.TRACKING_METRICS),
    ),
    _paper(
        "C5",
        "pi1-oscillations",
        "III",
        "Figs. 2, 3",
        "PI-1 oscillates more at the load steps than PI-2",
        _q(
            "but with greater control peaks and oscillations in the application of loads at "
            "1 s (20 Nm) and 2 s (30 Nm)."
        ),
        "holds if after each load step PI-1's speed swings past the reference (max of "
        "ω_m − ω_ref after the dip) by more than PI-2's does",
        ("tracking",),
        check_pi1_oscillations,
        (layout.FIG2, layout.FIG3, layout.TRACKING_LOAD_STEPS),
    ),
    _paper(
        "C6",
        "pi2-slow",
        "III",
        "Fig. 3",
        "PI-2 (ω_z = 300 B_m/J) converges slowly after the load steps",
        _q("values smaller than ω_z = 300 B_m/J resulted in slow convergence for motor speed."),
        f"holds if after each load step PI-2 does not re-enter ±1 % of the reference before "
        f"the next event, or takes at least {SLOW_RECOVERY_RATIO:g}× PI-1's time",
        ("tracking",),
        check_pi2_slow,
        (layout.FIG3, layout.TRACKING_METRICS),
    ),
    _paper(
        "C7",
        "mpc-similar",
        "IV",
        "Figs. 2, 5",
        "MPC tracks the speed step like PI-1",
        _q("Comparing to PI-1, the obtained reference tracking dynamics was similar."),
        f"holds if the MPC's 10-90 % rise time is within ±{100 * SIMILAR_RISE_REL:g} % of PI-1's",
        ("tracking",),
        check_mpc_similar,
        (layout.FIG2, layout.FIG5, layout.TRACKING_METRICS),
    ),
    _paper(
        "C8",
        "mpc-smaller-oscillations",
        "IV",
        "Figs. 2, 5",
        "MPC has smaller speed oscillations than PI-1 at the load steps",
        _q(
            "The speed oscillations when load torque steps were applied were, however, "
            "smaller for MPC,"
        ),
        "holds if at each load step the MPC's speed dip is smaller than PI-1's and its "
        "rebound past the reference no larger",
        ("tracking",),
        check_mpc_smaller_oscillations,
        (layout.FIG2, layout.FIG5, layout.TRACKING_METRICS, layout.TRACKING_LOAD_STEPS),
    ),
    _paper(
        "C9",
        "mpc-lower-peaks",
        "IV",
        "Figs. 2, 5",
        "MPC has lower current and voltage peaks than PI-1 at the load steps",
        _q("with also lower current and voltage peaks."),
        "holds if in the window of each load step the MPC's peak |i_q| and peak "
        "sqrt(v_d² + v_q²) are both below PI-1's",
        ("tracking",),
        check_mpc_lower_peaks,
        (layout.FIG2, layout.FIG5, layout.TRACKING_METRICS),
    ),
    _paper(
        "C10",
        "mpc-10hz",
        "V-A",
        "Figs. 6, 7",
        "At 10 Hz the MPC attenuates the load disturbance more than PI-1",
        _q(
            "MPC rejected the disturbance with more attenuation than PI-I at 10 Hz, due to "
            "its higher speed bandwidth."
        ),
        f"holds if the 10 Hz stiffness of the MPC exceeds PI-1's by at least "
        f"{MORE_ATTENUATION_DB:g} dB",
        ("stiffness_traces",),
        check_mpc_10hz,
        (layout.FIG6, layout.FIG7, layout.STIFFNESS_TRACES_CSV),
    ),
    _paper(
        "C11",
        "low-frequency-stiffness",
        "V-A",
        "Fig. 8",
        "Low frequency: MPC stiffest, PI-1 stiffer than PI-2",
        _q(
            "It is possible to observe that, at low frequencies, in which the controller is "
            "the main responsible for the stiffness, MPC presented the best result, while "
            "PI-1 over-performed PI-2."
        ),
        f"holds if stiffness_db(MPC-1) > stiffness_db(PI-1) > stiffness_db(PI-2) at every "
        f"measured frequency in {LOW_BAND_HZ[0]:g}-{LOW_BAND_HZ[1]:g} Hz",
        ("stiffness",),
        check_low_frequency_stiffness,
        (layout.FIG8, layout.STIFFNESS_CSV),
    ),
    _paper(
        "C12",
        "mid-frequency-stiffness",
        "V-A",
        "Fig. 8",
        "30-100 Hz: the PIs slightly stiffer than MPC",
        _q(
            "At medium frequencies (from 30 Hz to 100 Hz), the PI controllers presented a "
            "slightly greater stiffness than MPC"
        ),
        f"holds if at every measured frequency in {MID_BAND_HZ[0]:g}-{MID_BAND_HZ[1]:g} Hz "
        f"both PIs are stiffer than MPC-1, by at most {SLIGHTLY_DB:g} dB",
        ("stiffness",),
        check_mid_frequency_stiffness,
        (layout.FIG8, layout.STIFFNESS_CSV),
    ),
    _paper(
        "C13",
        "high-frequency-inertia",
        "V-A",
        "Fig. 8",
        "High frequency: all meet at the inertia |jωJ + B_m|",
        _q(
            "as the frequency increases, all controllers result in the same stiffness. This "
            "occurs because at high frequencies the controllers do not have enough bandwidth "
            "to reject the disturbance, but the motor inertia attenuates the oscillations"
        ),
        f"holds if at the highest measured frequency (>= {HIGH_FREQ_MIN_HZ:g} Hz) every "
        f"controller is within {INERTIA_TOL_DB:g} dB of 20 log10 |j2πf J + B_m|",
        ("stiffness", "motor"),
        lambda st, m: check_high_frequency_inertia(st, m["J"], m["B_m"]),
        (layout.FIG8, layout.STIFFNESS_CSV),
    ),
    _paper(
        "C14",
        "id-zero-15hz",
        "V-B",
        "Figs. 9, 10",
        "During the 15 Hz reference sweep both regulate i_d to zero",
        _q("It can be observed that i_d was regulated to zero in both approaches."),
        f"holds if in the 15 Hz traces of MPC-1 and PI-1 the RMS of i_d over the estimation "
        f"window is at most {100 * ID_ZERO_TRACE_FRACTION:g} % of the RMS of i_q",
        ("bode_traces",),
        check_id_zero_15hz,
        (layout.FIG9, layout.FIG10, layout.BODE_TRACES_CSV),
    ),
    _paper(
        "C15",
        "unit-gain-15hz",
        "V-B",
        "Figs. 9, 10",
        "At 15 Hz MPC-1 has practically unit gain, PI-1 amplifies",
        _q(
            "The obtained speed with MPC-1 presented a practically unitary gain, while with "
            "PI-1 the speed was amplified in relation to the reference."
        ),
        f"holds if at 15 Hz |gain(MPC-1)| <= {UNITY_TOL_DB:g} dB and gain(PI-1) > "
        f"{AMPLIFIED_DB:g} dB (measured on the trace points)",
        ("bode_traces",),
        check_unit_gain_15hz,
        (layout.FIG9, layout.FIG10, layout.BODE_TRACES_CSV),
    ),
    _paper(
        "C16",
        "bandwidth",
        "V-B",
        "Fig. 11",
        "MPC bandwidth larger than PI bandwidth",
        _q(
            "Firstly, it can be observed that the MPC controllers presented a larger bandwidth "
            "than the PIs."
        ),
        f"holds if the smaller of the MPCs' bandwidths exceeds the larger of the PIs' "
        f"(bandwidth: first fall of the measured gain through {BANDWIDTH_LEVEL_DB:g} dB, "
        "interpolated in log f)",
        ("bode",),
        check_bandwidth,
        (layout.FIG11, layout.BODE_CSV),
    ),
    _paper(
        "C17",
        "pi1-starts-higher",
        "V-B",
        "Fig. 11",
        "PI-1 starts with a higher gain than PI-2",
        _q("PI-1 started with a higher gain than PI-2,"),
        "holds if at the lowest measured frequency gain(PI-1) > gain(PI-2)",
        ("bode",),
        check_pi1_starts_higher,
        (layout.FIG11, layout.BODE_CSV),
    ),
    _paper(
        "C18",
        "pi1-peak",
        "V-B",
        "Fig. 11",
        f"PI-1 closed-loop gain peaks near {PAPER_PEAK_DB:g} dB",
        _q("presenting a maximum value of approximately 7.88 dB."),
        f"holds if the largest measured gain of PI-1 is within ±{PEAK_TOL_DB:g} dB of "
        f"{PAPER_PEAK_DB:g} dB",
        ("bode",),
        check_pi1_peak,
        (layout.FIG11, layout.BODE_CSV, layout.PEAK_FIGURE, layout.PEAK_JSON),
        optional=("peak", "bode_amplitude"),
        explain=peak_notes,
    ),
    _paper(
        "C19",
        "pi-alike-above-30",
        "V-B",
        "Fig. 11",
        "Above 30 Hz PI-1 and PI-2 are alike",
        _q("For frequencies higher than 30 Hz, PI-1 and PI-2 presented very similar responses."),
        f"holds if the gains of PI-1 and PI-2 differ by at most {ALIKE_DB:g} dB at every "
        f"measured frequency above {ALIKE_HZ:g} Hz",
        ("bode",),
        check_pi_alike_above_30,
        (layout.FIG11, layout.BODE_CSV),
    ),
    _paper(
        "C20",
        "mpc2-less-lag",
        "V-B",
        "Fig. 12",
        "MPC-2 (preview) has much less phase lag than MPC-1",
        _q(
            "Observing the phase plot, it is possible to conclude that the reference "
            "anticipation resulted in a significantly phase delay reduction for MPC-2, when "
            "compared to MPC-1."
        ),
        f"holds if at every measured frequency up to {LAG_UP_TO_HZ:g} Hz MPC-2's phase lag is"
        f" at most {LAG_RATIO:g}× MPC-1's",
        ("bode",),
        check_mpc2_less_lag,
        (layout.FIG12, layout.BODE_CSV),
    ),
    _paper(
        "C21",
        "pi-phase-path",
        "V-B",
        "Fig. 12",
        "PI phases start near 0° and fall towards −180°",
        _q(
            "PI-1 and PI-2 presented similar characteristics, starting at nearly 0, moving "
            "towards -180°."
        ),
        f"holds if for both PIs |phase| <= {START_PHASE_DEG:g}° at the lowest frequency, the "
        f"unwrapped phase never rises by more than {PHASE_RISE_TOL_DEG:g}° between measured "
        f"neighbours, and it is <= {END_PHASE_DEG:g}° at the highest (>= "
        f"{HIGH_FREQ_MIN_HZ:g} Hz)",
        ("bode",),
        check_pi_phase_path,
        (layout.FIG12, layout.BODE_CSV),
    ),
    _paper(
        "C22",
        "mpc2-phase-rises",
        "V-B",
        "Fig. 12",
        "MPC-2's phase rises from 50 Hz on",
        _q(
            "It is interesting to notice that MPC-2 had a positive slope in phase starting "
            "from 50 Hz."
        ),
        f"holds if MPC-2's unwrapped phase increases between all neighbouring measured "
        f"frequencies from {SLOPE_FROM_HZ:g} Hz on",
        ("bode",),
        check_mpc2_phase_rises,
        (layout.FIG12, layout.BODE_CSV),
    ),
    _paper(
        "C23",
        "mpc2-attenuation",
        "V-B",
        "Fig. 11",
        "At high frequency MPC-2's attenuation is almost total",
        _q("However, at higher frequencies, the attenuation of MPC-2 was almost total."),
        f"holds if MPC-2's gain at the highest measured frequency (>= {HIGH_FREQ_MIN_HZ:g} Hz)"
        f" is at most {ALMOST_TOTAL_DB:g} dB",
        ("bode",),
        check_mpc2_attenuation,
        (layout.FIG11, layout.BODE_CSV),
    ),
    _paper(
        "C24",
        "high-speed-instability",
        "V-B",
        "—",
        "At ω̂ > 5 rad/s PI-1 saturates and goes unstable at 10-25 Hz",
        _q(
            "Using a higher operating point than ω̂_m = 5 rad/s for the AC reference sweep "
            "caused instability problems between 10 Hz and 25 Hz with PI-1 due to control "
            "saturation."
        ),
        "PI-1 swept at 10 rad/s (1 rad/s amplitude, 10-25 Hz): holds if a point diverges, "
        "or a limiter acts and the response departs from the linear prediction; does not "
        "hold if no limiter acts and every point matches the (stable) linear prediction",
        ("bode_high_speed",),
        check_high_speed_instability,
        (layout.HIGH_SPEED_CSV, layout.HIGH_SPEED_FIGURE),
    ),
)
