"""Evidence of spectral lines: a line's margin in dB over the median of its neighbouring
bins, and a comb's over its harmonics (bearing frequencies in envelope spectra; mesh
sidebands in the spectrum).
"""

import numpy as np

#: A line closer to 0 Hz than this many bins cannot be told from the spectrum's low end: its
#: component is reported unresolved (a longer window or ``segment_s`` resolves it).
MIN_LINE_BINS = 10


def _median_floors(flat: np.ndarray, centre: np.ndarray, exclude: np.ndarray,
                   min_half: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Median noise floor around each centre, and whether its bins all lie on the spectrum.

    A centre's floor is ±10 % of its frequency (at least ``min_half`` bins) on each side,
    the largest over the rows, so a 15 Hz line looked at beside a 350 Hz one keeps a floor
    that fits on the spectrum; the ``exclude`` bins next to the centre, where the line itself
    (and its leakage) lies, are left out. The floors differ in length: each is padded to the
    longest with -inf bins below and +inf bins above (one more, the centre's), whose two
    middle values are its median's, so one call takes all the medians.

    Args:
        flat: spectra, (rows, bins), finite (a NaN sorts above +inf instead of spoiling
            the median as in np.median).
        centre: bin indices, (rows, k).
        exclude: bins either side of each centre kept out of its floor, (k,).
        min_half: fewest bins on each side.

    Returns:
        ``(floor, inside)``, (rows, k): the floor (float64) and whether it fits.
    """
    n_bins = flat.shape[-1]
    half = np.maximum((0.1 * centre.max(axis=0)).astype(np.intp), np.maximum(min_half, exclude + 4))
    widest = int(half.max())
    offsets = np.arange(-widest, widest + 1)
    distance = np.abs(offsets)
    # (k, columns): padding, symmetric about each centre (the centre itself among it)
    beyond = (distance > half[:, None]) | (distance <= exclude[:, None])
    dtype = flat.dtype if np.issubdtype(flat.dtype, np.floating) else np.float64
    fill = np.where(offsets < 0, -np.inf, np.inf).astype(dtype)  # the centre's: +inf
    index = np.minimum(np.maximum(centre[..., None] + offsets, 0), n_bins - 1)
    values = np.where(beyond, fill, flat[np.arange(flat.shape[0])[:, None, None], index])
    # np.median without its overhead: one more +inf than -inf (the centre's) puts the two
    # middle values of the even count of bins at widest - 1 and widest; their mean
    pair = np.partition(values, (widest - 1, widest), axis=-1)[..., widest - 1 : widest + 1]
    floor = pair.mean(axis=-1)  # in the spectrum's dtype, as np.median
    inside = (centre - half >= 1) & (centre + half < n_bins)
    return floor.astype(np.float64), inside


def line_margins(
    power: np.ndarray, centre_bins: np.ndarray, half_width: int | np.ndarray,
    exclude: int | np.ndarray | None = None, require_peak: bool | np.ndarray = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Strongest line near given centres and its margin over the local median floor.

    A line must be a local maximum inside the search window: the flank of a stronger line
    just outside it (a shaft sideband 4 Hz away, say) is not a line at the frequency sought.
    With ``require_peak`` False the window's largest bin counts, a flank included.

    Args:
        power: spectra, shape (..., bins) (power units).
        centre_bins: k centres per spectrum, shape broadcastable to (..., k).
        half_width: search ±half_width bins around each centre: one for all, or (k,).
        exclude: bins either side of the centre kept out of the floor (default
            half_width + 2): one for all, or (k,).
        require_peak: the line must be a local maximum (False: the window's largest bin):
            one for all, or (k,).

    Returns:
        ``(peak_bin, margin_db)``, shape (..., k): the line's bin (the centre's where no bin
        is a candidate or none has power) and 10·log10(peak/floor), -inf where
        there is no local maximum (with ``require_peak``), no power, or the window or its
        floor runs off the spectrum.
    """
    lead, n_bins = power.shape[:-1], power.shape[-1]
    centres = np.asarray(centre_bins)
    k = centres.shape[-1] if centres.ndim else 1
    centre = np.broadcast_to(np.rint(centres).astype(np.intp), (*lead, k)).reshape(-1, k)
    flat = power.reshape(-1, n_bins)
    rows = np.arange(flat.shape[0])[:, None, None]
    half = np.broadcast_to(np.asarray(half_width, dtype=np.intp), (k,))
    exclude = half + 2 if exclude is None else np.broadcast_to(
        np.asarray(exclude, dtype=np.intp), (k,))
    peak_only = np.broadcast_to(np.asarray(require_peak, dtype=bool), (k,))
    widest = int(half.max())
    steps = np.arange(-widest - 1, widest + 2)
    inside = (centre - half - 1 >= 0) & (centre + half + 1 < n_bins)
    floor, floor_inside = _median_floors(flat, centre, exclude)
    inside &= floor_inside
    values = flat[rows, np.minimum(np.maximum(centre[..., None] + steps, 0), n_bins - 1)]
    core = values[..., 1:-1]
    peaks = (core >= values[..., :-2]) & (core >= values[..., 2:])
    within = np.abs(steps[1:-1]) <= half[:, None]  # (k, steps): each centre's own window
    candidates = np.where(within & (peaks | ~peak_only[:, None]), core, -1.0)
    peak = candidates.max(axis=-1)
    # with no candidate, or no power (a flat zero window, every bin a tied "peak"), the
    # centre itself (margin -inf): no line to report, and the harmonics of a comb are then
    # sought at the expected multiples
    offset = np.where(peak > 0, np.argmax(candidates, axis=-1) - widest, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        margin = 10.0 * np.log10(peak / floor)
    margin = np.where(inside & (peak > 0) & np.isfinite(margin), margin, -np.inf)
    shape = (*lead, k)
    return (centre + offset).reshape(shape), margin.reshape(shape)


def comb_evidence(
    power: np.ndarray, df: float, fault_hz: float | np.ndarray, slip: float, harmonics: int,
    every_harmonic: bool | np.ndarray = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evidence of a line and its harmonics in envelope spectra.

    Args:
        power: spectra, (..., bins), bins spaced ``df`` Hz from 0.
        df: bin spacing, Hz.
        fault_hz: expected fault frequency, Hz, or several (any shape s, judged in one
            pass): the results then carry s after the spectra's axes.
        slip: fractional search tolerance for the fundamental: the line found is the
            strongest peak within the bins a line within ``fault_hz·(1 ± slip)`` can peak in
            (its nearest bin), taken as far on both sides (at most one bin more on one). A
            floor of ±1 bin, as before 2026-12-17, made the FTF's
            tolerance ±8-16 % at 2 s and let a healthy window's noise peak 10 % off FTF
            alarm with its second harmonic on the torsional mode's hump (1 of 450 unseen
            windows; ``benchmarks/detection.py``).
        harmonics: how many harmonics (1 = the fundamental alone).
        every_harmonic: the comb's margin is its weakest harmonic's, not the median's: for an
            outer race defect (see :func:`~rotor_sim.dsp.bearing_findings.bearing_findings`);
            one for all, or one per fault frequency (shape s).
            Each harmonic h is then the largest bin within ±⌈h/2⌉ of h times the line found
            (rounding the fundamental to its bin puts it up to h/2 bins off), a flank of a
            line smeared past the window included; a noise valley counts as such, not as no
            evidence.

    Returns:
        ``(line_hz, margin_db, harmonic_db)``: the line found, shape (..., *s); the median
        (or least) of the harmonics' margins (each clipped at 0 dB); and each harmonic's
        margin, (..., *s, harmonics), -inf where no peak lies in its window (the
        fundamental's always a local maximum; harmonics h ≥ 2 with ``every_harmonic`` the
        window's largest bin).
    """
    shape = np.shape(fault_hz)
    k_expected = np.ravel(fault_hz) / df
    weakest = np.broadcast_to(np.ravel(every_harmonic), k_expected.shape)
    centre = np.rint(k_expected)
    half = np.maximum(np.rint(k_expected * (1 + slip)) - centre,
                      centre - np.rint(k_expected * (1 - slip))).astype(np.intp)
    k1, m1 = line_margins(power, k_expected, half)
    per_h = m1[..., None]
    if harmonics > 1:
        # The slip is in f_d itself: harmonic h sits at h times the line found, ± h/2 bins.
        # Every harmonic of every comb in one call, ordered (comb, harmonic).
        h = np.arange(2, harmonics + 1)
        half_h = np.where(weakest[:, None], -(-h // 2), np.maximum(h // 2, 1)).ravel()
        peak_only = np.repeat(~weakest, h.size)
        centres = (k1[..., None] * h).reshape(*k1.shape[:-1], -1)
        higher = line_margins(power, centres, half_h, require_peak=peak_only)[1]
        per_h = np.concatenate((per_h, higher.reshape(*k1.shape, h.size)), axis=-1)
    clipped = np.clip(per_h, 0.0, None)
    margin = np.where(weakest, clipped.min(axis=-1), np.median(clipped, axis=-1))
    lead = power.shape[:-1]
    return ((k1 * df).reshape((*lead, *shape)), margin.reshape((*lead, *shape)),
            per_h.reshape((*lead, *shape, harmonics)))
