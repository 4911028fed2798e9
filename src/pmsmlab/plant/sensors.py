"""Sensors: what the controller sees (docs/model.md, "Sensors").

Sampled once per control period at ``t_k`` (the centre of the zero vector):

- **Encoder**, ``N_lines`` lines in quadrature: the mechanical position counts in steps of
  ``q_θ = 2π / (4 N_lines)`` rad, ``n(k) = floor(θ_m(t_k) / q_θ)`` with ``θ_m = θ_e / n_p``.
  The Park angle is the counted electrical position ``θ̂_e = n_p q_θ n(k)``; the speed is the
  M method, the count difference over one period, ``ω̂_M(k) = q_θ (n(k) − n(k−1)) / T_s``, a
  whole multiple of the speed quantum ``q_θ / T_s = 2π / (4 N_lines T_s)`` (1.53 rad/s at
  1024 lines and 1 kHz).
- **Speed low-pass** (optional, ``τ_ω > 0``): the first-order lag ``1/(1 + s τ_ω)`` sampled
  exactly for a piecewise-constant input, ``ω̂(k) = a ω̂(k−1) + (1 − a) ω̂_M(k)``,
  ``a = exp(−T_s/τ_ω)``.
- **Current sensing** on phases a and b (two sensors, ``i_c = −i_a − i_b``, the usual
  star-connected drive): Gaussian noise ``σ_i n``, then an ADC of ``b`` bits over
  ``±I_range``, quantum ``q_i = 2 I_range / 2^b``, rounding to the nearest code
  (``round(i / q_i)``, zero reads zero) and saturating at the codes
  ``−2^(b−1) … 2^(b−1) − 1``. The dq currents the controller sees are
  ``park(clarke(î_a, î_b, î_c), θ̂_e)``.

A sensor that is switched off passes the true value through. The noise is drawn by the
engine from a seeded generator (:func:`noise`), indexed by the absolute sample number, so
the same seed gives the same run bit for bit, and a run continued from a snapshot sees the
same noise as the uninterrupted one.

The controller's dq voltage is in its measured frame; the modulator turns it into αβ at the
measured angle ``θ̂_e + (N_delay + ½) n_p ω̂ T_s``. :func:`command_in_true_frame` gives the
same αβ voltage as a dq voltage in the plant's frame, which the kernel takes.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from pmsmlab.plant.transforms import clarke, inverse_clarke, inverse_park, park


class SensorRecord(NamedTuple):
    """Sensor settings as the compiled functions take them (see the module docstring).

    ``q_theta = 0`` (no encoder), ``a_w = 0`` (no filter), ``q_i = 0`` (no ADC) switch the
    respective sensor off.
    """

    n_p: float  #: pole pairs
    T_s: float  #: sample period (s)
    q_theta: float  #: encoder step 2π/(4 N_lines) (rad, mechanical)
    a_w: float  #: filter pole exp(−T_s/τ_ω)
    q_i: float  #: ADC quantum (A)
    code_max: float  #: largest positive ADC code 2^(b−1) − 1
    sigma_i: float  #: current noise standard deviation (A)
    advance: float  #: modulator advance in periods, N_delay + 0.5


def make_record(
    n_p: int,
    T_s: float,
    N_lines: int = 0,
    tau_w: float = 0.0,
    adc_bits: int = 0,
    I_range: float = 1.0,
    sigma_i: float = 0.0,
    n_delay: int = 0,
) -> SensorRecord:
    """The compiled record from physical settings.

    Parameters
    ----------
    n_p : int
        Pole pairs.
    T_s : float
        Sample period (s).
    N_lines : int
        Encoder lines (0: ideal position and speed).
    tau_w : float
        Speed low-pass time constant (s); 0: none.
    adc_bits : int
        ADC resolution (bits); 0: no quantization.
    I_range : float
        ADC full scale ``±I_range`` (A).
    sigma_i : float
        Standard deviation of the current noise (A).
    n_delay : int
        Computation delay (periods); sets the modulator's angle advance ``N_delay + ½``.
    """
    q_theta = 2.0 * math.pi / (4.0 * N_lines) if N_lines > 0 else 0.0
    a_w = math.exp(-T_s / tau_w) if tau_w > 0.0 else 0.0
    q_i = 2.0 * I_range / 2.0**adc_bits if adc_bits > 0 else 0.0
    code_max = 2.0 ** (adc_bits - 1) - 1.0 if adc_bits > 0 else 0.0
    return SensorRecord(
        float(n_p), float(T_s), q_theta, a_w, q_i, code_max, float(sigma_i), n_delay + 0.5
    )


def initial_state(rec: SensorRecord, theta_e: float, w_m: float) -> np.ndarray:
    """Sensor memory ``[n(k−1), ω̂(k−1)]`` before the first sample: the count one period
    back along the present speed (as if the drive had been turning steadily) and the filter
    at the present speed.

    Parameters
    ----------
    rec : SensorRecord
        Settings.
    theta_e : float
        Electrical angle at the first sample (rad).
    w_m : float
        Mechanical speed at the first sample (rad/s).
    """
    n_prev = (
        math.floor((theta_e / rec.n_p - w_m * rec.T_s) / rec.q_theta) if rec.q_theta > 0.0 else 0.0
    )
    return np.array([float(n_prev), float(w_m)])


def noise(sigma_i: float, seed: int, k0: int, n: int) -> np.ndarray:
    """Current-sensor noise (A) for samples ``k0 … k0+n−1``, shape (n, 2) (phases a, b).

    Drawn by NumPy's PCG64 from ``seed``, two standard normals per sample in the order of
    the absolute sample index, so a continued run sees the noise of the uninterrupted one.

    Parameters
    ----------
    sigma_i : float
        Standard deviation (A); 0 gives zeros without drawing.
    seed : int
        Generator seed.
    k0, n : int
        First sample index and number of samples.
    """
    if sigma_i == 0.0:
        return np.zeros((n, 2))
    rng = np.random.Generator(np.random.PCG64(seed))
    return sigma_i * rng.standard_normal((k0 + n, 2))[k0:]


@nb.njit(cache=True)
def adc(i: float, q_i: float, code_max: float) -> float:
    """One ADC conversion of the current ``i`` (A): nearest code, saturated (module
    docstring); ``q_i = 0`` passes ``i`` through.

    Parameters
    ----------
    i : float
        Current at the converter input (A), noise included.
    q_i : float
        Quantum (A).
    code_max : float
        Largest positive code ``2^(b−1) − 1``; the most negative is ``−code_max − 1``.
    """
    if q_i == 0.0:
        return i
    code: float = math.floor(i / q_i + 0.5)
    code = min(code_max, max(-code_max - 1.0, code))
    return code * q_i


@nb.njit(cache=True)
def measure(
    i_d: float,
    i_q: float,
    theta_e: float,
    w_m: float,
    n_a: float,
    n_b: float,
    rec: SensorRecord,
    state: np.ndarray,
) -> tuple[float, float, float, float]:
    """The sampled sensor outputs at one instant (module docstring).

    Parameters
    ----------
    i_d, i_q : float
        True dq currents (A).
    theta_e : float
        True electrical angle (rad).
    w_m : float
        True motor-side mechanical speed (rad/s).
    n_a, n_b : float
        Noise on the phase-a and phase-b sensors at this sample (A).
    rec : SensorRecord
        Settings.
    state : numpy.ndarray
        ``[n(k−1), ω̂(k−1)]``, updated in place.

    Returns
    -------
    i_d, i_q, w_m, theta_e : float
        What the controller sees (A, A, rad/s, rad).
    """
    if rec.q_theta > 0.0:
        count = math.floor(theta_e / rec.n_p / rec.q_theta)
        w_raw = (count - state[0]) * rec.q_theta / rec.T_s
        state[0] = count
        th = rec.n_p * rec.q_theta * count
    else:
        w_raw = w_m
        th = theta_e
    if rec.a_w > 0.0:
        w = rec.a_w * state[1] + (1.0 - rec.a_w) * w_raw
    else:
        w = w_raw
    state[1] = w
    i_al, i_be = inverse_park(i_d, i_q, theta_e)
    i_a, i_b, _ = inverse_clarke(i_al, i_be)
    i_a = adc(i_a + n_a, rec.q_i, rec.code_max)
    i_b = adc(i_b + n_b, rec.q_i, rec.code_max)
    m_al, m_be = clarke(i_a, i_b, -i_a - i_b)
    m_d, m_q = park(m_al, m_be, th)
    return m_d, m_q, w, th


@nb.njit(cache=True)
def command_in_true_frame(
    v_d: float,
    v_q: float,
    theta_meas: float,
    w_meas: float,
    theta_e: float,
    w_m: float,
    rec: SensorRecord,
) -> tuple[float, float]:
    """The controller's command (V, in its measured frame) as the dq voltage in the plant's
    frame that the modulator's αβ output equals.

    The modulator turns ``v_dq`` into αβ at ``θ̂_e + (N_delay + ½) n_p ω̂ T_s``; the kernel
    turns its input at ``θ_e + (N_delay + ½) n_p ω_m T_s``. This returns the input that
    gives the kernel the modulator's αβ voltage (a rotation by the angle difference).

    Parameters
    ----------
    v_d, v_q : float
        Controller output (V).
    theta_meas, w_meas : float
        Measured electrical angle (rad) and mechanical speed (rad/s).
    theta_e, w_m : float
        True electrical angle (rad) and mechanical speed (rad/s).
    rec : SensorRecord
        Settings (pole pairs, period, advance).
    """
    k = rec.advance * rec.n_p * rec.T_s
    v_al, v_be = inverse_park(v_d, v_q, theta_meas + k * w_meas)
    return park(v_al, v_be, theta_e + k * w_m)


@nb.njit(cache=True)
def sample(
    x: np.ndarray, k: int, noise: np.ndarray, rec: SensorRecord, state: np.ndarray, out: np.ndarray
) -> tuple[float, float, float, float]:
    """:func:`measure` on the plant's state record, storing the result in ``out[k, :4]``.

    Parameters
    ----------
    x : numpy.ndarray
        The plant state record array (:mod:`pmsmlab.plant.state`; motor side).
    k : int
        Row of this sample in ``noise`` and ``out``.
    noise : numpy.ndarray
        Shape (n, 2): current-sensor noise (A), :func:`noise`.
    rec : SensorRecord
        Settings.
    state : numpy.ndarray
        Sensor memory, updated in place.
    out : numpy.ndarray
        Shape (n, 6): rows ``[i_d, i_q, w_m, theta_e]`` measured, then the command.

    Returns
    -------
    i_d, i_q, w_m, theta_e : float
        What the controller sees (A, A, rad/s, rad).
    """
    s = x[0]
    m_d, m_q, m_w, m_th = measure(
        s["i_d"], s["i_q"], s["theta_e"], s["w_m"], noise[k, 0], noise[k, 1], rec, state
    )
    out[k, 0] = m_d
    out[k, 1] = m_q
    out[k, 2] = m_w
    out[k, 3] = m_th
    return m_d, m_q, m_w, m_th


@nb.njit(cache=True)
def command(
    v_d: float, v_q: float, x: np.ndarray, k: int, rec: SensorRecord, out: np.ndarray
) -> tuple[float, float]:
    """Store the controller's command in ``out[k, 4:6]`` and return it in the plant's frame
    (:func:`command_in_true_frame`, with the measurement in ``out[k]``); a non-finite
    command is returned as it is (the kernel reports it).

    Parameters
    ----------
    v_d, v_q : float
        Controller output (V, measured frame).
    x : numpy.ndarray
        The plant state record array.
    k : int
        Row in ``out``.
    rec : SensorRecord
        Settings.
    out : numpy.ndarray
        As for :func:`sample`.
    """
    out[k, 4] = v_d
    out[k, 5] = v_q
    if not (math.isfinite(v_d) and math.isfinite(v_q)):
        return v_d, v_q
    s = x[0]
    return command_in_true_frame(v_d, v_q, out[k, 3], out[k, 2], s["theta_e"], s["w_m"], rec)


def compiled(
    rec: SensorRecord, state: np.ndarray, x: np.ndarray, noise_: np.ndarray, out: np.ndarray
):
    """:func:`sample` and :func:`command` compiled for these arguments, as callables that
    skip numba's per-call dispatch (typing the records costs microseconds a call, more than
    the work; see :func:`pmsmlab.plant.paths.specialized`). Call them with ints for ``k``
    and floats for the voltages.

    Parameters
    ----------
    rec : SensorRecord
        Settings.
    state : numpy.ndarray
        The sensor memory (:func:`initial_state`).
    x : numpy.ndarray
        The plant state record array.
    noise_ : numpy.ndarray
        The noise samples (:func:`noise`).
    out : numpy.ndarray
        Shape (n, 6), the measurements and commands.
    """
    entries = []
    for fn, args in (
        (sample, (x, 0, noise_, rec, state, out)),
        (command, (0.0, 0.0, x, 0, rec, out)),
    ):
        sig = tuple(nb.typeof(a) for a in args)
        if sig not in fn.overloads:
            fn.compile(sig)
        entries.append(fn.overloads[sig].entry_point)  # type: ignore[attr-defined]
    return tuple(entries)
