"""Motor parameters: the surface-mounted PMSM of the paper's Table I."""

from __future__ import annotations

from dataclasses import dataclass

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import check_fields


@dataclass(frozen=True)
class MotorParams:
    """Surface-mounted PMSM in the rotor (dq) frame (model.md, "Plant").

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
        Total inertia of the rotating parts (kg m²).
    B_m : float
        Viscous friction coefficient (N m s/rad).
    P : int
        Number of poles (even, > 0); ``n_p = P/2`` pole pairs.
    k_e : float
        Torque and back-EMF coefficient (N m/A = V s/rad, mechanical),
        ``k_e = n_p λ_m`` with λ_m the magnet flux linkage.
    T_L_nom : float
        Nominal load torque (N m), used by the built-in experiments.
    """

    R: float = 15.5
    L: float = 76e-3
    L_m: float = 38e-3
    J: float = 0.1566
    B_m: float = 0.98e-3
    P: int = 48
    k_e: float = 5.6
    T_L_nom: float = 20.0

    def __post_init__(self) -> None:
        check_fields(
            self,
            "motor",
            {"R": "positive", "L": "positive", "L_m": "non_negative", "J": "positive",
             "B_m": "non_negative", "k_e": "positive", "T_L_nom": "non_negative"},
        )
        if self.L <= self.L_m:
            raise ParameterError(
                "motor.L", f"must exceed L_m so that L_e = L - L_m > 0, got L={self.L:g} H, "
                f"L_m={self.L_m:g} H")
        P = self.P
        if isinstance(P, float) and P.is_integer():
            P = int(P)
        if isinstance(P, bool) or not isinstance(P, int):
            raise ParameterError("motor.P", f"must be a whole number of poles, got {self.P!r}")
        if P <= 0 or P % 2:
            raise ParameterError("motor.P", f"must be a positive even number of poles, got {P}")
        object.__setattr__(self, "P", P)

    @property
    def L_e(self) -> float:
        """dq inductance ``L - L_m`` (H)."""
        return self.L - self.L_m

    @property
    def n_p(self) -> int:
        """Pole pairs ``P/2``."""
        return self.P // 2

    @property
    def lambda_m(self) -> float:
        """Magnet flux linkage ``k_e / n_p`` (V s, electrical)."""
        return self.k_e / self.n_p

    @property
    def tau_e(self) -> float:
        """Electrical time constant ``L_e / R`` (s)."""
        return self.L_e / self.R
