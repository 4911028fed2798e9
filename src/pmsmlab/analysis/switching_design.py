"""Settings and designs of the switching-frequency study: the two tunings of each
controller at a rate, and the checks made before any work (:mod:`pmsmlab.analysis.switching`
has the definitions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pmsmlab.control.pi_design import PI_PRESETS
from pmsmlab.control.settings import MPCSettings, PISettings
from pmsmlab.errors import ParameterError
from pmsmlab.params import MotorParams, check_duration
from pmsmlab.params.simulation import INTEGRATORS

#: The tunings (:mod:`pmsmlab.analysis.switching`).
TUNINGS = ("held", "redesigned")
#: Controllers the study knows how to re-design.
CONTROLLERS = ("pi-1", "pi-2", "mpc-1", "mpc-2")
#: The paper's design rate (Hz) and gains.
F_PAPER = 1000.0
W_CI, W_CW = PISettings.w_ci, PISettings.w_cw
N_PAPER, M_PAPER = MPCSettings.N, MPCSettings.M


@dataclass(frozen=True)
class StudySettings:
    """What the study computes.

    Parameters
    ----------
    f_sw : tuple of float
        Switching (= control) frequencies (Hz), each > 0, each period dividing ``t_end``.
    controllers : tuple of str
        Registry names among :data:`CONTROLLERS`.
    tunings : tuple of str
        Among :data:`TUNINGS`.
    t_end : float
        Length of the steady switched run (s), from rest to the ripple operating point.
    w_m, T_L : float
        Operating point of the ripple run (rad/s, N m): the paper's 10 rad/s and 20 N m.
    fundamentals : int
        Electrical periods in the ripple window (the run's last ones).
    integrator : str
        Interval integrator of the ripple runs (:class:`pmsmlab.params.SimulationParams`):
        ``"exact"`` (the default here) or ``"rk4"``.
    bench_check : bool
        Check each small-signal bandwidth against a simulated sweep at the bench amplitude
        (:func:`pmsmlab.analysis.bandwidth.bench_check`).
    """

    f_sw: tuple[float, ...] = (500.0, 1000.0, 2000.0, 4000.0, 8000.0, 16000.0)
    controllers: tuple[str, ...] = ("pi-1", "pi-2", "mpc-1")
    tunings: tuple[str, ...] = TUNINGS
    t_end: float = 1.0
    w_m: float = 10.0
    T_L: float = 20.0
    fundamentals: int = 4
    integrator: str = "exact"
    bench_check: bool = True

    def __post_init__(self) -> None:
        check_settings(self)


def check_settings(s: StudySettings, motor: MotorParams | None = None) -> None:
    """Refuse bad study settings before any work (one :class:`ParameterError`).

    Parameters
    ----------
    s : StudySettings
        The settings.
    motor : MotorParams, optional
        The motor (for the Nyquist check of the held PI; the paper's when omitted).

    Raises
    ------
    ParameterError
        An empty ``--fsw``, ``--controllers`` or ``--tunings`` list, an ``f_sw <= 0``, an
        ``f_sw`` whose period does not divide ``t_end``, an unknown controller or tuning, a
        ``t_end`` not longer than twice the ripple window, an unknown integrator, or
        held PI gains at or above an ``f_sw``'s Nyquist rate when only held gains are asked.
    """
    _check_fsw(s)
    _check_names(s)
    if s.integrator not in INTEGRATORS:
        raise ParameterError(
            "--integrator", f"must be one of {', '.join(INTEGRATORS)}, got {s.integrator!r}"
        )
    if s.w_m == 0.0 or s.fundamentals < 1:
        raise ParameterError(
            "study.w_m", "the ripple run needs a non-zero speed and at least one electrical period"
        )
    n_p = (motor or MotorParams()).n_p
    window = s.fundamentals * 2.0 * math.pi / abs(n_p * s.w_m)
    if not s.t_end > 2.0 * window:
        raise ParameterError(
            "--t-end",
            f"must exceed twice the ripple window of {s.fundamentals} electrical periods "
            f"({window:.4g} s at {s.w_m:g} rad/s), got {s.t_end:g} s",
        )
    if s.tunings == ("held",):
        _check_nyquist(s)


def _check_fsw(s: StudySettings) -> None:
    if not s.f_sw:
        raise ParameterError("--fsw", "give at least one switching frequency")
    for f in s.f_sw:
        if not isinstance(f, int | float) or not math.isfinite(f) or f <= 0:
            raise ParameterError("--fsw", f"every switching frequency must be > 0, got {f!r}")
        try:
            check_duration(s.t_end, 1.0 / f, "--fsw")
        except ParameterError as exc:
            raise ParameterError(
                "--fsw",
                f"the period of {f:g} Hz does not divide the run's "
                f"--t-end {s.t_end:g} s ({exc.reason})",
            ) from None


def _check_names(s: StudySettings) -> None:
    if not s.controllers:
        raise ParameterError("--controllers", "give at least one controller")
    for c in s.controllers:
        if c not in CONTROLLERS:
            raise ParameterError(
                "--controllers", f"the study re-designs {', '.join(CONTROLLERS)}, got {c!r}"
            )
    if not s.tunings:
        raise ParameterError("--tunings", f"give at least one of {', '.join(TUNINGS)}")
    for t in s.tunings:
        if t not in TUNINGS:
            raise ParameterError("--tunings", f"must be among {', '.join(TUNINGS)}, got {t!r}")


def _check_nyquist(s: StudySettings) -> None:
    for c in s.controllers:
        for f in s.f_sw:
            why = nyquist_violation(c, "held", f)
            if why:
                raise ParameterError(
                    "--fsw",
                    f"{c} with the paper's gains at {f:g} Hz: {why}"
                    " (add --tunings held,redesigned to record it)",
                )


def design_options(controller: str, tuning: str, f_sw: float) -> dict[str, Any]:
    """The registry options of ``controller`` in ``tuning`` at ``f_sw``
    (:mod:`pmsmlab.analysis.switching`): the paper's numbers, scaled by ``f_sw/1 kHz`` when
    re-designed.

    Parameters
    ----------
    controller : str
        Among :data:`CONTROLLERS`.
    tuning : str
        Among :data:`TUNINGS`.
    f_sw : float
        Switching frequency (Hz).
    """
    scale = f_sw / F_PAPER if tuning == "redesigned" else 1.0
    if controller.startswith("pi-"):
        return {
            "w_ci": W_CI * scale,
            "w_cw": W_CW * scale,
            "w_z_factor": PI_PRESETS[controller] * scale,
        }
    return {"N": max(1, round(N_PAPER * scale)), "M": max(1, round(M_PAPER * scale))}


def nyquist_violation(controller: str, tuning: str, f_sw: float) -> str:
    """Why a PI design cannot run at ``f_sw`` ("" if it can, and for the MPC).

    Parameters
    ----------
    controller, tuning : str
        As for :func:`design_options`.
    f_sw : float
        Switching frequency (Hz).
    """
    if not controller.startswith("pi-"):
        return ""
    o = design_options(controller, tuning, f_sw)
    w_nyq = math.pi * f_sw
    for name in ("w_ci", "w_cw"):
        if o[name] >= w_nyq:
            return (
                f"{name} = {o[name]:g} rad/s is at or above the Nyquist rate "
                f"pi f_sw = {w_nyq:.6g} rad/s"
            )
    return ""


#: The columns of a study row after the design columns, in order.
FIGURES = (
    "spectral_radius",
    "bandwidth_hz",
    "resonance_peak_db",
    "resonance_hz",
    "stiffness_2hz_db",
    "stiffness_20hz_db",
    "stiffness_2hz_nm_per_rad_s",
    "stiffness_20hz_nm_per_rad_s",
    "ripple_rms_a",
    "fundamental_a",
    "mean_abs_a",
    "loss_proxy_w_per_s",
    "loss_relative_1khz",
    "step_median_us",
    "budget_fraction",
    "speed_error_rad_s",
    "ripple_window_s",
    "replay_mismatch_a",
    "bench_amplitude_rad_s",
    "bench_bandwidth_hz",
    "bench_gain_max_db",
    "bench_limiter_from_hz",
    "bench_limiter_to_hz",
)


#: Every column of a study row, in the CSV's order.
COLUMNS = (
    "f_sw_hz",
    "controller",
    "tuning",
    "status",
    "nyquist_rad_s",
    "w_ci_rad_s",
    "w_cw_rad_s",
    "w_z_rad_s",
    "N",
    "M",
    "horizon_s",
    "bench_limiters",
) + FIGURES


def design_columns(name: str, options: dict, f_sw: float, motor: MotorParams) -> dict[str, Any]:
    """The design of a row: PI bandwidths and zero, or MPC horizons and horizon time.

    Parameters
    ----------
    name : str
        Registry name.
    options : dict
        :func:`design_options`.
    f_sw : float
        Switching frequency (Hz).
    motor : MotorParams
        The motor (ω_z = factor B_m/J).
    """
    pi = name.startswith("pi-")
    return {
        "nyquist_rad_s": math.pi * f_sw,
        "w_ci_rad_s": options["w_ci"] if pi else math.nan,
        "w_cw_rad_s": options["w_cw"] if pi else math.nan,
        "w_z_rad_s": options["w_z_factor"] * motor.B_m / motor.J if pi else math.nan,
        "N": options.get("N", 0),
        "M": options.get("M", 0),
        "horizon_s": options["N"] / f_sw if not pi else math.nan,
    }
