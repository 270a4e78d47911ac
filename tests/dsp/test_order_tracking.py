"""Angular resampling of a signal taken while the shaft speeds up."""

import numpy as np
import pytest

from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.order_tracking import angular_resample, shaft_angle, time_synchronous_average

FS = 5000.0
N = int(4 * FS)
T = np.arange(N) / FS
SPEED = 10.0 + 2.5 * T  # Hz: 10 -> 20 Hz in 4 s
ANGLE = 10.0 * T + 1.25 * T**2  # revolutions, the integral of SPEED
ORDER = 7.0
CHIRP = np.cos(2 * np.pi * ORDER * ANGLE)


def _order_spectrum(x: np.ndarray, per_rev: int) -> tuple[np.ndarray, np.ndarray]:
    amplitude = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    return np.fft.rfftfreq(x.size, 1.0 / per_rev), amplitude


def test_chirp_becomes_one_order_line_from_speed_signal():
    resampled, per_rev, mean_hz = angular_resample(CHIRP, FS, shaft_hz=SPEED)
    assert mean_hz == pytest.approx(15.0, rel=1e-3)  # (10 + 20) / 2
    orders, amplitude = _order_spectrum(resampled[: per_rev * 59], per_rev)
    peak = np.argmax(amplitude)
    assert orders[peak] == pytest.approx(ORDER, abs=0.02)
    # The line holds the energy: at constant angle steps the chirp is a pure tone (a Hann
    # main lobe is 4 bins wide), whereas in time it is smeared over 40-80 Hz.
    share = np.sum(amplitude[peak - 2 : peak + 3] ** 2) / np.sum(amplitude**2)
    assert share > 0.99


def test_tacho_pulses_give_the_same_angle():
    # Pulse k when the angle reaches k revolutions: t = (-10 + sqrt(100 + 5 k)) / 2.5.
    revs = np.arange(0, int(ANGLE[-1]) + 1)
    pulses = (-10.0 + np.sqrt(100.0 + 5.0 * revs)) / 2.5
    angle = shaft_angle(FS, N, tacho_times=pulses)
    # Between pulses a monotone cubic through one revolution per pulse (beyond the last one
    # the angle is extrapolated at its speed, which this ramp outruns).
    within = pulses[-1] >= T
    np.testing.assert_allclose(angle[within], ANGLE[within], atol=1e-4)


def test_synchronous_average_keeps_the_shaft_locked_part(rng):
    per_rev = 64
    locked = np.tile(np.sin(2 * np.pi * 3 * np.arange(per_rev) / per_rev), 400)
    noisy = locked + rng.standard_normal(locked.size)
    tsa = time_synchronous_average(noisy, per_rev)
    # Noise averages down by √400 = 20.
    np.testing.assert_allclose(tsa, locked[:per_rev], atol=0.25)


def test_missing_tacho_is_an_error():
    with pytest.raises(SignalError, match="tacho"):
        angular_resample(CHIRP, FS)


@pytest.mark.parametrize("pulses", [np.array([0.5]), np.array([0.1, 0.3, 0.2])])
def test_unusable_tacho_is_an_error(pulses):
    with pytest.raises(SignalError, match="tacho_times"):
        shaft_angle(FS, N, tacho_times=pulses)


def test_speed_must_be_positive():
    with pytest.raises(SignalError, match="positive"):
        shaft_angle(FS, 10, shaft_hz=np.array([1.0] * 9 + [-1.0]))


@pytest.mark.parametrize(("shaft_hz", "per_rev"), [(5.9259, 4320), (26.7, 960), (58.0, 441),
                                                   (10.0, 800)])
def test_constant_speed_resampling_by_slices_is_np_interp(rng, shaft_hz, per_rev):
    # At a constant speed the samples at equal angles are read by slices (a rate per turn
    # near fs / shaft speed); the last case, 2560 / 800 samples per step, is np.interp's.
    fs = 25_600.0
    x = rng.standard_normal((3, 25_600))
    resampled, _, _ = angular_resample(x, fs, shaft_hz, samples_per_rev=per_rev)
    angle = np.arange(x.shape[-1]) * (shaft_hz / fs)
    grid = np.arange(resampled.shape[-1]) / per_rev
    expected = np.stack([np.interp(grid, angle, row) for row in x])
    assert grid[-1] <= angle[-1] < grid[-1] + 1.0 / per_rev  # the whole record
    np.testing.assert_allclose(resampled, expected, rtol=0, atol=1e-10)


@pytest.mark.parametrize(("shaft_hz", "per_rev"), [(10.0, 2560), (32 / 23, 18_400)])
def test_a_record_of_whole_turns_keeps_its_last_sample(rng, shaft_hz, per_rev):
    # fs / speed a whole number of samples a turn: 25 600 samples at 25.6 kHz end exactly
    # on the last grid point, which round-off in the last angle had dropped (at 10 Hz the
    # record's 10th turn; a review counted 26 of 48 such rates losing one).
    x = rng.standard_normal((2, 25_600))
    resampled, _, _ = angular_resample(x, 25_600.0, shaft_hz, samples_per_rev=per_rev)
    assert resampled.shape == (2, 25_600)
