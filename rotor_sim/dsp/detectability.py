"""How detectable a known response is in a background: the matched filter's deflection.

A detector that knows a fault's response s exactly, waveform and timing, and the background's
power spectrum P (the prewhitened matched filter, the likelihood-ratio test for a known signal
in Gaussian noise) separates "background" from "background + s" by d = √(sᵀC⁻¹s) standard
deviations, d² ≈ Σ |S(f)|² / P(f) over the spectrum (Kay, Fundamentals of Statistical Signal
Processing II: Detection Theory, 1998, ch. 4, generalized matched filter). Its detection
probability at false-alarm rate α is Q(Q⁻¹(α) − d); with Gaussian noise no detector that knows
less does better. So a response whose d² stays under :func:`required_deflection` cannot be
found with even odds by any method: a miss there is the window's length or the fault's size,
not the method's.
"""

from collections.abc import Sequence

import numpy as np
from scipy import fft as sfft
from scipy.ndimage import median_filter
from scipy.stats import gamma, norm

from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.signals import as_channels

#: Bins of the running median that estimates the background's spectrum from the records'
#: mean periodogram: wide enough to pass over its spectral lines, narrow against the edges of
#: its resonance humps (a 41-bin median was 3x off at the edges of the rail's band at 60 km/h
#: in a 2 s window). With 8 records: no bias, ±12 % (1σ) scatter for a sine in white noise
#: (one record and 41 bins: +5 %, ±30 %; 1/median of few values errs high; neighbouring
#: Hann bins are correlated, so fewer independent values stand behind the median).
SMOOTHING_BINS = 21


def deflection_spectrum(
    response: np.ndarray,
    backgrounds: np.ndarray | Sequence[np.ndarray],
    smoothing_bins: int = SMOOTHING_BINS,
) -> np.ndarray:
    """Each rfft bin's share of the matched filter's deflection d² (see
    :func:`matched_filter_deflection`): where in frequency a response is detectable.

    The background's spectrum is the running median over ``smoothing_bins`` of the records'
    mean Hann-windowed periodogram (divided by the median of a mean of K exponentials, ln 2
    for one record), so its spectral lines count as absent. The response is windowed alike;
    for a stationary response in white noise the sum over bins gives sᵀs/σ² in the mean
    (Parseval). It is an estimate, not a bound: it scatters with the background's (see
    SMOOTHING_BINS), errs where the spectrum changes fast within the median's width, and
    assumes Gaussian noise.

    Args:
        response: the known response, (samples,) or (samples, channels), any unit.
        backgrounds: one record of the background alone or several, each shaped as
            ``response`` (for a simulated fault: fault-free runs, ``response`` = the fault
            run less the fault-free run with its seed).
        smoothing_bins: width of the running median, bins (odd, ≥ 3).

    Returns:
        d² per channel and rfft bin of the response's length, shape (channels, bins),
        dimensionless (inf where the background is zero and the response is not).

    Raises:
        SignalError: for unlike shapes, no background or a bad ``smoothing_bins``.
    """
    r = as_channels(response)
    records = [backgrounds] if isinstance(backgrounds, np.ndarray) else list(backgrounds)
    if not records:
        raise SignalError("backgrounds: needs at least one record")
    if {np.shape(x) for x in records} != {np.shape(response)}:
        raise SignalError(f"response {np.shape(response)} and every background "
                          f"{sorted({np.shape(x) for x in records})} must have the same shape")
    b = np.stack([as_channels(x) for x in records])
    if smoothing_bins < 3 or smoothing_bins % 2 == 0:
        raise SignalError(f"smoothing_bins = {smoothing_bins}: must be odd and at least 3")
    window = np.hanning(r.shape[1])
    signal = np.abs(sfft.rfft(r * window, axis=-1)) ** 2
    mean_power = (np.abs(sfft.rfft(b * window, axis=-1)) ** 2).mean(axis=0)
    count = len(records)
    noise = median_filter(mean_power, size=(1, smoothing_bins), mode="nearest") / gamma.median(
        count, scale=1.0 / count)
    weight = np.full(signal.shape[-1], 2.0)  # each rfft bin stands for ±f
    weight[0] = 1.0
    if r.shape[1] % 2 == 0:
        weight[-1] = 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(signal > 0.0, signal / noise, 0.0)
    return weight * ratio


def matched_filter_deflection(
    response: np.ndarray,
    backgrounds: np.ndarray | Sequence[np.ndarray],
    smoothing_bins: int = SMOOTHING_BINS,
) -> np.ndarray:
    """Deflection d² of the matched filter for ``response`` in a background like
    ``backgrounds``: :func:`deflection_spectrum` summed over frequency, shape (channels,)."""
    return deflection_spectrum(response, backgrounds, smoothing_bins).sum(axis=-1)


def required_deflection(false_alarm: float = 1e-3, detection: float = 0.5) -> float:
    """d² the matched filter needs for ``detection`` probability at ``false_alarm`` rate.

    d = Q⁻¹(α) − Q⁻¹(P_D) (Kay 1998, ch. 4); α = 1e-3 and P_D = 0.5 give d² = 9.55 (9.8 dB).
    """
    if not (0.0 < false_alarm < 1.0 and 0.0 < detection < 1.0):
        raise SignalError(f"false_alarm = {false_alarm}, detection = {detection}: "
                          "both must lie between 0 and 1")
    return float((norm.isf(false_alarm) - norm.isf(detection)) ** 2)
