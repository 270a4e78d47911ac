"""Checks shared by every diagnostics function: one place that says what a usable signal is."""

import math

import numpy as np

from rotor_sim.dsp.errors import SignalError


def as_channels(x: np.ndarray, min_samples: int = 16) -> np.ndarray:
    """A window as a float array of shape (channels, samples).

    Args:
        x: 1-D (samples,) or 2-D (samples, channels) array, any real dtype.
        min_samples: fewest samples a channel may have.

    Returns:
        ``float64`` array (channels, samples), C-contiguous.

    Raises:
        SignalError: for a non-numeric, empty, too short, >2-D or non-finite input.
    """
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise SignalError(f"signal must be real numbers, got dtype {arr.dtype}")
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise SignalError(
            f"signal must be 1-D (samples,) or 2-D (samples, channels), got shape {arr.shape}"
        )
    if arr.shape[0] < min_samples or arr.shape[1] == 0:
        raise SignalError(
            f"signal has shape {arr.shape} (samples, channels): needs at least {min_samples} "
            "samples and one channel"
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise SignalError(f"signal holds {bad} NaN or infinite values")
    return np.ascontiguousarray(arr.T, dtype=np.float64)


#: The largest sample rate and shaft speed the diagnostics take, Hz: a speed in rpm (1797
#: for CWRU's 29.95 Hz) or a rate in a wrong unit is refused, named, not analysed.
MAX_RATE_HZ = 1e7
MAX_SHAFT_HZ = 1000.0  # 60 000 rev/min
SHAFT_HINT = " (a speed in Hz: rpm / 60)"


def check_rate(fs: float, name: str = "fs", high: float = math.inf, hint: str = "") -> float:
    """``fs`` as a float after checking it is a finite rate in (0, high] Hz (or samples/rev);
    ``hint`` ends the error for a value above ``high``."""
    try:
        value = float(fs)
    except (TypeError, ValueError):
        raise SignalError(f"{name} = {fs!r}: must be a positive number") from None
    if not (np.isfinite(value) and value > 0.0):
        raise SignalError(f"{name} = {fs!r}: must be a finite positive number")
    if value > high:
        raise SignalError(f"{name} = {fs!r}: must be at most {high:g} Hz{hint}")
    return value


def as_samples_last(x: np.ndarray, min_samples: int = 16) -> np.ndarray:
    """A real, finite float array whose last axis is time (any leading axes are channels).

    Raises:
        SignalError: for a non-numeric, 0-D, too short or non-finite input.
    """
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise SignalError(f"signal must be real numbers, got dtype {arr.dtype}")
    if arr.ndim == 0 or arr.shape[-1] < min_samples or arr.size == 0:
        raise SignalError(f"signal has shape {arr.shape}: needs at least {min_samples} samples")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise SignalError(f"signal holds {bad} NaN or infinite values")
    return arr.astype(np.float64, copy=False)


def segments(x: np.ndarray, length: int | None) -> np.ndarray:
    """Half-overlapping segments of ``length`` samples along the last axis: shape (..., k, length).

    ``length=None`` (or longer than the signal) gives the whole signal as one segment.
    """
    n = x.shape[-1]
    if length is None or length >= n:
        return x[..., None, :]
    if length < 16:
        raise SignalError(f"segment length {length} samples is too short (needs at least 16)")
    view = np.lib.stride_tricks.sliding_window_view(x, length, axis=-1)
    return view[..., :: max(length // 2, 1), :]
