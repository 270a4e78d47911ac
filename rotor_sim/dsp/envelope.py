"""Band-pass Hilbert envelope and the squared envelope spectrum (SES).

Both band-pass in the frequency domain (an ideal, zero-phase filter: exact, and one FFT), then
take the analytic signal. The SES (Randall & Antoni, MSSP 25 (2011), §3.3) is the spectrum of
|x_a(t)|²: a bearing defect that strikes at f_d shows lines at f_d and its harmonics there,
however high the resonance it excites.
"""

import functools

import numpy as np
from scipy import fft as sfft

from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.prewhiten import whiten_spectrum
from rotor_sim.dsp.signals import as_samples_last, check_rate, segments

Band = tuple[float, float]


def band_bins(band: Band | None, fs: float, n: int) -> tuple[int, int]:
    """First and one-past-last rfft bin of ``band`` (Hz) for ``n`` samples at ``fs`` Hz.

    ``None`` means the whole band above DC. Raises SignalError for an empty or inverted band.
    """
    top = n // 2
    if band is None:
        return 1, top + 1
    lo, hi = float(band[0]), float(band[1])
    if not (0.0 <= lo < hi):
        raise SignalError(f"band = ({lo}, {hi}) Hz: needs 0 <= low < high")
    k_lo = max(1, int(np.ceil(lo * n / fs)))
    k_hi = min(top, int(np.floor(hi * n / fs)))
    if k_hi < k_lo:
        raise SignalError(
            f"band = ({lo}, {hi}) Hz holds no frequency bin at fs = {fs} Hz with {n} samples"
        )
    return k_lo, k_hi + 1


def envelope(x: np.ndarray, fs: float, band: Band | None = None) -> np.ndarray:
    """Hilbert envelope |x_a(t)| of ``x`` band-passed to ``band``.

    Args:
        x: signal (any unit), time along the last axis.
        fs: sample rate, Hz.
        band: (low, high) pass band, Hz; ``None`` for the whole band (a plain Hilbert envelope).

    Returns:
        The envelope, same shape and unit as ``x``.
    """
    arr = as_samples_last(x)
    fs = check_rate(fs)
    n = arr.shape[-1]
    k_lo, k_hi = band_bins(band, fs, n)
    spectrum = sfft.rfft(arr, axis=-1)
    analytic = np.zeros((*arr.shape[:-1], n), dtype=complex)
    analytic[..., k_lo:k_hi] = 2.0 * spectrum[..., k_lo:k_hi]
    if n % 2 == 0 and k_hi == n // 2 + 1:
        analytic[..., n // 2] /= 2.0  # the Nyquist bin is its own mirror
    return np.abs(sfft.ifft(analytic, axis=-1))


def squared_envelope_spectrum(
    x: np.ndarray,
    fs: float,
    band: Band | None = None,
    fmax: float | None = None,
    segment: int | None = None,
    prewhiten: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Squared envelope spectrum, Welch-averaged over half-overlapping segments.

    Args:
        x: signal (unit u), time along the last axis (leading axes are channels).
        fs: sample rate, Hz (or samples/rev for an order-tracked signal: then "Hz" reads "orders").
        band: demodulation band (low, high), Hz; ``None`` for the whole band.
        fmax: highest envelope frequency wanted, Hz (default: all the band allows).
        segment: samples per segment (resolution fs/segment Hz); ``None`` for one segment.
        prewhiten: cepstral pre-whitening of each segment first (:mod:`rotor_sim.dsp.prewhiten`);
            the result is then dimensionless.

    Returns:
        ``(freqs, ses)``: frequencies in Hz starting at 0, and the amplitude of the squared
        envelope at each (u², the root of the averaged power), shape (..., len(freqs)).
    """
    arr = as_samples_last(x)
    fs = check_rate(fs)
    segs = segments(arr, segment)
    n = segs.shape[-1]
    k_lo, k_hi = band_bins(band, fs, n)
    spectrum = sfft.rfft(segs, axis=-1)[..., None, k_lo:k_hi]
    if prewhiten:
        spectrum = whiten_spectrum(spectrum)
    n_out = k_hi - k_lo + 1 if fmax is None else int(np.floor(fmax * n / fs)) + 1
    power = ses_power(spectrum, n, n_out)[0][..., 0, :].mean(axis=-2)
    return np.arange(power.shape[-1]) * (fs / n), np.sqrt(power)


def ses_power(band_spectra: np.ndarray, n: int, n_out: int) -> tuple[np.ndarray, np.ndarray]:
    """Power of the squared envelope spectrum of bands given by their rfft bins, and the mean
    of the squared envelope (its 0 Hz line, which the spectrum leaves out).

    The complex envelope of each band is built directly at a reduced rate (its bins moved to
    baseband), so narrow bands are cheap and all the bands of one width go through one
    vectorised FFT. |x_a|² spans twice the band's width; sampled at ``width + 2·n_out`` bins
    its upper half folds onto frequencies above the ``n_out`` wanted, which stay exact.

    Args:
        band_spectra: rfft bins of each band, shape (..., bands, width), from an ``n``-sample
            segment (unit u·samples).
        n: samples in the segment the bins come from.
        n_out: envelope-spectrum bins wanted from 0 Hz (clipped to what the width allows).

    Returns:
        ``(power, mean_square)``: power of the squared envelope's lines, (u²)², shape
        (..., bands, min(n_out, width + 1)); the squared envelope's mean, u², (..., bands).
    """
    width = band_spectra.shape[-1]
    n_out = min(n_out, width + 1)
    # 5-smooth: pocketfft's radix-11 passes made 13 310 points 2.5 x slower than 13 500
    length = sfft.next_fast_len(width + 2 * n_out + 2, real=True)
    # the bins at baseband, zero-padded to `length` points: their ifft is the analytic
    # signal resampled at fs·length/n; 2/n is its scale.
    analytic = sfft.ifft(band_spectra, n=length, axis=-1)
    squared = analytic.real**2 + analytic.imag**2
    mean = squared.mean(axis=-1, keepdims=True)
    squared -= mean
    window, window_sum = _hann(length, squared.dtype.str)
    lines = sfft.rfft(squared * window, axis=-1)[..., :n_out]
    envelope_scale = (2.0 * length / n) ** 2
    scale = envelope_scale * 2.0 / window_sum
    return (lines.real**2 + lines.imag**2) * scale**2, mean[..., 0] * envelope_scale


@functools.lru_cache(maxsize=64)
def _hann(length: int, dtype: str) -> tuple[np.ndarray, float]:
    """``np.hanning(length)`` in ``dtype`` (read-only) and its sum, made once per length."""
    window = np.hanning(length).astype(dtype)
    window.flags.writeable = False
    return window, window.sum()


def amplitude_spectrum(
    x: np.ndarray, fs: float, segment: int | None = None, fmax: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Hann-windowed amplitude spectrum, Welch-averaged over half-overlapping segments.

    Args:
        x: signal (unit u), time along the last axis.
        fs: sample rate, Hz.
        segment: samples per segment; ``None`` for one segment.
        fmax: highest frequency returned, Hz.

    Returns:
        ``(freqs, amplitude)``: Hz, and the peak amplitude of a sinusoid at each bin (u).
    """
    arr = as_samples_last(x)
    fs = check_rate(fs)
    segs = segments(arr, segment)
    n = segs.shape[-1]
    window = np.hanning(n)
    centred = segs - segs.mean(axis=-1, keepdims=True)
    lines = np.abs(sfft.rfft(centred * window, axis=-1)) * (2.0 / window.sum())
    n_out = lines.shape[-1] if fmax is None else min(lines.shape[-1], int(fmax * n / fs) + 1)
    amplitude = np.sqrt(np.mean(lines[..., :n_out] ** 2, axis=-2))
    return np.arange(n_out) * (fs / n), amplitude
