"""Computed order tracking: angular resampling of a signal taken at varying speed.

At varying speed a shaft-locked component smears over many frequency bins; resampled at
equal shaft angles it becomes a sharp line at its order (cycles per revolution). The shaft
angle comes from a speed signal (integrated) or from once-per-rev tacho pulse times
(interpolated with a monotone cubic through one revolution per pulse); Fyfe & Munck, MSSP 11
(1997), describe the method and its interpolation errors.
"""

import numpy as np
from scipy.interpolate import PchipInterpolator

from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.signals import as_samples_last, check_rate


def shaft_angle(
    fs: float,
    n: int,
    shaft_hz: float | np.ndarray | None = None,
    tacho_times: np.ndarray | None = None,
) -> np.ndarray:
    """Shaft angle in revolutions at each of ``n`` samples taken at ``fs`` Hz (0 at sample 0).

    Args:
        fs: sample rate, Hz.
        n: number of samples.
        shaft_hz: shaft speed, Hz: a constant or one value per sample.
        tacho_times: times of once-per-rev pulses, s from the first sample (at least 2,
            increasing); used when ``shaft_hz`` is None. Outside the pulses the angle is
            extrapolated at the speed of the nearest revolution.

    Raises:
        SignalError: neither or an unusable speed source.
    """
    fs = check_rate(fs)
    t = np.arange(n) / fs
    if shaft_hz is not None:
        speed = np.asarray(shaft_hz, dtype=float)
        if speed.ndim == 0:
            if not (np.isfinite(speed) and speed > 0.0):
                raise SignalError("shaft_hz must be finite and positive at every sample")
            return np.arange(n) * (float(speed) / fs)
        if speed.shape != (n,):
            raise SignalError(f"shaft_hz has shape {speed.shape}: needs a scalar or ({n},)")
        if not np.all(np.isfinite(speed)) or np.any(speed <= 0.0):
            raise SignalError("shaft_hz must be finite and positive at every sample")
        # Trapezoidal integral of the speed: revolutions at each sample.
        return np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) / fs)))
    if tacho_times is None:
        raise SignalError("order tracking needs shaft_hz or tacho_times (no tachometer given)")
    pulses = np.asarray(tacho_times, dtype=float).ravel()
    if pulses.size < 2 or not np.all(np.isfinite(pulses)) or np.any(np.diff(pulses) <= 0.0):
        raise SignalError(
            f"tacho_times must hold at least 2 finite increasing pulse times, got {pulses.size}"
        )
    revs = np.arange(pulses.size, dtype=float)
    angle = PchipInterpolator(pulses, revs, extrapolate=False)(t)
    before, after = t < pulses[0], t > pulses[-1]
    angle[before] = (t[before] - pulses[0]) / (pulses[1] - pulses[0])
    angle[after] = revs[-1] + (t[after] - pulses[-1]) / (pulses[-1] - pulses[-2])
    return angle - angle[0]


def angular_resample(
    x: np.ndarray,
    fs: float,
    shaft_hz: float | np.ndarray | None = None,
    tacho_times: np.ndarray | None = None,
    samples_per_rev: int | None = None,
    dtype: type = np.float64,
) -> tuple[np.ndarray, int, float]:
    """Resample a signal at equal shaft-angle increments.

    Args:
        x: signal (any unit), time along the last axis, sampled at ``fs`` Hz.
        fs: sample rate, Hz.
        shaft_hz: shaft speed, Hz (constant or per sample); or give ``tacho_times``.
        tacho_times: once-per-rev pulse times, s from the first sample.
        samples_per_rev: angular sample rate (default: the one that keeps the mean rate fs).
        dtype: of the result (interpolated in float64 either way).

    Returns:
        ``(resampled, samples_per_rev, mean_shaft_hz)``: the signal at equal angles (its
        "frequencies" are orders, cycles/rev, when analysed with fs = samples_per_rev), the
        angular rate used, and the mean shaft speed over the record in Hz.
    """
    arr = as_samples_last(x)
    fs = check_rate(fs)
    n = arr.shape[-1]
    constant = shaft_hz is not None and np.ndim(shaft_hz) == 0
    if constant:  # the angle grows by `per_sample` revolutions a sample
        per_sample = check_rate(shaft_hz, "shaft_hz") / fs
        revolutions = (n - 1) * per_sample
    else:
        angle = shaft_angle(fs, n, shaft_hz, tacho_times)
        if np.any(np.diff(angle) <= 0.0):
            raise SignalError("shaft angle is not increasing: the speed must stay positive")
        revolutions = angle[-1]
    mean_hz = revolutions * fs / (n - 1)
    if samples_per_rev is None:
        samples_per_rev = max(round(fs / mean_hz), 2)
    # every sample up to the last angle; 1e-12 lets a last angle that round-off puts just
    # under a whole grid step keep it (at fs / speed = 2560 a 1 s record has 10 whole turns)
    count = int(np.floor(revolutions * samples_per_rev * (1.0 + 1e-12))) + 1
    flat = arr.reshape(-1, n)
    resampled = None
    if constant:  # samples 1 / (samples_per_rev · per_sample) apart
        resampled = _interpolate_at_steps(flat, 1.0 / (samples_per_rev * per_sample), count,
                                          dtype)
    if resampled is None:
        if constant:
            angle = shaft_angle(fs, n, shaft_hz)
        grid = np.arange(count) / samples_per_rev
        resampled = np.empty((flat.shape[0], count), dtype=dtype)
        for row, out in zip(flat, resampled, strict=True):
            out[:] = np.interp(grid, angle, row)
    return resampled.reshape((*arr.shape[:-1], count)), int(samples_per_rev), float(mean_hz)


#: Most slices :func:`_interpolate_at_steps` takes before it leaves the work to np.interp.
MAX_SHIFT_RUNS = 256


def _interpolate_at_steps(
    rows: np.ndarray, step: float, count: int, dtype: type
) -> np.ndarray | None:
    """``rows`` (sampled at 0, 1, 2, ...) linearly interpolated at 0, step, 2·step, ...
    (``count`` points), as np.interp gives it, by slices of every row at once.

    Sample k lies between samples j = ⌊k·step⌋ and j + 1, and with a step near 1 (a rate
    per turn rounded from fs / shaft speed) j - k changes only every 1 / |step - 1|
    samples: each run of equal j - k is one slice. 1.3 ms against np.interp's 2.1 ms for
    3 rows of 25 600 samples on this machine. None when that would take more than
    MAX_SHIFT_RUNS slices.
    """
    if abs(step - 1.0) * count > MAX_SHIFT_RUNS:
        return None
    n = rows.shape[-1]
    k = np.arange(count)
    at = k * step
    below = np.minimum(at.astype(np.intp), n - 2)
    weight = at - below
    shift = below - k
    cuts = np.flatnonzero(np.diff(shift)) + 1
    slope = np.diff(rows, axis=-1)
    out = np.empty((rows.shape[0], count), dtype=dtype)
    for start, end in zip([0, *cuts.tolist()], [*cuts.tolist(), count], strict=True):
        source = slice(start + int(shift[start]), end + int(shift[start]))
        out[:, start:end] = rows[:, source] + weight[start:end] * slope[:, source]
    return out


def time_synchronous_average(x_angular: np.ndarray, samples_per_rev: int) -> np.ndarray:
    """Average of whole revolutions of an angularly resampled signal (last axis).

    Returns:
        One revolution, shape (..., samples_per_rev): the part synchronous with the shaft
        (gear teeth, wheel polygon); subtracting it leaves the non-synchronous part.
    """
    arr = as_samples_last(x_angular, min_samples=samples_per_rev)
    revs = arr.shape[-1] // samples_per_rev
    whole = arr[..., : revs * samples_per_rev]
    return whole.reshape((*arr.shape[:-1], revs, samples_per_rev)).mean(axis=-2)
