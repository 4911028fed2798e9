"""Single-frequency estimation: accuracy against signals whose answer is known."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from pmsmlab.analysis.estimate import (
    SineFit,
    fit_sinusoid,
    frequency_response,
    last_periods,
)
from pmsmlab.errors import ParameterError, PmsmlabError


def _time(fs: float, n: int, t0: float = 0.0) -> np.ndarray:
    return t0 + np.arange(n) / fs


def test_sinusoid_offset_drift_exact_with_non_integer_samples_per_period() -> None:
    fs, f = 1000.0, 7.3  # 136.99 samples per period
    n = round(5 * fs / f)  # five periods, rounded to whole samples
    t = _time(fs, n, t0=0.37)  # absolute time not starting at 0
    amp, phase, offset, slope = 2.5, -1.1, 0.8, -3.0
    t_mid = 0.5 * (t[0] + t[-1])
    y = offset + amp * np.sin(2 * np.pi * f * t + phase) + slope * (t - t_mid)

    fit = fit_sinusoid(t, y, f)

    assert isinstance(fit, SineFit)
    assert fit.amplitude == pytest.approx(amp, abs=1e-9)
    assert fit.phase_rad == pytest.approx(phase, abs=1e-9)
    assert fit.offset == pytest.approx(offset, abs=1e-9)
    assert fit.slope == pytest.approx(slope, abs=1e-9)
    assert abs(fit.phasor - amp * np.exp(1j * phase)) < 1e-9
    assert fit.periods == 5
    assert fit.thd < 1e-9
    assert fit.settling < 1e-9


def test_without_trend_the_drift_is_not_absorbed() -> None:
    fs, f = 1000.0, 7.3
    t = _time(fs, round(5 * fs / f))
    y = np.sin(2 * np.pi * f * t) + 2.0 * (t - t.mean())
    assert fit_sinusoid(t, y, f, trend=False).thd > 0.1
    assert fit_sinusoid(t, y, f, trend=False).slope == 0.0
    assert fit_sinusoid(t, y, f, trend=True).thd < 1e-9


@pytest.mark.parametrize(
    ("signal", "phase"),
    [(np.sin, 0.0), (np.cos, math.pi / 2), (lambda x: -np.sin(x), math.pi)],
)
def test_phase_is_relative_to_sin(signal: Callable[[np.ndarray], np.ndarray], phase: float) -> None:
    fs, f = 2000.0, 13.0
    t = _time(fs, round(3 * fs / f))
    fit = fit_sinusoid(t, signal(2 * np.pi * f * t), f)
    assert fit.amplitude == pytest.approx(1.0, abs=1e-9)
    assert math.remainder(fit.phase_rad - phase, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_thd_of_known_harmonics_is_exact() -> None:
    fs, f = 1000.0, 10.0  # 100 samples per period: sampled harmonics are exactly orthogonal
    t = _time(fs, 800)  # 8 periods
    w = 2 * np.pi * f
    y = 0.3 + 2.0 * np.sin(w * t + 0.3) + 0.5 * np.sin(3 * w * t + 1.1)
    fit = fit_sinusoid(t, y, f, trend=False)
    assert fit.amplitude == pytest.approx(2.0, abs=1e-12)
    assert fit.thd == pytest.approx(0.5 / 2.0, rel=1e-12)

    y5 = y + 0.2 * np.cos(5 * w * t)
    assert fit_sinusoid(t, y5, f, trend=False).thd == pytest.approx(
        math.hypot(0.5, 0.2) / 2.0, rel=1e-12
    )


def test_thd_with_trend_stays_close_over_many_periods() -> None:
    # The trend column is not orthogonal to the harmonic, so it takes a little of it.
    fs, f = 1000.0, 10.0
    t = _time(fs, 2000)  # 20 periods
    w = 2 * np.pi * f
    y = 2.0 * np.sin(w * t) + 0.5 * np.sin(3 * w * t + 1.1)
    assert fit_sinusoid(t, y, f).thd == pytest.approx(0.25, rel=2e-3)


def test_thd_counts_noise() -> None:
    fs, f = 10_000.0, 50.0
    t = _time(fs, 4000)  # 20 periods
    rng = np.random.default_rng(1)
    sigma = 0.05
    y = np.sin(2 * np.pi * f * t) + sigma * rng.standard_normal(t.size)
    fit = fit_sinusoid(t, y, f)
    assert fit.thd == pytest.approx(sigma / (1 / math.sqrt(2)), rel=0.05)
    assert fit.amplitude == pytest.approx(1.0, abs=5 * sigma / math.sqrt(t.size / 2))


def test_settling_of_decaying_envelope_matches_orthogonal_projection() -> None:
    # y = A (1 + b e^{-t/τ}) sin(ωt). With integer samples per period and no trend column,
    # sin, cos and 1 are orthogonal over whole periods, so the phasor of any whole-period
    # window is (2/N) Σ y (sin + j cos): an independent way to compute the expected value.
    fs, f, tau = 1000.0, 20.0, 0.1
    spp = 50
    t = _time(fs, 6 * spp, t0=0.05)  # 6 periods
    w = 2 * np.pi * f
    y = 1.5 * (1 + 0.8 * np.exp(-t / tau)) * np.sin(w * t)

    def projection(sl: slice) -> complex:
        ts, ys = t[sl], y[sl]
        a = 2 / ts.size * np.sum(ys * np.sin(w * ts))
        b = 2 / ts.size * np.sum(ys * np.cos(w * ts))
        return complex(a, b)

    p = projection(slice(None))
    p1, p2 = projection(slice(0, 3 * spp)), projection(slice(3 * spp, None))
    fit = fit_sinusoid(t, y, f, trend=False)
    assert abs(fit.phasor - p) < 1e-12
    assert abs(fit.phasor_first_half - p1) < 1e-12
    assert abs(fit.phasor_second_half - p2) < 1e-12
    assert fit.settling == pytest.approx(abs(p1 - p2) / abs(p), rel=1e-9)
    assert fit.settling > 0.1


def test_settling_of_first_order_transient_decays_with_its_time_constant() -> None:
    # First-order lag 1/(1 + sτ) driven by sin(ωt) from rest: steady sinusoid plus
    # K e^{-t/τ}. The steady part cancels exactly in P1 − P2, so moving the window by whole
    # periods Δ scales |P1 − P2| by exactly e^{-Δ/τ}.
    fs, f, tau = 1000.0, 5.0, 0.1
    spp = 200
    t = _time(fs, 4000)
    w = 2 * np.pi * f
    gain, phase = 1 / math.hypot(1, w * tau), -math.atan(w * tau)
    y = gain * np.sin(w * t + phase) - gain * math.sin(phase) * np.exp(-t / tau)
    assert abs(y[0]) < 1e-12

    def fit_at(periods_in: int) -> SineFit:
        sl = slice(periods_in * spp, (periods_in + 4) * spp)
        return fit_sinusoid(t[sl], y[sl], f)

    early, later = fit_at(1), fit_at(2)
    spread_early = abs(early.phasor_first_half - early.phasor_second_half)
    spread_later = abs(later.phasor_first_half - later.phasor_second_half)
    assert spread_later / spread_early == pytest.approx(math.exp(-1 / (f * tau)), rel=1e-6)
    assert early.settling > 1e-3
    assert later.settling < early.settling

    settled = fit_at(15)  # 3 s = 30 τ in
    assert settled.settling < 1e-9
    assert settled.amplitude == pytest.approx(gain, rel=1e-9)
    assert settled.phase_rad == pytest.approx(phase, abs=1e-9)


def test_fewer_than_two_periods_uses_plain_halves() -> None:
    fs, f = 1000.0, 10.0
    t = _time(fs, 150)  # 1.5 periods
    fit = fit_sinusoid(t, 3.0 * np.sin(2 * np.pi * f * t + 0.2), f)
    assert fit.periods == 1
    assert fit.amplitude == pytest.approx(3.0, abs=1e-9)
    assert fit.settling < 1e-9


def test_frequency_response_is_the_phasor_ratio() -> None:
    fs, f = 1000.0, 7.3
    t = _time(fs, round(6 * fs / f), t0=1.0)
    w = 2 * np.pi * f
    u = 0.97 * np.sin(w * t + 0.4) + 5.0  # input off its nominal amplitude, with an offset
    y = 3.0 * np.sin(w * t + 0.4 - 2.0) + 10.0 + 0.5 * t
    gain, phase, quality = frequency_response(t, u, y, f)
    assert gain == pytest.approx(3.0 / 0.97, rel=1e-9)
    assert phase == pytest.approx(-2.0, abs=1e-9)
    assert quality.settling < 1e-9
    assert quality.thd_input < 1e-9 and quality.thd_output < 1e-9
    summary = quality.as_dict()
    assert summary["output"]["amplitude"] == pytest.approx(3.0, abs=1e-9)


def test_ratio_settling_ignores_an_input_whose_amplitude_drifts() -> None:
    fs, f = 1000.0, 10.0
    t = _time(fs, 1000)
    u = (1.0 + 0.5 * t) * np.sin(2 * np.pi * f * t)  # growing input
    y = -2.0 * u
    gain, phase, quality = frequency_response(t, u, y, f)
    assert quality.input_fit.settling > 0.1
    assert quality.settling < 1e-9
    assert gain == pytest.approx(2.0, rel=1e-9)
    assert abs(math.remainder(phase - math.pi, 2 * math.pi)) < 1e-9


def test_frequency_response_refuses_an_input_without_the_frequency() -> None:
    t = _time(1000.0, 500)
    with pytest.raises(ParameterError, match="no component") as info:
        frequency_response(t, np.zeros_like(t), np.sin(2 * np.pi * 10 * t), 10.0)
    assert info.value.field == "u"


def test_one_period_rounded_to_whole_samples_is_accepted() -> None:
    fs, f = 1000.0, 7.3
    n = round(fs / f)  # 137 samples: 1.0001 periods; 136 would be 0.9928
    t = _time(fs, n)
    assert fit_sinusoid(t, np.sin(2 * np.pi * f * t), f).periods == 1
    t_short = _time(fs, round(fs / f) - 2)
    with pytest.raises(ParameterError, match="at least one whole period"):
        fit_sinusoid(t_short, np.sin(2 * np.pi * f * t_short), f)


@pytest.mark.parametrize("f", [0.0, -1.0, math.nan, math.inf])
def test_refuses_non_positive_frequency(f: float) -> None:
    t = _time(1000.0, 1000)
    with pytest.raises(ParameterError) as info:
        fit_sinusoid(t, np.sin(t), f)
    assert info.value.field == "f"


@pytest.mark.parametrize("f", [500.0, 600.0])
def test_refuses_frequency_at_or_above_nyquist(f: float) -> None:
    t = _time(1000.0, 1000)
    with pytest.raises(ParameterError, match="at or above half the sample rate") as info:
        fit_sinusoid(t, np.sin(t), f)
    assert "cannot resolve it" in str(info.value)
    assert isinstance(info.value, PmsmlabError)


def test_just_below_nyquist_is_accepted() -> None:
    fs = 1000.0
    t = _time(fs, 1000)
    f = 499.0
    y = np.sin(2 * np.pi * f * t + 0.5)
    fit = fit_sinusoid(t, y, f)
    assert fit.amplitude == pytest.approx(1.0, abs=1e-6)


def test_refuses_mismatched_lengths() -> None:
    t = _time(1000.0, 1000)
    with pytest.raises(ParameterError) as info:
        fit_sinusoid(t, np.zeros(999), 10.0)
    assert info.value.field == "y"
    with pytest.raises(ParameterError) as info:
        frequency_response(t, np.zeros(999), np.zeros(1000), 10.0)
    assert info.value.field == "u"


def test_refuses_non_uniform_sampling_and_non_finite_data() -> None:
    t = _time(1000.0, 1000)
    t_bad = t.copy()
    t_bad[500:] += 1e-4
    with pytest.raises(ParameterError, match="uniformly sampled"):
        fit_sinusoid(t_bad, np.zeros_like(t), 10.0)
    y = np.sin(2 * np.pi * 10 * t)
    y[3] = np.nan
    with pytest.raises(ParameterError, match="NaN"):
        fit_sinusoid(t, y, 10.0)


def test_last_periods_selects_whole_periods_at_the_end() -> None:
    fs, f = 1000.0, 7.3
    t = _time(fs, 3000)
    s = last_periods(t, f, 4)
    assert s.stop == 3000
    assert s.stop - s.start == round(4 * fs / f)
    y = np.sin(2 * np.pi * f * t) + np.exp(-t / 0.05)
    assert fit_sinusoid(t[s], y[s], f).periods == 4
    with pytest.raises(ParameterError):
        last_periods(t, f, 0)
    with pytest.raises(ParameterError):
        last_periods(t, f, 100)
