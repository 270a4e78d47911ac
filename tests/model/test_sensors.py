"""Accelerometer, DAQ anti-alias decimation and tachometer models."""

import itertools

import numpy as np
import pytest
from scipy.signal import freqz, welch

from rotor_sim.model.faults import FaultError
from rotor_sim.model.sensors import (
    Accelerometer,
    AccelerometerChannel,
    Daq,
    SymmetricFir,
    Tachometer,
    TachometerChannel,
    anti_alias_fir,
    fir_decimate,
    pulse_train,
    resonance_sos,
    sos_filter,
)

FS_IN = 102400.0
QUIET = Accelerometer(noise_density=0.0, resonance_hz=None)


def tone(f_hz: float, amp: float, n: int, fs: float = FS_IN) -> np.ndarray:
    return amp * np.sin(2 * np.pi * f_hz * np.arange(n) / fs)


def amplitude_at(y: np.ndarray, f_hz: float, fs: float) -> float:
    """Amplitude of a tone at f_hz by projection (the tone is bin-centred in the tests)."""
    t = np.arange(y.size) / fs
    return 2 * abs(np.mean(y * np.exp(-2j * np.pi * f_hz * t)))


@pytest.mark.parametrize("fs_out", [25600.0, 51200.0])
def test_noise_density_matches_the_setting(fs_out):
    # One-sided PSD of white noise of density D is D² (definition of (m/s²)/√Hz); Welch on
    # 2^17 samples estimates it to about 1 %; allow 5 %.
    ch = AccelerometerChannel(Accelerometer(noise_density=2e-3), Daq(output_rate_hz=fs_out),
                              FS_IN, seed=11)
    y = ch.process(np.zeros(int(FS_IN / fs_out) * (1 << 17)))
    f, p = welch(y, fs=fs_out, nperseg=2048)
    band = (f > 50) & (f < 0.4 * fs_out)
    assert np.sqrt(np.mean(p[band])) == pytest.approx(2e-3, rel=0.05)


@pytest.mark.parametrize("fs_out", [25600.0, 51200.0])
def test_tone_in_band_is_kept_and_aliases_are_rejected(fs_out):
    # Pass band to 0.45·fs_out: a tone keeps its amplitude (< 0.01 dB). A tone at
    # 0.75·fs_out would alias to 0.25·fs_out: it must be attenuated by > 80 dB (the filter
    # is designed for 100 dB, Kaiser window: scipy.signal.kaiserord).
    daq = Daq(output_rate_hz=fs_out, adc_bits=32)  # quantisation well below -100 dB
    n = 1 << 16
    f_in = 0.3 * fs_out
    ch = AccelerometerChannel(QUIET, daq, FS_IN, seed=0)
    y = ch.process(tone(f_in, 10.0, n))[200:]
    assert amplitude_at(y, f_in, fs_out) == pytest.approx(10.0, rel=1e-3)
    ch = AccelerometerChannel(QUIET, daq, FS_IN, seed=0)
    y = ch.process(tone(0.75 * fs_out, 10.0, n))[200:]
    assert amplitude_at(y, 0.25 * fs_out, fs_out) < 10.0 * 10 ** (-80 / 20)
    w, h = freqz(ch.taps, worN=1 << 15, fs=FS_IN)
    assert 20 * np.log10(np.abs(h[w >= 0.55 * fs_out]).max()) < -90


@pytest.mark.parametrize(("fs_in", "fs_out"), [(51200.0, 25600.0), (FS_IN, 25600.0),
                                              (76800.0, 25600.0)])
def test_paired_fir_equals_the_plain_convolution(fs_in, fs_out):
    # The decimator sums symmetric pairs and drops zero taps; the result is the plain FIR
    # y[k] = Σ_j h_j·x[kR + m − 1 − j] (numpy.convolve) to rounding. For R = 2 the filter is a
    # half-band (cutoff fs_in/4): about a quarter of the taps' products remain.
    taps = anti_alias_fir(Daq(output_rate_hz=fs_out), fs_in)
    fir = SymmetricFir.from_taps(taps)
    factor = round(fs_in / fs_out)
    x = np.random.default_rng(3).standard_normal(5000)
    y, skip = fir_decimate(x, fir.centre, fir.offsets, fir.pairs, np.zeros(taps.size - 1),
                           factor, 0)
    plain = np.convolve(np.concatenate([np.zeros(taps.size - 1), x]), taps, "valid")[::factor]
    assert np.max(np.abs(y - plain)) < 1e-12 * np.max(np.abs(plain))
    assert skip == (-x.size) % factor
    if factor == 2:
        assert fir.offsets.size <= (taps.size + 3) // 4
    with pytest.raises(ValueError, match="odd-length symmetric"):
        SymmetricFir.from_taps(np.array([1.0, 2.0, 3.0]))


def test_blockwise_equals_one_shot():
    # A DAQ is a stream: block boundaries must not show. Uneven blocks, noise, resonance.
    sensor = Accelerometer()
    x = tone(1234.5, 3.0, 40000) + tone(31000.0, 1.0, 40000)
    one = AccelerometerChannel(sensor, Daq(), FS_IN, seed=5).process(x)
    ch = AccelerometerChannel(sensor, Daq(), FS_IN, seed=5)
    cuts = [0, 1, 7, 1000, 1003, 25000, 40000]
    parts = [ch.process(x[a:b]) for a, b in itertools.pairwise(cuts)]
    assert np.concatenate(parts).tobytes() == one.tobytes()


def test_range_clipping_and_adc_resolution():
    sensor = Accelerometer(noise_density=0.0, resonance_hz=None, range_ms2=100.0)
    ch = AccelerometerChannel(sensor, Daq(adc_bits=12), FS_IN, seed=0)
    y = ch.process(np.full(4000, 500.0))
    # Saturated at the range; 12 bits over ±5 V at 10.2 mV/(m/s²): steps of 0.2394 m/s².
    lsb = 2 * 5.0 / 2**12 / sensor.sensitivity
    assert y[-1] == pytest.approx(100.0, abs=lsb)
    assert np.allclose(y / lsb, np.round(y / lsb), atol=1e-9)


def test_mounted_resonance_amplifies_by_q():
    # H(jω_n) = ω_n²/(j·ω_n²/Q) has magnitude Q: a tone at the resonance grows Q-fold
    # (the resonance stage alone, before the DAQ filter).
    sensor = Accelerometer(noise_density=0.0, resonance_hz=10e3, resonance_q=20.0,
                           range_ms2=1e5)
    sos = resonance_sos(sensor, FS_IN)
    y = sos_filter(tone(10e3, 1.0, 1 << 15), sos, np.zeros((sos.shape[0], 2)))
    assert amplitude_at(y[8000:], 10e3, FS_IN) == pytest.approx(20.0, rel=0.02)


def test_bad_rates_are_refused():
    with pytest.raises(FaultError, match="integer multiple"):
        AccelerometerChannel(QUIET, Daq(), 60000.0, seed=0)
    with pytest.raises(FaultError, match=r"resonance_hz = 28000\.0 Hz .*below 0\.45"):
        AccelerometerChannel(Accelerometer(), Daq(), 51200.0, seed=0)


def test_once_per_rev_pulse_timing():
    # Constant 5.926 Hz: pulses exactly every 1/f (linear interpolation is exact for a
    # linear angle), seamless across blocks.
    f, fs = 1600 / 60 * 14 / 63, 25600.0
    angle = 2 * np.pi * f * np.arange(int(3 * fs)) / fs + 0.1
    ch = TachometerChannel(Tachometer(), seed=0)
    times = np.concatenate([ch.process(i * 1000 / fs, fs, angle[i * 1000:(i + 1) * 1000])[0]
                            for i in range(int(np.ceil(angle.size / 1000)))])
    expected = (2 * np.pi * np.arange(1, 18) - 0.1) / (2 * np.pi * f)
    assert times.size == 17
    assert times == pytest.approx(expected, abs=1e-9)


def test_phonic_wheel_jitter_statistics_and_determinism():
    f, fs, teeth = 20.0, 25600.0, 60
    angle = 2 * np.pi * f * np.arange(int(5 * fs)) / fs
    tacho = Tachometer(pulses_per_rev=teeth, jitter_s=2e-6)
    times, turn = TachometerChannel(tacho, seed=9).process(0.0, fs, angle)
    ideal = np.arange(1, times.size + 1) / (f * teeth)
    assert times.size == 5 * 20 * 60 - 1
    assert np.std(times - ideal) == pytest.approx(2e-6, rel=0.1)
    again, _ = TachometerChannel(tacho, seed=9).process(0.0, fs, angle)
    assert again.tobytes() == times.tobytes()
    # one pulse of each revolution, the one at the phase, is the once-per-rev pulse: a
    # review saw a 4-pulse tachometer's every pulse on once_per_rev, read as 4 x the speed
    # (and 4 x the mesh frequency: a gear ERROR on a healthy run)
    np.testing.assert_allclose(times[turn], np.arange(1, 5 * 20) / f, atol=2e-5)


def test_pulse_train_levels():
    y = pulse_train(np.array([0.001, 0.0105]), 0.0, 10000.0, 200, width_s=3e-4)
    assert np.flatnonzero(y).tolist() == [10, 11, 12, 105, 106, 107]
