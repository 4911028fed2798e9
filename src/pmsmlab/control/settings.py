"""Controller settings: one frozen dataclass per controller family, the one place where every
design option and its default is written.

The registry (:mod:`pmsmlab.control.registry`) reads the options each controller takes from
these fields, ``make_controller`` builds one of these objects from its keyword options (an
unknown option is an error), the command line generates its ``--w-ci`` ... flags from the
fields and their metadata (help text, unit, flag name), and ``--controller-file FILE.toml``
is checked against them. A new field is a new option everywhere.

Each field is an :func:`~pmsmlab.control.settings_fields.option`: its default, and the
metadata the registry and the command line read and its validation follows
(:mod:`pmsmlab.control.settings_fields`); its ``Settings`` base and ``option`` are
imported from here too by a user's own settings class (docs/extending.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pmsmlab.control.settings_fields import Settings, option
from pmsmlab.errors import ParameterError

#: Speed-zero factor ``ω_z / (B_m/J)`` of the two PI presets (Table II).
PI_PRESETS: dict[str, float] = {"pi-1": 6000.0, "pi-2": 300.0}
#: Integrator discretizations of the PI cascade (:data:`pmsmlab.control.pi.DISCRETIZATIONS`).
PI_DISCRETIZATIONS = ("forward", "backward", "tustin")
#: Prediction models of the MPC (:data:`pmsmlab.control.prediction.PREDICTIONS`).
MPC_PREDICTIONS = ("euler", "exact")
#: Field-weakening laws (docs/model.md, "Field weakening in the controllers"): the
#: voltage-feedback integrator, the model's feed-forward solve, none (MTPA only), and for
#: the constrained MPC the cost that frees ``i_d`` while its voltage constraint is active.
FW_LAWS = ("voltage", "feedforward", "off")
MPC_FW_LAWS = ("voltage", "feedforward", "off", "free")
#: Default bandwidth of the voltage-feedback field weakening (rad/s): a fifth of the
#: current loop's default 628 rad/s, twice the speed loop's 62.8 rad/s.
W_FW = 125.0


def check_horizons(N: int, M: int) -> None:
    """Refuse a control horizon longer than the prediction horizon (eq. 19: ``M <= N``).

    Parameters
    ----------
    N, M : int
        Prediction and control horizons (samples).

    Raises
    ------
    ParameterError
        ``mpc.M`` when ``M > N``.
    """
    if M > N:
        raise ParameterError(
            "mpc.M",
            f"the control horizon must not exceed the prediction horizon N = {N}, got M = {M}",
        )


@dataclass(frozen=True)
class PISettings(Settings):
    """Settings of the IMC-designed PI cascade (PI-1, PI-2; the paper's Table II).

    Parameters
    ----------
    w_ci : float
        Current-loop bandwidth ω_ci (rad/s).
    w_cw : float
        Speed-loop bandwidth ω_cω (rad/s).
    w_z_factor : float
        Speed zero ``ω_z = w_z_factor · B_m/J`` (6000 for PI-1, 300 for PI-2), the paper's
        rule, used when ``w_z_ratio`` is None.
    w_z_ratio : float or None
        Speed zero as a fraction of the speed bandwidth, ``ω_z = w_z_ratio · ω_cω``: the
        default on every motor but the paper's, at the ratio the paper's rule gives on its
        motor (:func:`pmsmlab.control.defaults.zero_ratio`; the rule itself gives a motor
        without friction no integral action).
    discretization : str
        Integrators: forward, backward or tustin.
    feedforward : bool
        Add the back-EMF and cross-coupling feed-forward (the current loops stay decoupled
        above ``ω_r = ω_ci``, where the voltage-feedback field weakening works; the paper's
        motor: off).
    i_q_max : float or None
        Clip of the speed PI's output ``u`` (A, ``T* = 1.5 k_e u``); None: ``u`` limited
        to the torque of the motor's ``I_max`` (``T_MTPA(I_max)``), ``|i*| <= I_max``.
    v_max : float or None
        Clip of each of ``v_d`` and ``v_q`` (V), the paper's per-axis limit; None: the
        inverter's round limit ``|v| <= U_max = k_u V_dc/√3`` with d-axis priority.
    fw : str
        Field weakening: ``voltage`` (feedback), ``feedforward`` or ``off`` (MTPA only);
        needs the round limit (``v_max`` None) unless ``off``.
    w_fw : float
        Bandwidth of the voltage-feedback field weakening (rad/s).

    The defaults are the paper's; every other motor takes the drive defaults
    (:data:`pmsmlab.control.defaults.DRIVE_DEFAULTS`).
    """

    prefix: ClassVar[str] = "pi"
    label: ClassVar[str] = "PI"

    w_ci: float = option(628.0, "current bandwidth", "rad/s")
    w_cw: float = option(62.8, "speed bandwidth", "rad/s")
    w_z_factor: float = option(PI_PRESETS["pi-1"], "speed zero / (B_m/J)", "", check="non_negative")
    w_z_ratio: float | None = option(
        None, "speed zero / speed bandwidth (none: w_z_factor B_m/J)", check="optional_non_negative"
    )
    discretization: str = option(
        "forward", "integrators", check="choice", choices=PI_DISCRETIZATIONS
    )
    feedforward: bool = option(False, "add back-EMF/cross-coupling feed-forward", check="bool")
    i_q_max: float | None = option(
        20.0, "clip of i_q* (none: |i*| <= the motor's I_max)", "A", check="optional_positive"
    )
    v_max: float | None = option(
        200.0,
        "per-axis clip of v_d and v_q (none: |v| <= k_u V_dc/sqrt3, d-axis priority)",
        "V",
        check="optional_positive",
    )
    fw: str = option("off", "field weakening law", check="choice", choices=FW_LAWS)
    w_fw: float = option(W_FW, "voltage-feedback field-weakening bandwidth", "rad/s")

    def __post_init__(self) -> None:
        super().__post_init__()
        check_fw(self.prefix, self.fw, self.v_max)


def check_fw(prefix: str, fw: str, v_max: float | None) -> None:
    """Refuse field weakening with the per-axis clip: the laws regulate ``|v|`` to the
    round limit, which a per-axis clip does not have.

    Parameters
    ----------
    prefix : str
        The family's prefix (``pi``, ``mpc``).
    fw : str
        The law.
    v_max : float or None
        The per-axis clip (V), None for the round limit.

    Raises
    ------
    ParameterError
        ``<prefix>.fw`` when a law is asked for with ``v_max`` given.
    """
    if v_max is not None and fw != "off":
        raise ParameterError(
            f"{prefix}.fw",
            f"{fw!r} needs the inverter's round voltage limit; with the per-axis clip "
            f"v_max = {v_max:g} V give fw = 'off' (or no v_max)",
        )


@dataclass(frozen=True)
class _MPCCommon(Settings):
    """Fields shared by the clipped and the constrained MPC."""

    prefix: ClassVar[str] = "mpc"
    label: ClassVar[str] = "MPC"

    N: int = option(8, "prediction horizon N", check="horizon", flag="--horizon-n")
    M: int = option(2, "control horizon M", check="horizon", flag="--horizon-m")
    lam_id: float = option(1.0, "weight of the i_d error", check="non_negative")
    lam_w: float = option(0.1, "weight of the speed error", check="non_negative")
    gam_vd: float = option(
        0.5 / 200**2, "weight of Δv_d and Δv_q", check="non_negative", flag="--gam-v"
    )
    gam_vq: float = option(
        0.5 / 200**2, "weight of Δv_d and Δv_q", check="non_negative", flag="--gam-v"
    )
    prediction: str = option(
        "euler",
        "prediction model: the paper's Euler or the exact ZOH",
        check="choice",
        choices=MPC_PREDICTIONS,
    )
    fw: str = option("off", "field weakening law", check="choice", choices=MPC_FW_LAWS)
    w_fw: float = option(W_FW, "voltage-feedback field-weakening bandwidth", "rad/s")

    def __post_init__(self) -> None:
        super().__post_init__()
        check_horizons(self.N, self.M)


@dataclass(frozen=True)
class MPCSettings(_MPCCommon):
    """Settings of the cascade-free MPC (MPC-1, MPC-2 and their delay-compensated forms).

    Parameters
    ----------
    N, M : int
        Prediction and control horizons (periods), ``1 <= M <= N``.
    lam_id, lam_w : float
        Weights of the ``i_d`` and speed errors.
    gam_vd, gam_vq : float
        Weights of ``Δv_d`` and ``Δv_q`` (1/V²).
    prediction : str
        ``euler`` (the paper's, the default on its motor) or ``exact`` (ZOH).
    fw : str
        Field weakening of the ``i_d`` reference: ``voltage`` (feedback on ``|v|``),
        ``feedforward`` (the model's solve at the measured speed and torque) or ``off``
        (MTPA); not ``free`` (that needs the constrained MPC's voltage constraint).
    w_fw : float
        Bandwidth of the voltage-feedback field weakening (rad/s).
    v_max : float or None
        Clip of each of ``v_d`` and ``v_q`` (V), the paper's; None: the inverter's round
        limit ``|v| <= k_u V_dc/√3`` with d-axis priority.

    The defaults are the paper's; every other motor takes the drive defaults
    (:data:`pmsmlab.control.defaults.DRIVE_DEFAULTS`).
    """

    v_max: float | None = option(
        200.0,
        "per-axis clip of v_d and v_q (none: |v| <= k_u V_dc/sqrt3, d-axis priority)",
        "V",
        check="optional_positive",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.fw == "free":
            raise ParameterError(
                "mpc.fw",
                "'free' needs the constrained MPC's voltage constraint (mpc-1c, mpc-2c); "
                "give voltage, feedforward or off",
            )
        check_fw(self.prefix, self.fw, self.v_max)


@dataclass(frozen=True)
class ConstrainedMPCSettings(_MPCCommon):
    """Settings of the constrained MPC (MPC-1c, MPC-2c): the MPC's without ``v_max`` (the
    inverter's SVM hexagon replaces the clip), plus the current limit and the margin.

    Parameters
    ----------
    N, M, lam_id, lam_w, gam_vd, gam_vq, prediction
        As :class:`MPCSettings`.
    fw : str
        Field weakening: ``voltage`` or ``feedforward`` (the ``i_d`` reference from the
        reference generator), ``free`` (the ``i_d`` weight dropped while the voltage
        constraint is active) or ``off`` (MTPA).
    w_fw : float
        Bandwidth of the voltage-feedback field weakening (rad/s).
    i_max : float or None
        Soft limit of ``|i_dq|`` (A); None: the motor's ``I_max``.
    margin : float or None
        Tightening of the hexagon, fraction in [0, 1); None: ``1 − k_u``, the hexagon's
        inscribed circle at the inverter's ``U_max = k_u V_dc/√3``.

    The defaults are the paper's; every other motor takes the drive defaults
    (:data:`pmsmlab.control.defaults.DRIVE_DEFAULTS`).
    """

    label: ClassVar[str] = "MPC-1c/2c"

    i_max: float | None = option(
        20.0, "current limit |i_dq| (none: the motor's I_max)", "A", check="optional_positive"
    )
    margin: float | None = option(
        0.0, "hexagon tightening, fraction in [0, 1) (none: 1 - k_u)", check="fraction"
    )


@dataclass(frozen=True)
class OpenLoopSettings(Settings):
    """Settings of the open-loop voltage source.

    Parameters
    ----------
    v_d, v_q : float
        Constant voltages (V).
    replay : str or None
        CSV of ``v_d_V,v_q_V`` per period to replay instead.
    """

    prefix: ClassVar[str] = "open_loop"
    label: ClassVar[str] = "open loop"

    v_d: float = option(0.0, "constant v_d", "V", check="finite")
    v_q: float = option(100.0, "constant v_q", "V", check="finite")
    replay: str | None = option(None, "replay v_d_V,v_q_V per period from this CSV", check="path")


#: Every settings class, in the order the command line lists their options.
FAMILIES: tuple[type, ...] = (PISettings, MPCSettings, ConstrainedMPCSettings, OpenLoopSettings)

#: The built-in controllers by name, each with its default settings (PI-2 differs from PI-1
#: only in its speed zero). The registry (:mod:`pmsmlab.control.registry`) pairs each name
#: with its factory; the command line names them and shows their defaults from here, without
#: importing the controllers.
BUILTIN_SETTINGS: dict[str, Settings] = {
    "open-loop": OpenLoopSettings(),
    "pi-1": PISettings(w_z_factor=PI_PRESETS["pi-1"]),
    "pi-2": PISettings(w_z_factor=PI_PRESETS["pi-2"]),
    "mpc-1": MPCSettings(),
    "mpc-2": MPCSettings(),
    "mpc-1d": MPCSettings(),
    "mpc-2d": MPCSettings(),
    "mpc-1c": ConstrainedMPCSettings(),
    "mpc-2c": ConstrainedMPCSettings(),
}
