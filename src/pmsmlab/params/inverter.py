"""Inverter and modulator parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import check_fields


@dataclass(frozen=True)
class InverterParams:
    """Two-level bridge with symmetric SVM (model.md, "Inverter and modulation").

    Parameters
    ----------
    V_dc : float
        DC-link voltage (V). Default 540 V puts the ±200 V corner (283 V) inside the linear
        range ``V_dc/√3`` of SVM.
    f_sw : float
        Switching frequency (Hz), one carrier period per control period: ``T_s = 1/f_sw``.
    delay : bool
        One period of computation delay: the voltage computed at sample k is applied from
        sample k+1, with the angle advanced by ``1.5 ω_r T_s`` instead of ``ω_r T_s/2``.
    """

    V_dc: float = 540.0
    f_sw: float = 1000.0
    delay: bool = False

    def __post_init__(self) -> None:
        check_fields(self, "inverter", {"V_dc": "positive", "f_sw": "positive"})
        if not isinstance(self.delay, bool):
            raise ParameterError("inverter.delay", f"must be true or false, got {self.delay!r}")

    @property
    def T_s(self) -> float:
        """Switching = control period ``1/f_sw`` (s)."""
        return 1.0 / self.f_sw

    @property
    def v_linear_max(self) -> float:
        """Radius of the linear range of SVM, ``V_dc/√3`` (V)."""
        return self.V_dc / math.sqrt(3.0)
