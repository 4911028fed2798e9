"""What every observer shares: the settings base, the sampled voltage model and the
second-order tracking loop, each defined once.

Conventions (docs/model.md, "Observers"):

- Angles follow the package's Park transform (:mod:`pmsmlab.plant.transforms`): ``θ_e`` is
  the angle of the q axis in the αβ plane, the d axis (the magnet) lies at ``θ_e − π/2``.
  A rotor-frame vector ``x_d + j x_q`` is ``e^{j(θ_e − π/2)} (x_d + j x_q)`` in αβ.
- The angle error is ``δ = θ̂_e − θ_e`` (estimate minus truth), wrapped to ``[−π, π)``.
- An observer's step at sample ``k`` takes the stationary-frame current sampled at
  ``t_k`` (A) and the αβ voltage applied over the previous period ``[t_{k−1}, t_k)`` (V,
  constant over the period: the average inverter, or the period-mean of a switched one).
- Parameters (the *coefficients*) and the state of an observer are NamedTuples of floats
  packed into one-element structured arrays (:func:`pmsmlab.packed.pack`), as the
  plant's records are: the compiled step reads and writes their fields by name.

The sampled voltage model (:func:`flux_increment`): over one period the stator flux gains
``∫(u − R i) dt``; the voltage is constant over the period, so its part is exact,
``T_s u_{k−1}``, and the resistive part is the trapezoid ``R T_s (i_{k−1} + i_k)/2``
(local error ``R T_s³ |i''| / 12``, the only error of the sampled model with exact
parameters; docs/model.md derives the angle error it leaves).

The motor's flux (:func:`model_flux`, :func:`flux_error`, :func:`auxiliary_flux`): in rotor
coordinates ``ψ = ψ_f + L_d i_d + j L_q i_q``; the auxiliary (active) flux, whose direction
is the magnet's, ``ψ_a = ψ − L_q i = ψ_f + (L_d − L_q) conj(i)`` rotated by ``i``'s own
angle, is ``ψ_f + (L_d − L_q) i_d − j (L_d − L_q) i_q`` against the rotor-frame current.

The tracking loop (:func:`double_pole_gains`): a phase error ``e`` drives
``θ_{k+1} = θ_k + T_s (ω_k + k_1 e)``, ``ω_{k+1} = ω_k + T_s k_2 e``, the forward-Euler
form of the continuous PLL ``dθ/dt = ω + k_p e``, ``dω/dt = k_i e``. Its error poles are
the roots of ``z² − (2 − T_s k_1) z + 1 − T_s k_1 + T_s² k_2``; the gains put a double
pole at ``z = e^{−ω_bw T_s}``: ``k_1 = 2 ω'``, ``k_2 = ω'²`` with
``ω' = (1 − e^{−ω_bw T_s}) / T_s`` (→ ``k_p = 2 ω_bw``, ``k_i = ω_bw²`` as ``T_s → 0``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numba as nb

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import check_fields
from pmsmlab.plant.transforms import inverse_park, park

__all__ = [
    "ObserverSettings",
    "check_rate",
    "double_pole_gains",
    "auxiliary_flux",
    "flux_error",
    "flux_increment",
    "model_flux",
    "track",
    "wrap",
]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class ObserverSettings:
    """Base of the observers' settings dataclasses: ``__post_init__`` validates each field
    named in ``checks`` (``finite``, ``positive`` or ``non_negative``), errors name the
    field as ``prefix.field``; :meth:`from_mapping` builds one from a table and refuses
    unknown keys."""

    prefix: ClassVar[str] = "observer"
    checks: ClassVar[dict[str, str]] = {}

    def __post_init__(self) -> None:
        check_fields(self, self.prefix, self.checks)

    @classmethod
    def from_mapping(cls, data: dict[str, Any]) -> Any:
        """Settings from a mapping (a TOML table), refusing unknown keys.

        Parameters
        ----------
        data : dict
            Field names to values; missing fields take their defaults.
        """
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ParameterError(
                f"{cls.prefix}.{unknown[0]}", f"unknown key (valid keys: {', '.join(names)})"
            )
        return cls(**data)


def check_rate(field: str, w: float, T_s: float) -> float:
    """Refuse a rate (a bandwidth or a pole, rad/s) at or above the Nyquist rate ``π/T_s``.

    Parameters
    ----------
    field : str
        Field name for the error (``"ortega.w_pll"``).
    w : float
        The rate (rad/s), > 0 (checked by the settings).
    T_s : float
        Sampling period (s).

    Returns
    -------
    float
        ``w``.
    """
    nyquist = math.pi / T_s
    if w >= nyquist:
        raise ParameterError(
            field,
            f"must be below the Nyquist rate pi/T_s = {nyquist:.6g} rad/s "
            f"(T_s = {T_s:g} s), got {w:g} rad/s",
        )
    return w


def double_pole_gains(w: float, T_s: float) -> tuple[float, float]:
    """Gains ``k_1`` (rad/s), ``k_2`` (rad²/s²) of the sampled tracking loop (module
    docstring) with its double pole at ``z = e^{−w T_s}``.

    Parameters
    ----------
    w : float
        Pole (bandwidth) in continuous time (rad/s).
    T_s : float
        Sampling period (s).
    """
    w1 = -math.expm1(-w * T_s) / T_s
    return 2.0 * w1, w1 * w1


@nb.njit(cache=True, inline="always")
def wrap(x: float) -> float:
    """An angle wrapped to ``[−π, π)`` (rad).

    Parameters
    ----------
    x : float
        Angle (rad).
    """
    return x - TWO_PI * math.floor((x + math.pi) / TWO_PI)


@nb.njit(cache=True, inline="always")
def flux_increment(
    i_a0: float,
    i_b0: float,
    i_a: float,
    i_b: float,
    u_a: float,
    u_b: float,
    R: float,
    T_s: float,
) -> tuple[float, float]:
    """The voltage model's flux increment over one period, ``T_s u − R T_s (i_0 + i)/2``
    (V s, αβ).

    Parameters
    ----------
    i_a0, i_b0 : float
        Current sampled at the period's start (A, αβ).
    i_a, i_b : float
        Current sampled at its end (A, αβ).
    u_a, u_b : float
        Voltage applied over the period (V, αβ).
    R : float
        Stator resistance (Ω).
    T_s : float
        Period (s).
    """
    h = 0.5 * R * T_s
    return T_s * u_a - h * (i_a0 + i_a), T_s * u_b - h * (i_b0 + i_b)


@nb.njit(cache=True, inline="always")
def track(
    theta: float, w: float, e: float, k_1: float, k_2: float, T_s: float
) -> tuple[float, float]:
    """One step of the sampled tracking loop (module docstring): the next angle (rad,
    wrapped) and speed (rad/s) for the phase error ``e`` (rad).

    Parameters
    ----------
    theta, w : float
        Angle (rad) and speed (rad/s) at this sample.
    e : float
        Phase error at this sample (rad).
    k_1, k_2 : float
        Gains (rad/s, rad²/s²) of :func:`double_pole_gains`.
    T_s : float
        Period (s).
    """
    return wrap(theta + T_s * (w + k_1 * e)), w + T_s * k_2 * e


def model_flux(
    theta_e: float, i_alpha: float, i_beta: float, psi_f: float, L_d: float, L_q: float
) -> tuple[float, float]:
    """The model's stator flux ``ψ_f + L_d i_d + j L_q i_q`` (V s) in αβ for the αβ current
    with the rotor at ``theta_e`` (a flux observer's start).

    Parameters
    ----------
    theta_e : float
        Electrical angle (rad).
    i_alpha, i_beta : float
        Current (A, αβ).
    psi_f : float
        Magnet flux linkage (V s).
    L_d, L_q : float
        Inductances (H).
    """
    i_d, i_q = park(i_alpha, i_beta, theta_e)
    return inverse_park(psi_f + L_d * i_d, L_q * i_q, theta_e)


def flux_error(
    psi_alpha: float,
    psi_beta: float,
    i_alpha: float,
    i_beta: float,
    theta_e: float,
    psi_f: float,
    L_d: float,
    L_q: float,
) -> tuple[float, float]:
    """A flux estimate's error against the model's flux, ``ψ̂ − (ψ_f + L_d i_d + j L_q
    i_q)`` (V s), in the rotor frame at the true angle ``theta_e``.

    Parameters
    ----------
    psi_alpha, psi_beta : float
        The flux estimate (V s, αβ).
    i_alpha, i_beta : float
        The current it goes with (A, αβ).
    theta_e : float
        True electrical angle (rad).
    psi_f : float
        Magnet flux linkage (V s).
    L_d, L_q : float
        Inductances (H).
    """
    i_d, i_q = park(i_alpha, i_beta, theta_e)
    p_d, p_q = park(psi_alpha, psi_beta, theta_e)
    return p_d - (psi_f + L_d * i_d), p_q - L_q * i_q


def auxiliary_flux(psi_f: float, L_d: float, L_q: float, i_d: float, i_q: float) -> complex:
    """The auxiliary (active) flux ``ψ_a = ψ_f + (L_d − L_q) i_d − j (L_d − L_q) i_q``
    (V s, rotor frame; module docstring).

    Parameters
    ----------
    psi_f : float
        Magnet flux linkage (V s).
    L_d, L_q : float
        Inductances (H).
    i_d, i_q : float
        Current (A, rotor frame).
    """
    return complex(psi_f + (L_d - L_q) * i_d, (L_q - L_d) * i_q)
