"""Matched-filter deflection against closed forms (Kay, Fundamentals of Statistical Signal
Processing II, 1998, ch. 4: d² = sᵀC⁻¹s for a known signal in Gaussian noise)."""

import numpy as np
import pytest
from scipy.signal import lfilter

from rotor_sim.dsp.detectability import (
    deflection_spectrum,
    matched_filter_deflection,
    required_deflection,
)
from rotor_sim.dsp.errors import SignalError

N = 2**15


def _mean_deflection(response: np.ndarray, draw, calls: int) -> float:
    """d² averaged over ``calls`` estimates, each from 8 fresh background records: what
    stays is the estimator's bias (one estimate scatters ±10 %, SMOOTHING_BINS)."""
    return float(np.mean([matched_filter_deflection(response, [draw() for _ in range(8)])[0]
                          for _ in range(calls)]))


def test_sine_in_white_noise_gives_its_energy_over_the_noise_variance():
    # d² = sᵀs/σ² = N·A²/(2σ²) for a sine of amplitude A in white noise of variance σ².
    rng = np.random.default_rng(3)
    sigma, amplitude = 2.0, 0.05
    response = amplitude * np.sin(2 * np.pi * 0.0371 * np.arange(N))
    expected = N * amplitude**2 / (2 * sigma**2)  # 10.24
    mean = _mean_deflection(response, lambda: sigma * rng.standard_normal(N), 10)
    assert mean == pytest.approx(expected, rel=0.06)


def test_a_sines_deflection_sits_at_its_frequency():
    # Hann-windowed, a sine's energy lies within ±2 bins of its frequency (the window's
    # main lobe) and nowhere else; the spectrum sums to the deflection.
    rng = np.random.default_rng(4)
    response = 0.05 * np.sin(2 * np.pi * 0.0371 * np.arange(N))
    backgrounds = [2.0 * rng.standard_normal(N) for _ in range(8)]
    spectrum = deflection_spectrum(response, backgrounds)[0]
    line = round(0.0371 * N)
    assert spectrum[line - 2: line + 3].sum() / spectrum.sum() > 0.999
    assert spectrum.sum() == pytest.approx(matched_filter_deflection(response, backgrounds)[0])


def test_impact_train_in_coloured_noise_matches_the_exact_quadratic_form():
    # AR(1) background x_t = a·x_{t-1} + e_t: C⁻¹ = LᵀL/σ_e² with e = Lx, so
    # sᵀC⁻¹s = [(1 − a²)·s_0² + Σ (s_t − a·s_{t-1})²] / σ_e² exactly. The background's
    # spectrum spans (1 + a)²/(1 − a)² = 26 dB; the response is a bearing-like train of
    # decaying 0.2 fs ringing every 397 samples.
    rng = np.random.default_rng(5)
    a = 0.9
    since = np.arange(N) % 397
    response = 0.18 * np.exp(-since / 25.0) * np.sin(2 * np.pi * 0.2 * since)
    exact = (1 - a**2) * response[0] ** 2 + np.sum((response[1:] - a * response[:-1]) ** 2)
    assert exact == pytest.approx(21.05, rel=0.01)  # neither trivial nor hopeless
    mean = _mean_deflection(response, lambda: lfilter([1.0], [1.0, -a], rng.standard_normal(N)),
                            4)
    assert mean == pytest.approx(exact, rel=0.06)


def test_channels_are_judged_apart_and_a_silent_channel_gives_zero():
    rng = np.random.default_rng(8)
    background = rng.standard_normal((N, 2))
    response = np.zeros((N, 2))
    response[:, 0] = 0.05 * np.sin(2 * np.pi * 0.01 * np.arange(N))
    d2 = matched_filter_deflection(response, background)
    assert d2[0] > 10.0  # N·A²/2 = 41, less the one-record scatter
    assert d2[1] == 0.0


def test_required_deflection_is_the_normal_quantile_gap():
    # Q⁻¹(1e-3) = 3.0902 (normal table), Q⁻¹(0.5) = 0: d² = 9.549.
    assert required_deflection() == pytest.approx(9.549, abs=0.002)
    # P_D = 0.9 adds Q⁻¹(0.1) = 1.2816: (3.0902 + 1.2816)² = 19.11.
    assert required_deflection(1e-3, 0.9) == pytest.approx(19.11, abs=0.01)


def test_bad_arguments_name_what_is_wrong():
    with pytest.raises(SignalError, match="same shape"):
        matched_filter_deflection(np.ones(100), [np.ones(100), np.ones(200)])
    with pytest.raises(SignalError, match="at least one record"):
        matched_filter_deflection(np.ones(100), [])
    with pytest.raises(SignalError, match="smoothing_bins = 40"):
        matched_filter_deflection(np.ones(100), np.ones(100), smoothing_bins=40)
    with pytest.raises(SignalError, match="false_alarm = 0"):
        required_deflection(0.0)
