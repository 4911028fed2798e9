"""The speed sensor in the linear prediction: the encoder's M method and the speed filter.

The M method measures the mean motor-side speed over the last period,
``ω̂_M(k) = (θ_m(k) − θ_m(k−1))/T_s`` (:mod:`pmsmlab.plant.sensors`), a smooth function of
the previous state, the voltage applied over the period and the load; linearized like the
plant (central differences of the engine's own period map, :class:`PeriodMap`)::

    δω̂_M(k+1) = Ψ_x δx(k) + Ψ_u δw(k) + Ψ_d(ω) δd(k)

Without an encoder the source is the sampled speed itself (``Ψ = `` the speed row of
``Φ, Γ, G_d``). The first-order filter ``ω̂(k) = a ω̂(k−1) + (1 − a) ω̂_M(k)`` makes it one
state ``s``, ``s(k+1) = a s(k) + (1 − a)(Ψ_x δx + Ψ_u δw + Ψ_d δd)`` (``a = 0``: no filter,
``s`` is the M-method speed). The controller then reads ``[δi_d, δi_q, s]`` instead of
``[δi_d, δi_q, δω_m]``. The quantization of position and currents, and the noise, stay
out: they are not linear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pmsmlab.analysis.plant_linear import interconnect
from pmsmlab.control.base import LinearController
from pmsmlab.params import SensorParams


@dataclass(frozen=True)
class SpeedSensorModel:
    """Linear model of the measured speed (module docstring).

    Parameters
    ----------
    plant : PlantModel
        The plant at the operating point.
    a : float
        Filter pole ``exp(−T_s/τ_ω)`` (0: no filter).
    mean : bool
        True: the source is the period's mean speed (encoder, M method); False: the sampled
        speed.
    Psi_x, Psi_u : numpy.ndarray
        The source's derivatives with respect to the plant state and the applied voltage.
    """

    plant: Any
    a: float
    mean: bool
    Psi_x: np.ndarray
    Psi_u: np.ndarray
    _Psi_d: dict = field(default_factory=dict, repr=False, compare=False)

    def Psi_d(self, f: float) -> complex:
        """Load input of the measured speed's source at ``f`` (Hz), per N m (memoized).

        Parameters
        ----------
        f : float
            Frequency (Hz).
        """
        if f not in self._Psi_d:
            if not self.mean:
                self._Psi_d[f] = complex(self.plant.G_d(f)[2])
            else:
                self._Psi_d[f] = _mean_speed_load(self.plant, f)
        return self._Psi_d[f]


def speed_sensor_model(plant, sensors: SensorParams) -> SpeedSensorModel | None:
    """The linear speed-sensor model for ``sensors``, None when the speed is the ideal
    sample (no encoder and no filter).

    Parameters
    ----------
    plant : PlantModel
        The plant at the operating point (:func:`pmsmlab.analysis.linear.linearize_plant`).
    sensors : SensorParams
        Encoder lines (any: the M method) and filter ``τ_ω``.
    """
    if not sensors.N_lines and not sensors.tau_w:
        return None
    a = math.exp(-plant.T_s / sensors.tau_w) if sensors.tau_w else 0.0
    if not sensors.N_lines:
        return SpeedSensorModel(plant, a, False, plant.Phi[2].copy(), plant.Gamma[2].copy())
    fmap, op = plant.fmap, plant.op
    x0, u0 = op.state(), np.array([op.v_d, op.v_q])
    n = x0.size

    def mean(x, u, **load):
        fmap(x, u, op.T_L, **load)
        return fmap.last_mean_speed

    Psi_x = np.zeros(n)
    for j, h in enumerate((1e-4, 1e-4, 1e-4, 1e-4, 1e-6)[:n]):
        e = np.zeros(n)
        e[j] = h
        Psi_x[j] = (mean(x0 + e, u0) - mean(x0 - e, u0)) / (2 * h)
    Psi_u = np.zeros(2)
    for j in range(2):
        e = np.zeros(2)
        e[j] = 1e-3
        Psi_u[j] = (mean(x0, u0 + e) - mean(x0, u0 - e)) / 2e-3
    return SpeedSensorModel(plant, a, True, Psi_x, Psi_u)


def _mean_speed_load(plant, f: float) -> complex:
    op, fmap = plant.op, plant.fmap
    x, u = op.state(), np.array([op.v_d, op.v_q])
    eps = 1e-3 * max(1.0, abs(op.T_L))
    out = []
    for phi in (np.pi / 2, 0.0):  # cos(ωτ), sin(ωτ)
        fmap(x, u, op.T_L, eps, f, phi)
        hi = fmap.last_mean_speed
        fmap(x, u, op.T_L, -eps, f, phi)
        out.append((hi - fmap.last_mean_speed) / (2 * eps))
    return complex(out[0], out[1])


def closed_loop_with_sensor(
    plant, ctrl: LinearController, delay: int, sensor: SpeedSensorModel
) -> tuple[np.ndarray, np.ndarray, int]:
    """The closed loop with the controller reading the measured speed ``s``.

    State ``z = [δx (n_x), controller (n_c), delay line (2N), s]``.

    Parameters
    ----------
    plant : PlantModel
        The plant at the operating point.
    ctrl : LinearController
        The controller's model.
    delay : int
        Computation delay ``N`` (periods).
    sensor : SpeedSensorModel
        The measured speed's model.

    Returns
    -------
    A, B_ref : numpy.ndarray
        The closed loop's matrices (``B_ref`` one column per reference sample).
    i_s : int
        Index of ``s`` in ``z`` (its load input is ``(1 − a) Ψ_d``).
    """
    n_x, n_c, N = plant.Phi.shape[0], ctrl.A.shape[0], int(delay)
    n = n_x + n_c + 2 * N + 1
    i_s = n - 1
    S = np.zeros((3, n))  # the controller's input y = [δi_d, δi_q, s]
    S[0, 0] = S[1, 1] = S[2, i_s] = 1.0
    A, B, W, W_r = interconnect(plant, ctrl, N, S)
    g = 1.0 - sensor.a
    A[i_s, :n_x] = g * sensor.Psi_x
    A[i_s] += g * sensor.Psi_u @ W
    A[i_s, i_s] += sensor.a
    B[i_s] = g * sensor.Psi_u @ W_r
    return A, B, i_s
