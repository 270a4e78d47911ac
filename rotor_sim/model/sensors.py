"""Accelerometer, data acquisition (anti-alias filter, decimation, ADC) and tachometer models.

An accelerometer channel turns the housing acceleration at the engine's internal rate into
what a DAQ records at the output rate, in the order the hardware does it:

1. mounted resonance: H(s) = ω_n²/(s² + (ω_n/Q)·s + ω_n²) from base to sensed acceleration
   (the stud-mounted sensor's resonance; flat below it), bilinear with the resonance
   pre-warped so it sits at exactly ``resonance_hz``;
2. electronic noise: white, one-sided density ``noise_density`` in (m/s²)/√Hz, i.e.
   σ = D·√(fs_in/2) per sample, deterministic from the seed;
3. sensor saturation at ± ``range_ms2``;
4. anti-alias low-pass and decimation: a linear-phase Kaiser-window FIR (pass band to
   0.45·fs_out, stop band from 0.55·fs_out, ``stopband_db`` of rejection), as the digital
   filter of a delta-sigma DAQ; its delay is (taps − 1)/2 input samples (``delay_s``);
5. ADC: ``adc_bits`` over ± ``full_scale_v`` after the sensitivity (V per m/s²), clipped.

Filter states, the decimation phase and the noise generator carry over between calls, so
processing a record in blocks of any size gives the same bytes as one call.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import signal

from rotor_sim.model.faults import check_range

G = 9.80665  # standard gravity, m/s²
#: Highest mounted resonance, as a fraction of the internal (model) sample rate.
MAX_RESONANCE_FRACTION = 0.45


@dataclass(frozen=True)
class Accelerometer:
    """A piezoelectric (IEPE) accelerometer, one axis (SI).

    Attributes:
        sensitivity: V per m/s² (100 mV/g = 0.0102).
        noise_density: broadband noise, (m/s²)/√Hz.
        range_ms2: measuring range (saturation), ± m/s².
        resonance_hz: mounted resonance f_n, Hz (None: flat response).
        resonance_q: quality factor of the resonance.
    """

    sensitivity: float = 0.1 / G
    noise_density: float = 5e-4
    range_ms2: float = 50 * G
    resonance_hz: float | None = 28e3
    resonance_q: float = 25.0

    def __post_init__(self) -> None:
        check_range("sensitivity", self.sensitivity, 1e-6, 10.0, "V/(m/s²)")
        check_range("noise_density", self.noise_density, 0.0, 10.0, "(m/s²)/√Hz")
        check_range("range_ms2", self.range_ms2, 1.0, 1e6, "m/s²")
        if self.resonance_hz is not None:
            check_range("resonance_hz", self.resonance_hz, 100.0, 1e6, "Hz")
        check_range("resonance_q", self.resonance_q, 0.5, 1000.0)


@dataclass(frozen=True)
class Daq:
    """Acquisition channel: anti-alias filter, decimation and ADC.

    Attributes:
        output_rate_hz: recorded sample rate (25.6 kHz default; 51.2 kHz works).
        adc_bits: ADC resolution.
        full_scale_v: ADC input range, ± V.
        stopband_db: alias rejection of the anti-alias filter, dB.
        passband: alias-free band edge as a fraction of the output rate.
    """

    output_rate_hz: float = 25600.0
    adc_bits: int = 24
    full_scale_v: float = 5.0
    stopband_db: float = 100.0
    passband: float = 0.45

    def __post_init__(self) -> None:
        check_range("output_rate_hz", self.output_rate_hz, 100.0, 1e7, "Hz")
        check_range("adc_bits", self.adc_bits, 4, 32)
        check_range("full_scale_v", self.full_scale_v, 0.01, 100.0, "V")
        check_range("stopband_db", self.stopband_db, 20.0, 200.0, "dB")
        check_range("passband", self.passband, 0.1, 0.5, high_open=True)


def anti_alias_fir(daq: Daq, input_rate_hz: float) -> np.ndarray:
    """Kaiser-window low-pass FIR taps (odd length, linear phase) for the decimation."""
    width = (1 - 2 * daq.passband) * daq.output_rate_hz / (input_rate_hz / 2)
    numtaps, beta = signal.kaiserord(daq.stopband_db, width)
    numtaps |= 1
    return signal.firwin(numtaps, daq.output_rate_hz / 2, window=("kaiser", beta),
                         fs=input_rate_hz)


def resonance_sos(accel: Accelerometer, fs: float) -> np.ndarray:
    """Second-order sections of the mounted resonance at sample rate ``fs``."""
    wn = 2 * fs * math.tan(math.pi * accel.resonance_hz / fs)  # pre-warped
    b, a = signal.bilinear([wn * wn], [1.0, wn / accel.resonance_q, wn * wn], fs)
    return signal.tf2sos(b, a)


@njit(cache=True)
def sos_filter(x: np.ndarray, sos: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Second-order sections, transposed direct form II; ``state`` (n_sections, 2) updated."""
    y = x.copy()
    for s in range(sos.shape[0]):
        b0, b1, b2 = sos[s, 0], sos[s, 1], sos[s, 2]
        a1, a2 = sos[s, 4], sos[s, 5]
        z1, z2 = state[s, 0], state[s, 1]
        for i in range(y.shape[0]):
            xi = y[i]
            yi = b0 * xi + z1
            z1 = b1 * xi - a1 * yi + z2
            z2 = b2 * xi - a2 * yi
            y[i] = yi
        state[s, 0] = z1
        state[s, 1] = z2
    return y


@dataclass(frozen=True)
class SymmetricFir:
    """An odd-length linear-phase FIR as its centre tap and its nonzero symmetric pairs:
    y = c·x[mid] + Σ_i a_i·(x[mid − o_i] + x[mid + o_i]). Pairing halves the products, and
    the Kaiser half-band of a decimation by 2 (cutoff at a quarter of the input rate) has
    every second pair zero, which is dropped: a quarter of the products of the plain sum.

    Attributes:
        centre: c; offsets: o_i (input samples); pairs: a_i; length: taps m.
    """

    centre: float
    offsets: np.ndarray
    pairs: np.ndarray
    length: int

    @classmethod
    def from_taps(cls, taps: np.ndarray) -> "SymmetricFir":
        """Raises ValueError for taps that are not odd-length and symmetric."""
        m = taps.size
        half = m // 2
        if m % 2 == 0 or not np.allclose(taps, taps[::-1], rtol=0, atol=1e-15):
            raise ValueError(f"FIR of {m} taps: need an odd-length symmetric (linear-phase) one")
        side = taps[half + 1:]
        keep = np.abs(side) > 1e-12 * np.max(np.abs(taps))
        return cls(centre=float(taps[half]), offsets=np.flatnonzero(keep) + 1,
                   pairs=side[keep].copy(), length=m)


@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def fir_decimate(
    x: np.ndarray, centre: float, offsets: np.ndarray, pairs: np.ndarray,
    history: np.ndarray, factor: int, skip: int
) -> tuple[np.ndarray, int]:
    """Filter by a ``SymmetricFir`` and keep every ``factor``-th sample, across blocks.

    Args:
        x: new input samples.
        centre, offsets, pairs: the filter (``SymmetricFir``).
        history: the last m − 1 inputs before ``x`` (updated in place).
        factor: decimation factor R.
        skip: inputs still to pass before the next output (0 … R−1).

    Returns:
        (outputs, new skip).
    """
    h = history.shape[0]
    n = x.shape[0]
    buf = np.empty(h + n)
    buf[:h] = history
    buf[h:] = x
    count = 0 if skip >= n else (n - 1 - skip) // factor + 1
    y = np.empty(count)
    half = h // 2
    for k in range(count):
        mid = skip + k * factor + half  # centre input of this output
        acc = centre * buf[mid]
        for i in range(offsets.shape[0]):
            o = offsets[i]
            acc += pairs[i] * (buf[mid - o] + buf[mid + o])
        y[k] = acc
    history[:] = buf[n:]
    new_skip = skip + count * factor - n
    return y, new_skip


class AccelerometerChannel:
    """One accelerometer axis through its DAQ channel, processing blocks seamlessly.

    Args:
        accelerometer, daq: the sensor and the acquisition settings.
        input_rate_hz: the engine's internal rate; an integer multiple of the output rate.
        seed: noise seed (one per channel).
    """

    def __init__(self, accelerometer: Accelerometer, daq: Daq, input_rate_hz: float,
                 seed: int) -> None:
        ratio = input_rate_hz / daq.output_rate_hz
        factor = round(ratio)
        if factor < 1 or abs(ratio - factor) > 1e-9:
            check_range("input_rate_hz", input_rate_hz, daq.output_rate_hz,
                        daq.output_rate_hz, "Hz",
                        why="must be an integer multiple of output_rate_hz = "
                            f"{daq.output_rate_hz} Hz (got ratio {ratio:.6g})")
        if accelerometer.resonance_hz is not None:
            check_range("resonance_hz", accelerometer.resonance_hz, 100.0,
                        MAX_RESONANCE_FRACTION * input_rate_hz, "Hz",
                        why=f"the mounted resonance must lie below {MAX_RESONANCE_FRACTION} x "
                            "the internal rate; raise the internal rate or set resonance_hz "
                            "to None")
        self.accelerometer = accelerometer
        self.daq = daq
        self.input_rate_hz = float(input_rate_hz)
        self.factor = factor
        self.taps = anti_alias_fir(daq, input_rate_hz) if factor > 1 else np.ones(1)
        self._fir = SymmetricFir.from_taps(self.taps)
        self._history = np.zeros(self.taps.size - 1)
        self._skip = 0
        if accelerometer.resonance_hz is not None:
            self._sos = resonance_sos(accelerometer, input_rate_hz)
        else:
            self._sos = np.zeros((0, 6))
        self._sos_state = np.zeros((self._sos.shape[0], 2))
        self._rng = np.random.default_rng(seed)
        self._sigma = accelerometer.noise_density * math.sqrt(input_rate_hz / 2)
        self._lsb = 2 * daq.full_scale_v / 2**daq.adc_bits

    @property
    def delay_s(self) -> float:
        """Group delay of the anti-alias filter, s (output sample k shows the input at
        k/fs_out − delay_s)."""
        return (self.taps.size - 1) / 2 / self.input_rate_hz

    def process(self, acceleration: np.ndarray) -> np.ndarray:
        """Acceleration block at the input rate (m/s²) -> recorded samples (m/s²)."""
        x = np.ascontiguousarray(acceleration, dtype=np.float64)
        x = sos_filter(x, self._sos, self._sos_state)
        if self._sigma > 0.0:
            x = x + self._sigma * self._rng.standard_normal(x.size)
        rng = self.accelerometer.range_ms2
        x = np.clip(x, -rng, rng)
        f = self._fir
        y, self._skip = fir_decimate(x, f.centre, f.offsets, f.pairs, self._history,
                                     self.factor, self._skip)
        volts = y * self.accelerometer.sensitivity
        top = 2 ** (self.daq.adc_bits - 1)
        codes = np.clip(np.round(volts / self._lsb), -top, top - 1)
        return codes * (self._lsb / self.accelerometer.sensitivity)


@dataclass(frozen=True)
class Tachometer:
    """A shaft pulse sensor (SI).

    Attributes:
        pulses_per_rev: 1 for a once-per-rev key phasor, e.g. 60-90 for a phonic wheel.
        jitter_s: standard deviation of the pulse timing error, s.
        phase: shaft angle of the first pulse, rad.
    """

    pulses_per_rev: int = 1
    jitter_s: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        check_range("pulses_per_rev", self.pulses_per_rev, 1, 10000)
        check_range("jitter_s", self.jitter_s, 0.0, 1e-2, "s")


class TachometerChannel:
    """Pulse times from a sampled shaft angle, seamless across blocks.

    Args:
        tachometer: the sensor.
        seed: jitter seed.
    """

    def __init__(self, tachometer: Tachometer, seed: int) -> None:
        self.tachometer = tachometer
        self._rng = np.random.default_rng(seed)
        self._last: tuple[float, float] | None = None  # (time, angle) of the last sample

    def process(self, t0: float, fs: float, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pulses in a block of shaft angles (rad, non-decreasing) sampled at t0 + i/fs: a
        pulse fires where the angle crosses phase + 2π·k/pulses_per_rev.

        Returns:
            ``(times, turn)``: each pulse's time, s, and whether it is the one of its
            revolution at the phase itself (k a multiple of pulses_per_rev: the
            once-per-rev pulse; every pulse with one a revolution).
        """
        angle = np.asarray(angle, dtype=float)
        t = t0 + np.arange(angle.size) / fs
        if self._last is not None:
            t = np.concatenate([[self._last[0]], t])
            angle = np.concatenate([[self._last[1]], angle])
        self._last = (float(t[-1]), float(angle[-1]))
        if angle.size < 2:
            return np.empty(0), np.empty(0, dtype=bool)
        per_rev = self.tachometer.pulses_per_rev
        step = 2 * np.pi / per_rev
        index = np.floor((angle - self.tachometer.phase) / step)
        cross = np.flatnonzero(index[1:] > index[:-1])
        times, turn = [], []
        for i in cross:
            for k in range(int(index[i]) + 1, int(index[i + 1]) + 1):
                target = self.tachometer.phase + k * step
                frac = (target - angle[i]) / (angle[i + 1] - angle[i])
                times.append(t[i] + frac * (t[i + 1] - t[i]))
                turn.append(k % per_rev == 0)
        times = np.array(times)
        if self.tachometer.jitter_s > 0.0 and times.size:
            times = times + self.tachometer.jitter_s * self._rng.standard_normal(times.size)
        return times, np.array(turn, dtype=bool)


def pulse_train(pulse_times: np.ndarray, t0: float, fs: float, n: int,
                width_s: float = 1e-4, level: float = 5.0) -> np.ndarray:
    """A TTL-like tachometer channel: ``level`` for ``width_s`` after each pulse, else 0."""
    y = np.zeros(n)
    for tp in np.asarray(pulse_times, dtype=float):
        start = max(math.ceil((tp - t0) * fs - 1e-9), 0)
        stop = min(math.ceil((tp + width_s - t0) * fs - 1e-9), n)
        if start < stop:
            y[start:stop] = level
    return y
