"""Single-frequency estimation on uniformly sampled records (sinestream analysis).

A sinestream measurement excites the system at one frequency at a time, waits for the
response to settle and then extracts the component at the excitation frequency from a window
of whole periods. This module does the extraction: a linear least-squares fit of

    y(t) ≈ a sin(2π f t) + b cos(2π f t) + c + d (t − t_mid)

over the window, where the last term (optional) absorbs a slow linear drift, e.g. a speed that
is still creeping towards its operating point. With y ≈ c + A sin(2π f t + φ) the coefficients
are a = A cos φ and b = A sin φ, so the phasor is A e^{jφ} = a + j b. The phase is measured
against sin(2π f t) with the absolute time t of the samples, so fits of two signals sampled on
the same time base can be compared directly (:func:`frequency_response`).

Because the fit is a least-squares projection and not a DFT bin, the number of samples per
period need not be an integer: a pure sinusoid plus offset plus linear drift is recovered
exactly (to rounding) from any window. Harmonics and noise are orthogonal to the fundamental
only over whole periods, so the window should span whole periods of f; the fit does not trim
it. :func:`last_periods` picks such a window from the end of a record.

Two quality figures come with every fit:

``thd``
    RMS of the fit residual over the RMS of the fundamental. The residual is everything the
    model does not explain, so this counts harmonics *and* noise, switching ripple and any
    transient that is not a straight line: it is a total-distortion-plus-noise figure, not
    a harmonic distortion in the strict sense.
``settling``
    |P₁ − P₂| / |P| with P₁ and P₂ the phasors fitted on the first and the second half of the
    window (each on its own whole periods) and P the phasor of the whole window. A steady
    response gives ~0; a response that is still settling gives roughly the relative change of
    the phasor across the window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pmsmlab.errors import ParameterError

__all__ = [
    "ResponseQuality",
    "SineFit",
    "fit_sinusoid",
    "frequency_response",
    "last_periods",
]

#: Relative tolerance on the sample intervals for a record to count as uniformly sampled.
UNIFORM_RTOL = 1e-6

#: Fewest samples accepted: each half of the window must still over-determine the 4-term fit.
MIN_SAMPLES = 10


@dataclass(frozen=True)
class SineFit:
    """The component of a sampled signal at one frequency.

    The fitted model is ``y ≈ offset + amplitude * sin(2π f t + phase_rad)
    + slope * (t − t_mid)`` with t_mid the middle of the window.

    Attributes
    ----------
    frequency_hz : float
        The frequency f that was fitted, Hz.
    amplitude : float
        Amplitude (peak, not RMS) of the fundamental, in the units of y.
    phase_rad : float
        Phase of the fundamental relative to sin(2π f t), rad, in (−π, π].
    offset : float
        Mean level of y at the middle of the window, in the units of y.
    slope : float
        Fitted linear drift, units of y per second (0.0 when the fit had no trend term).
    phasor : complex
        ``amplitude * exp(1j * phase_rad)``, in the units of y.
    thd : float
        RMS of the fit residual divided by the RMS of the fundamental (amplitude/√2),
        dimensionless. Every non-fundamental content counts: harmonics, noise, ripple and any
        transient the offset and trend terms do not absorb. ``inf`` if the amplitude is 0.
    settling : float
        |P₁ − P₂| / |P|, dimensionless, with P₁, P₂ the phasors of the first and second half
        of the window (each fitted on its own whole periods) and P that of the whole window.
        ``inf`` if the amplitude is 0.
    periods : int
        Number of whole periods of f in the window.
    phasor_first_half : complex
        P₁, in the units of y.
    phasor_second_half : complex
        P₂, in the units of y.
    """

    frequency_hz: float
    amplitude: float
    phase_rad: float
    offset: float
    slope: float
    phasor: complex
    thd: float
    settling: float
    periods: int
    phasor_first_half: complex
    phasor_second_half: complex

    def as_dict(self) -> dict[str, float]:
        """Return the real-valued fields as a JSON-able dict (the phasors are left out).

        Returns
        -------
        dict of str to float
            ``frequency_hz``, ``amplitude``, ``phase_rad``, ``offset``, ``slope``, ``thd``,
            ``settling`` and ``periods``.
        """
        return {
            "frequency_hz": self.frequency_hz,
            "amplitude": self.amplitude,
            "phase_rad": self.phase_rad,
            "offset": self.offset,
            "slope": self.slope,
            "thd": self.thd,
            "settling": self.settling,
            "periods": self.periods,
        }


@dataclass(frozen=True)
class ResponseQuality:
    """How far a measured frequency-response point can be trusted.

    Attributes
    ----------
    input_fit : SineFit
        The fit of the input u.
    output_fit : SineFit
        The fit of the output y.
    settling : float
        |H₁ − H₂| / |H|, dimensionless, with H = Y/U the ratio of the output to the input
        phasor over the whole window and H₁, H₂ the same ratio over its two halves. Unlike
        the settling of either signal alone, this is insensitive to an input whose own
        amplitude drifts.
    """

    input_fit: SineFit
    output_fit: SineFit
    settling: float

    @property
    def thd_input(self) -> float:
        """Distortion-plus-noise of the input, dimensionless (see :attr:`SineFit.thd`)."""
        return self.input_fit.thd

    @property
    def thd_output(self) -> float:
        """Distortion-plus-noise of the output, dimensionless (see :attr:`SineFit.thd`)."""
        return self.output_fit.thd

    def as_dict(self) -> dict[str, Any]:
        """Return a JSON-able summary.

        Returns
        -------
        dict
            ``settling``, ``thd_input``, ``thd_output`` and the two fits under ``input`` and
            ``output`` (see :meth:`SineFit.as_dict`).
        """
        return {
            "settling": self.settling,
            "thd_input": self.thd_input,
            "thd_output": self.thd_output,
            "input": self.input_fit.as_dict(),
            "output": self.output_fit.as_dict(),
        }


@dataclass(frozen=True)
class _Window:
    """A validated, uniformly sampled time base and the frequency fitted on it."""

    t: NDArray[np.float64]
    dt: float
    f: float
    periods: int


def _check_frequency(f: float, dt: float) -> float:
    try:
        f = float(f)
    except (TypeError, ValueError):
        raise ParameterError("f", f"must be a number of Hz, got {f!r}") from None
    if not math.isfinite(f) or f <= 0.0:
        raise ParameterError("f", f"must be > 0 Hz, got {f!r}")
    fs = 1.0 / dt
    if f >= 0.5 * fs:
        raise ParameterError(
            "f",
            f"{f:g} Hz is at or above half the sample rate ({0.5 * fs:g} Hz for samples "
            f"every {dt:g} s): a sampled measurement cannot resolve it",
        )
    return f


def _check_time(t: ArrayLike) -> tuple[NDArray[np.float64], float]:
    t_arr = np.asarray(t, dtype=float)
    if t_arr.ndim != 1:
        raise ParameterError("t", f"must be one-dimensional, got shape {t_arr.shape}")
    if t_arr.size < MIN_SAMPLES:
        raise ParameterError("t", f"needs at least {MIN_SAMPLES} samples, got {t_arr.size}")
    if not np.all(np.isfinite(t_arr)):
        raise ParameterError("t", "contains NaN or infinite values")
    dt = float(t_arr[-1] - t_arr[0]) / (t_arr.size - 1)
    if not dt > 0.0:
        raise ParameterError("t", "must be strictly increasing")
    steps = np.diff(t_arr)
    if float(np.max(np.abs(steps - dt))) > UNIFORM_RTOL * dt:
        raise ParameterError(
            "t",
            f"must be uniformly sampled: sample intervals range from {float(steps.min()):g} s "
            f"to {float(steps.max()):g} s",
        )
    return t_arr, dt


def _check_signal(name: str, y: ArrayLike, n: int) -> NDArray[np.float64]:
    y_arr = np.asarray(y, dtype=float)
    if y_arr.ndim != 1 or y_arr.size != n:
        raise ParameterError(
            name, f"must have one sample per time sample ({n}), got shape {y_arr.shape}"
        )
    if not np.all(np.isfinite(y_arr)):
        raise ParameterError(name, "contains NaN or infinite values")
    return y_arr


def _window(t: ArrayLike, f: float) -> _Window:
    t_arr, dt = _check_time(t)
    f = _check_frequency(f, dt)
    span = t_arr.size * dt  # each sample stands for one interval
    # Tolerate half a sample: a window of whole periods rounded to whole samples may fall
    # short of the exact length by up to dt/2.
    periods = math.floor((span + 0.5 * dt) * f)
    if periods < 1:
        raise ParameterError(
            "t",
            f"the window ({t_arr.size} samples, {span:g} s) holds {span * f:.3g} periods of "
            f"{f:g} Hz: at least one whole period ({1.0 / f:g} s) is needed",
        )
    return _Window(t=t_arr, dt=dt, f=f, periods=periods)


def _lstsq(
    t: NDArray[np.float64], y: NDArray[np.float64], f: float, trend: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Fit [sin, cos, 1, (t − t_mid)/half_span]; return coefficients, residual, half_span."""
    arg = (2.0 * math.pi * f) * t
    columns = [np.sin(arg), np.cos(arg), np.ones_like(t)]
    half_span = 0.5 * float(t[-1] - t[0])
    if trend:
        # Scaled to [-1, 1] so the columns have comparable norms (well-conditioned).
        columns.append((t - 0.5 * float(t[0] + t[-1])) / half_span)
    design = np.column_stack(columns)
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    return coef, y - design @ coef, half_span


def _phasor(t: NDArray[np.float64], y: NDArray[np.float64], f: float, trend: bool) -> complex:
    coef, _, _ = _lstsq(t, y, f, trend)
    return complex(coef[0], coef[1])


def _halves(w: _Window) -> tuple[slice, slice]:
    """The first and the second half of the window, each on its own whole periods."""
    n = w.t.size
    if w.periods >= 2:
        m = round((w.periods // 2) / (w.f * w.dt))
    else:
        m = n // 2
    if m < MIN_SAMPLES // 2:  # too few samples per half for whole periods: plain halves
        m = n // 2
    return slice(0, m), slice(n - m, n)


def _relative_change(p1: complex, p2: complex, p: complex) -> float:
    return abs(p1 - p2) / abs(p) if p != 0 else math.inf


def _fit(w: _Window, y: NDArray[np.float64], trend: bool) -> SineFit:
    coef, residual, half_span = _lstsq(w.t, y, w.f, trend)
    phasor = complex(coef[0], coef[1])
    amplitude = abs(phasor)
    rms_residual = math.sqrt(float(np.mean(residual**2)))
    thd = rms_residual / (amplitude / math.sqrt(2.0)) if amplitude > 0 else math.inf
    first, second = _halves(w)
    p1 = _phasor(w.t[first], y[first], w.f, trend)
    p2 = _phasor(w.t[second], y[second], w.f, trend)
    return SineFit(
        frequency_hz=w.f,
        amplitude=amplitude,
        phase_rad=math.atan2(phasor.imag, phasor.real),
        offset=float(coef[2]),
        slope=float(coef[3]) / half_span if trend else 0.0,
        phasor=phasor,
        thd=thd,
        settling=_relative_change(p1, p2, phasor),
        periods=w.periods,
        phasor_first_half=p1,
        phasor_second_half=p2,
    )


def fit_sinusoid(t: ArrayLike, y: ArrayLike, f: float, trend: bool = True) -> SineFit:
    """Fit the component of ``y`` at frequency ``f`` by linear least squares.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, uniformly spaced (relative tolerance :data:`UNIFORM_RTOL`). The
        window should span whole periods of ``f``; the number of samples per period need
        not be an integer.
    y : array_like, shape (n,)
        Samples, any unit.
    f : float
        Frequency to extract, Hz, 0 < f < half the sample rate.
    trend : bool, optional
        Fit a linear drift ``slope * (t − t_mid)`` besides the offset (default True).

    Returns
    -------
    SineFit
        Amplitude, phase relative to sin(2π f t), offset, slope, phasor and the quality
        figures ``thd`` (all non-fundamental content over the fundamental, RMS) and
        ``settling`` (relative phasor change between the two halves of the window).

    Raises
    ------
    ParameterError
        If ``f`` <= 0, ``f`` is at or above half the sample rate, the window holds fewer
        than one whole period, ``t`` and ``y`` differ in length, ``t`` is not uniformly
        sampled or either contains NaN/inf.
    """
    w = _window(t, f)
    return _fit(w, _check_signal("y", y, w.t.size), trend)


def frequency_response(
    t: ArrayLike, u: ArrayLike, y: ArrayLike, f: float, trend: bool = True
) -> tuple[float, float, ResponseQuality]:
    """Measure one point of the frequency response from y/u, both sampled at ``t``.

    For when the input is measured too (e.g. a reference or an applied torque): the point is
    the ratio of the output to the input phasor, so an input whose amplitude or phase is not
    exactly the commanded one does not bias it.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, uniformly spaced, whole periods of ``f``.
    u : array_like, shape (n,)
        Input samples, any unit.
    y : array_like, shape (n,)
        Output samples, any unit.
    f : float
        Frequency of the point, Hz, 0 < f < half the sample rate.
    trend : bool, optional
        Fit a linear drift in both signals (default True).

    Returns
    -------
    gain : float
        |Y/U|, units of y per unit of u.
    phase_rad : float
        arg(Y/U), rad, wrapped to (−π, π] (unwrap along a sweep if needed).
    quality : ResponseQuality
        Both fits and the settling of the ratio.

    Raises
    ------
    ParameterError
        As :func:`fit_sinusoid`, and if ``u`` has no component at ``f``.
    """
    w = _window(t, f)
    fit_u = _fit(w, _check_signal("u", u, w.t.size), trend)
    fit_y = _fit(w, _check_signal("y", y, w.t.size), trend)
    if fit_u.amplitude == 0.0:
        raise ParameterError("u", f"has no component at {w.f:g} Hz: the ratio y/u is undefined")
    h = fit_y.phasor / fit_u.phasor
    if fit_u.phasor_first_half != 0 and fit_u.phasor_second_half != 0:
        h1 = fit_y.phasor_first_half / fit_u.phasor_first_half
        h2 = fit_y.phasor_second_half / fit_u.phasor_second_half
        settling = _relative_change(h1, h2, h)
    else:
        settling = math.inf
    quality = ResponseQuality(input_fit=fit_u, output_fit=fit_y, settling=settling)
    return abs(h), math.atan2(h.imag, h.real), quality


def last_periods(t: ArrayLike, f: float, periods: int) -> slice:
    """Select the last ``periods`` whole periods of ``f`` in a uniformly sampled record.

    The typical sinestream use: discard the settling periods at the start of a record and
    analyse the end, ``fit_sinusoid(t[s], y[s], f)`` with ``s = last_periods(t, f, 5)``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, uniformly spaced.
    f : float
        Frequency, Hz.
    periods : int
        Number of whole periods wanted, >= 1.

    Returns
    -------
    slice
        The last ``round(periods / (f dt))`` samples.

    Raises
    ------
    ParameterError
        If ``periods`` < 1, the record is shorter than ``periods`` periods, or ``t``/``f``
        are invalid as in :func:`fit_sinusoid`.
    """
    if isinstance(periods, bool) or not isinstance(periods, int | np.integer) or periods < 1:
        raise ParameterError("periods", f"must be an integer >= 1, got {periods!r}")
    t_arr, dt = _check_time(t)
    f = _check_frequency(f, dt)
    m = round(int(periods) / (f * dt))
    if m > t_arr.size:
        raise ParameterError(
            "periods",
            f"{periods} periods of {f:g} Hz need {m} samples, the record has {t_arr.size}",
        )
    return slice(t_arr.size - m, t_arr.size)
