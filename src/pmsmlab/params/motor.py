"""Motor parameters in two forms behind one protocol (docs/model.md, "Interior PMSM").

- :class:`MotorParams`: the paper's form, self- and mutual inductance ``L``, ``L_m``
  (a surface PMSM, ``L_d = L_q = L_e = L − L_m``); the defaults are the paper's Table I.
- :class:`SalientMotorParams`: the saliency form, ``L_d`` and ``L_q`` (an interior PMSM
  when ``L_d < L_q``).

Both expose the :class:`Motor` protocol (``R, L_d, L_q, J, B_m, n_p, k_e, lambda_m``) that
the plant and the controllers use. :meth:`MotorParams.from_mapping` (used by the TOML
loader) takes either form and refuses both at once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Protocol

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import check_fields

#: Keys that select each form in a mapping (a TOML file).
PAPER_FORM = ("L", "L_m")
SALIENCY_FORM = ("L_d", "L_q")


def _motor_keys() -> set[str]:
    """Every key a motor table may hold (the fields of either form)."""
    return {f.name for c in (MotorParams, SalientMotorParams) for f in dataclasses.fields(c)}


class Motor(Protocol):
    """What the plant and the controllers read from a motor, in either form (read-only:
    both forms are frozen dataclasses)."""

    @property
    def R(self) -> float: ...  # noqa: D102

    @property
    def J(self) -> float: ...  # noqa: D102

    @property
    def B_m(self) -> float: ...  # noqa: D102

    @property
    def P(self) -> int: ...  # noqa: D102

    @property
    def k_e(self) -> float: ...  # noqa: D102

    @property
    def T_L_nom(self) -> float: ...  # noqa: D102

    @property
    def L_d(self) -> float: ...  # noqa: D102

    @property
    def L_q(self) -> float: ...  # noqa: D102

    @property
    def n_p(self) -> int: ...  # noqa: D102

    @property
    def lambda_m(self) -> float: ...  # noqa: D102

    @property
    def I_max(self) -> float: ...  # noqa: D102

    @property
    def T_rated(self) -> float | None: ...  # noqa: D102

    @property
    def w_rated(self) -> float | None: ...  # noqa: D102

    @property
    def kind(self) -> str: ...  # noqa: D102


#: The paper's current limit (A): the 20 A ``i_q*`` limit of its PI runs (Table I gives none).
PAPER_I_MAX = 20.0


def _check_common(obj: Any) -> None:
    """Validate the fields both forms share (``R, J, B_m, k_e, T_L_nom, P``, the current
    limit ``I_max`` and the optional ratings ``T_rated``, ``w_rated``)."""
    check_fields(
        obj,
        "motor",
        {
            "R": "positive",
            "J": "positive",
            "B_m": "non_negative",
            "k_e": "positive",
            "T_L_nom": "non_negative",
            "I_max": "positive",
        },
    )
    for name in ("T_rated", "w_rated"):
        if getattr(obj, name) is not None:
            check_fields(obj, "motor", {name: "positive"})
    P = obj.P
    if isinstance(P, float) and P.is_integer():
        P = int(P)
    if isinstance(P, bool) or not isinstance(P, int):
        raise ParameterError("motor.P", f"must be a whole number of poles, got {obj.P!r}")
    if P <= 0 or P % 2:
        raise ParameterError("motor.P", f"must be a positive even number of poles, got {P}")
    object.__setattr__(obj, "P", P)


class _MotorProperties:
    """Derived quantities shared by both forms."""

    @property
    def n_p(self) -> int:
        """Pole pairs ``P/2``."""
        return self.P // 2  # type: ignore[attr-defined]

    @property
    def lambda_m(self) -> float:
        """Magnet flux linkage ``k_e / n_p`` (V s, electrical)."""
        return self.k_e / self.n_p  # type: ignore[attr-defined]

    @property
    def kind(self) -> str:
        """``"surface"`` (``L_d = L_q``), ``"interior"`` (``L_d < L_q``) or ``"inverse"``
        (``L_d > L_q``, inverse saliency)."""
        L_d, L_q = self.L_d, self.L_q  # type: ignore[attr-defined]
        return "surface" if L_d == L_q else ("interior" if L_d < L_q else "inverse")

    @property
    def salient(self) -> bool:
        """True when ``L_d != L_q`` (reluctance torque, MTPA ``i_d != 0``)."""
        return self.L_d != self.L_q  # type: ignore[attr-defined]


@dataclass(frozen=True)
class MotorParams(_MotorProperties):
    """Surface-mounted PMSM in the rotor (dq) frame (docs/model.md, "Plant"), the paper's form.

    Defaults are the paper's Table I.

    Parameters
    ----------
    R : float
        Stator phase resistance (Ω).
    L : float
        Stator phase self-inductance (H).
    L_m : float
        Stator mutual inductance (H); the dq inductance is ``L_e = L - L_m``.
    J : float
        Total inertia of the rotating parts (kg m²); with a two-mass shaft, the motor side.
    B_m : float
        Viscous friction coefficient (N m s/rad); with a two-mass shaft, the motor side.
    P : int
        Number of poles (even, > 0); ``n_p = P/2`` pole pairs.
    k_e : float
        Torque and back-EMF coefficient (N m/A = V s/rad, mechanical),
        ``k_e = n_p λ_m`` with λ_m the magnet flux linkage.
    T_L_nom : float
        Nominal load torque (N m), used by the built-in experiments.
    I_max : float
        Current limit, the largest peak phase current ``|i_dq|`` (A) the motor (and its
        drive) may carry, > 0. Default :data:`PAPER_I_MAX`.
    T_rated : float or None
        Rated torque (N m), > 0, or None (not given). It must lie inside the motor's
        envelope (:func:`pmsmlab.analysis.envelope.check_ratings`).
    w_rated : float or None
        Rated mechanical speed (rad/s), > 0, or None (not given).
    """

    R: float = 15.5
    L: float = 76e-3
    L_m: float = 38e-3
    J: float = 0.1566
    B_m: float = 0.98e-3
    P: int = 48
    k_e: float = 5.6
    T_L_nom: float = 20.0
    I_max: float = PAPER_I_MAX
    T_rated: float | None = None
    w_rated: float | None = None

    def __post_init__(self) -> None:
        check_fields(self, "motor", {"R": "positive", "L": "positive", "L_m": "non_negative"})
        _check_common(self)
        if self.L <= self.L_m:
            raise ParameterError(
                "motor.L",
                f"must exceed L_m so that L_e = L - L_m > 0, got L={self.L:g} H, "
                f"L_m={self.L_m:g} H",
            )

    @classmethod
    def from_mapping(cls, data: dict[str, Any], section: str = "motor") -> Motor:
        """A motor from a mapping in either form (a TOML table), refusing both at once.

        Parameters
        ----------
        data : dict
            Field names to values: ``L``, ``L_m`` (the paper's form, the default) or ``L_d``,
            ``L_q`` (the saliency form), with the shared fields.
        section : str
            Prefix of the field names in error messages.
        """
        paper = [k for k in PAPER_FORM if k in data]
        saliency = [k for k in SALIENCY_FORM if k in data]
        if paper and saliency:
            raise ParameterError(
                f"{section}.{saliency[0]}",
                f"gives the saliency form (L_d, L_q) beside the paper's form "
                f"({', '.join(paper)}): give one of the two",
            )
        target: type = SalientMotorParams if saliency else cls
        names = {f.name for f in dataclasses.fields(target)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ParameterError(
                f"{section}.{unknown[0]}",
                f"unknown key (valid keys: {', '.join(sorted(_motor_keys()))})",
            )
        return target(**data)

    @property
    def L_e(self) -> float:
        """dq inductance ``L - L_m`` (H)."""
        return self.L - self.L_m

    @property
    def L_d(self) -> float:
        """d-axis inductance, ``L_e`` (H)."""
        return self.L - self.L_m

    @property
    def L_q(self) -> float:
        """q-axis inductance, ``L_e`` (H)."""
        return self.L - self.L_m

    @property
    def tau_e(self) -> float:
        """Electrical time constant ``L_e / R`` (s)."""
        return self.L_e / self.R


@dataclass(frozen=True)
class SalientMotorParams(_MotorProperties):
    """PMSM with saliency in the dq frame (docs/model.md, "Interior PMSM").

    ``L_d di_d/dt = v_d − R i_d + ω_r L_q i_q``,
    ``L_q di_q/dt = v_q − R i_q − ω_r L_d i_d − ω_r λ_m``,
    ``T_e = 1.5 n_p (λ_m i_q + (L_d − L_q) i_d i_q)``. ``L_d = L_q`` is a surface PMSM.
    Defaults other than the inductances are the paper's Table I.

    Parameters
    ----------
    R : float
        Stator phase resistance (Ω).
    L_d, L_q : float
        d- and q-axis inductances (H), > 0; usually ``L_d < L_q``. Default: the paper's
        ``L_e`` (38 mH) each.
    J, B_m, P, k_e, T_L_nom : float
        As in :class:`MotorParams` (``k_e = n_p λ_m``).
    I_max, T_rated, w_rated : float
        Current limit (A) and the optional ratings (N m, rad/s), as in :class:`MotorParams`.
    """

    R: float = 15.5
    L_d: float = 38e-3
    L_q: float = 38e-3
    J: float = 0.1566
    B_m: float = 0.98e-3
    P: int = 48
    k_e: float = 5.6
    T_L_nom: float = 20.0
    I_max: float = PAPER_I_MAX
    T_rated: float | None = None
    w_rated: float | None = None

    def __post_init__(self) -> None:
        check_fields(self, "motor", {"R": "positive", "L_d": "positive", "L_q": "positive"})
        _check_common(self)

    @property
    def tau_d(self) -> float:
        """d-axis time constant ``L_d / R`` (s)."""
        return self.L_d / self.R

    @property
    def tau_q(self) -> float:
        """q-axis time constant ``L_q / R`` (s)."""
        return self.L_q / self.R
