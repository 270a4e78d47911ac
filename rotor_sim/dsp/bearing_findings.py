"""Bearing verdicts from squared envelope spectra over a kurtogram band bank.

Bearings (Randall & Antoni, MSSP 25 (2011), §3-4): the squared envelope spectrum (SES) is
computed in a bank of demodulation bands, the 1/3-binary tree of the fast kurtogram (Antoni
2007) down to ``max_level``, after removing the deterministic part of the signal:

- ``cpw`` (default): cepstral pre-whitening, which flattens gear, shaft and resonance lines
  at once (Smith & Randall, MSSP 64-65 (2015), found it the most reliable single
  pre-processing on the CWRU data);
- ``sync``: the harmonics of every known shaft notched out (what subtracting the
  time-synchronous average does at constant speed), keeping the resonances' shape.

Evidence for a component in one band is the margin in dB of the line at its fault frequency
f_d (searched within the slip tolerance; it must be a local maximum) and of the lines at
2·f_d, 3·f_d (searched at exact multiples of the line found) over the local noise floor, the
median of the neighbouring bins (±10 %). The component's ``margin_db`` is the median of those
margins, so one harmonic shared with another component's comb (3·BPFO ≈ 2·BPFI on many
bearings) neither makes nor breaks a verdict, and the fault line itself must also stand out
(``fundamental_db``). The band (and channel) is chosen once per window: the one where the
strongest component's evidence is largest, a kurtogram-like choice made on the diagnostic
target itself (cf. Smith, Fan, Peng, Borghesani & Randall, MSSP 2016). Every component is
then judged in that same band, so a line that merely happens to sit in some other band
cannot raise a second alarm. Sidebands (BPFI ± shaft, 2·BSF ± FTF) are measured and reported
but are not required: at constant load (CWRU 0 hp) they are often weak.

Thresholds: ``detect_db`` (6 dB) holds for well-averaged spectra (a 10 s record in 1 s
segments). A single window has one average per bin and noise alone reaches 6 dB often, so
the threshold rises to the margin a Gamma-distributed noise bin exceeds with chance
``false_alarm`` (11.2 dB for one average; :func:`noise_margin_db`), and a detection asks
``search_excess_db`` over that (the live node's 2.5 dB: the largest of the bins, bands and
slip searched stands over a single bin's quantile).
"""

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq
from scipy.special import gammaincc, gammainccinv, gammaincinv, gammaln

from rotor_sim.dsp.envelope import band_bins, ses_power
from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.findings import (
    BEARING_COMPONENTS,
    CAGE,
    INNER,
    MAX_LEVEL,
    OUTER,
    ROLLING,
    DiagnosisConfig,
    Finding,
    Level,
    characteristic_frequencies,
    level_for,
    too_short,
)
from rotor_sim.dsp.kurtogram import fast_kurtogram
from rotor_sim.dsp.line_evidence import MIN_LINE_BINS, comb_evidence, line_margins
from rotor_sim.dsp.prewhiten import whiten_spectrum


@dataclass(frozen=True)
class EnvelopeBank:
    """Squared envelope spectra of every band of the bank, after each pre-processing.

    Attributes:
        df: bin spacing, Hz.
        power: SES power, shape (rows, entries, bins), Welch-averaged (float32): a row per
            channel the bearings are judged on.
        mean_square: the squared envelope's mean (its 0 Hz line), (rows, entries),
            Welch-averaged: u², or without a unit after CPW, as ``power``'s root.
        bands: (low, high) Hz of each entry.
        methods: ``cpw`` or ``sync`` for each entry.
        averages: independent averages behind each bin (see :func:`effective_averages`).
        channels: the window's channel of each row.
    """

    df: float
    power: np.ndarray
    mean_square: np.ndarray
    bands: tuple[tuple[float, float], ...]
    methods: tuple[str, ...]
    averages: float
    channels: tuple[int, ...]


def bank_level(config: DiagnosisConfig, fs: float) -> int:
    """The band bank's finest level at ``fs`` Hz (the recording's rate, before any order
    tracking): ``config.max_level``, or deeper, until its bands are at most
    ``config.finest_band_hz`` wide; at most MAX_LEVEL.

    A review (2026-12-17): an outer race ringing at 3 kHz, found at 12 kHz in the 2-4 kHz
    band (12.8 dB), was healthy at 48 kHz (3.9 dB in the whole band), whose level-2 bands
    are 6 kHz wide and the lowest of them, reaching below 2·fmax, left out.
    """
    level = config.max_level
    if config.finest_band_hz is not None:
        level = max(level, math.ceil(math.log2(fs / 2 / config.finest_band_hz) - 1e-9))
    return min(level, MAX_LEVEL)


def band_counts(max_level: int) -> list[int]:
    """Bands per level of the 1/3-binary tree: 1, 2, 3, 4, 6, 8, ... up to 2**max_level."""
    return sorted({c for k in range(max_level + 1) for c in (2**k, 3 * 2 ** (k - 1) if k else 1)})


def prepare_spectra(
    spectrum: np.ndarray, n: int, fs: float, shafts_hz: tuple[float, ...], methods: tuple[str, ...],
    lines_cut: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The segment spectra after each pre-processing asked for.

    ``raw``: unchanged; ``cpw``: cepstral pre-whitening, of ``lines_cut`` if given (the same
    segments with the window's discrete lines cut first); ``sync``: the harmonics of every
    shaft in ``shafts_hz`` (Hz) notched out (±1.5 bins).
    """
    unknown = set(methods) - {"raw", "cpw", "sync"}
    if unknown:
        raise SignalError(f"preprocessing {sorted(unknown)}: allowed are raw, cpw, sync")
    prepared = {}
    for method in methods:
        if method == "raw":
            prepared[method] = spectrum
        elif method == "cpw":
            prepared[method] = whiten_spectrum(spectrum if lines_cut is None else lines_cut)
        else:
            freqs = np.arange(spectrum.shape[-1]) * (fs / n)
            notch = np.zeros(freqs.shape, dtype=bool)
            for f0 in shafts_hz:
                distance = np.abs(freqs - f0 * np.round(freqs / f0))
                notch |= (distance <= 1.5 * fs / n) & (freqs >= 0.5 * f0)
            prepared[method] = np.where(notch, 0.0, spectrum).astype(spectrum.dtype)
    return prepared


def envelope_bank(
    spectrum: np.ndarray,
    n: int,
    fs: float,
    fmax: float,
    shafts_hz: tuple[float, ...],
    max_level: int = 2,
    preprocessing: tuple[str, ...] = ("cpw",),
    bands: tuple[tuple[float, float], ...] | None = None,
    lines_cut: np.ndarray | None = None,
    channels: tuple[int, ...] | None = None,
) -> EnvelopeBank:
    """SES of a window in the band bank, after each pre-processing.

    Args:
        spectrum: rfft of the segments of the channels the bearings are judged on, shape
            (rows, segments, n // 2 + 1).
        n: samples per segment.
        fs: sample rate, Hz.
        fmax: highest envelope frequency needed, Hz; bands narrower than this are left out,
            and so are bands other than the whole band reaching below 2·fmax, where shaft and
            mesh lines dominate.
        shafts_hz: shaft speeds whose harmonics the ``sync`` pre-processing notches out, Hz.
        max_level: finest level of the tree.
        preprocessing: ``cpw``, ``sync`` and/or ``raw`` (see :func:`prepare_spectra`).
        bands: explicit (low, high) bands in Hz instead of the tree (e.g. a kurtogram's).
        lines_cut: ``spectrum`` with the window's discrete lines cut first, which ``cpw``
            whitens instead (:func:`prepare_spectra`).
        channels: the window's channel of each row (default: 0, 1, ...).
    """
    n_out = int(np.ceil(fmax * n / fs)) + 1
    prepared = prepare_spectra(spectrum, n, fs, shafts_hz, preprocessing, lines_cut)
    half_bins = spectrum.shape[-1] - 1
    powers, means, names, methods = [], [], [], []

    def add(band_spectra: np.ndarray) -> None:
        power, mean = ses_power(band_spectra, n, n_out)
        powers.append(power.mean(axis=-3))  # over the segments
        means.append(mean.mean(axis=-2))

    if bands is not None:
        for method, spec in prepared.items():
            for low, high in bands:
                k_lo, k_hi = band_bins((low, high), fs, n)
                if k_hi - k_lo + 1 < n_out:
                    continue
                add(spec[..., None, k_lo:k_hi])
                names.append((float(low), float(high)))
                methods.append(method)
    for count in band_counts(max_level) if bands is None else ():
        width = half_bins // count
        if width < n_out:
            break
        lows = np.arange(count) * width * fs / n
        keep = (lows >= 2.0 * fmax) | (count == 1)
        if not keep.any():
            continue
        for method, spec in prepared.items():
            blocks = spec[..., 1 : 1 + width * count].reshape((*spec.shape[:-1], count, width))
            add(blocks[..., keep, :])
            names += [(float(low), float(low + width * fs / n)) for low in lows[keep]]
            methods += [method] * int(keep.sum())
    if not powers:
        raise SignalError(
            f"window too short or fs = {fs} Hz too low for envelope analysis up to {fmax:.0f} Hz"
        )
    return EnvelopeBank(
        df=fs / n,
        power=np.concatenate(powers, axis=-2),
        mean_square=np.concatenate(means, axis=-1),
        bands=tuple(names),
        methods=tuple(methods),
        averages=effective_averages(spectrum.shape[-2]),
        channels=tuple(range(spectrum.shape[0])) if channels is None else tuple(channels),
    )


def kurtogram_bands(
    chans: np.ndarray, fs: float, fmax: float, max_level: int
) -> tuple[tuple[float, float], ...]:
    """The fast-kurtogram band of each channel (Antoni 2007), at least ``fmax`` Hz wide."""
    half = fs / 2.0
    finest = min(max_level, int(np.floor(np.log2(half / fmax))))
    return tuple(
        fast_kurtogram(channel, fs, max_level=finest, min_bandwidth_hz=fmax).band
        for channel in chans
    )




def effective_averages(segments: int, windows: int = 1) -> float:
    """Independent averages in a Welch mean of half-overlapping segments over ``windows``.

    Half-overlapping segments are far from independent; counting each after the first as
    half is the conservative rule used here.
    """
    return windows * (1.0 + 0.5 * (segments - 1))


def noise_margin_db(averages: float, false_alarm: float, floor_bins: int | None = None) -> float:
    """Margin over the median floor that a noise-only bin exceeds with chance ``false_alarm``.

    A bin of a spectrum of Gaussian noise averaged K times has power ~ Gamma(K, 1/K)
    (exponential for K = 1), so the ratio of its upper ``false_alarm`` quantile to the median
    is the margin noise alone reaches: 11.2 dB for K = 1 and 1e-4, 4.3 dB for K = 10.

    With ``floor_bins``, the floor is itself the median of that many noise bins, which
    scatters (about ±30 % for 12 single-average bins) and makes a given margin likelier: its
    log is taken as normal with the order statistic's spread, 1 / (2·sqrt(m)·f(med)·med)
    (f the Gamma density), and the margin solves E[P(X > t·M)] = ``false_alarm`` over it.
    """
    # Gamma(K, 1/K) through scipy.special (scipy.stats takes 1-2 s to import): quantiles
    # gammainc(c)inv(K, p) / K, survival gammaincc(K, K x)
    k = max(float(averages), 1.0)
    median = gammaincinv(k, 0.5) / k
    ratio = gammainccinv(k, false_alarm) / k / median
    if floor_bins is None:
        return 10.0 * np.log10(ratio)
    density = math.exp((k - 1) * math.log(median) - k * median + k * math.log(k) - gammaln(k))
    spread = 1.0 / (2.0 * math.sqrt(max(floor_bins, 1)) * density)
    nodes, weights = np.polynomial.hermite_e.hermegauss(32)
    floors = median * np.exp(spread / median * nodes)
    weights = weights / weights.sum()

    def excess(log_t: float) -> float:
        chance = weights @ gammaincc(k, k * math.exp(log_t) * floors)
        return math.log(max(chance, 1e-300)) - math.log(false_alarm)

    log_t = brentq(excess, math.log(ratio), math.log(ratio) + 6.0)
    return 10.0 * log_t / math.log(10.0)


def thresholds_db(
    config: DiagnosisConfig, averages: float, floor_bins: int | None = None
) -> tuple[float, float]:
    """(detect, fundamental) thresholds in dB for spectra with ``averages`` averages: the
    noise quantile of ``false_alarm`` for that many averages, plus ``search_excess_db`` for
    a detection, and at least ``detect_db`` and ``fundamental_db``.

    ``floor_bins``: the noise floor is the median of that many bins (see noise_margin_db).
    """
    floor = noise_margin_db(averages, config.false_alarm, floor_bins)
    return max(config.detect_db, floor + config.search_excess_db), max(config.fundamental_db,
                                                                       floor)


def bearing_findings(bank: EnvelopeBank, config: DiagnosisConfig, shaft_hz: float) -> list[Finding]:
    """Bearing verdicts from an envelope bank, all judged in the band of strongest evidence.

    A comb's margin is the median of its harmonics' margins, but for the outer race every
    harmonic must stand out: a defect on the stationary ring is struck alike by each
    roller, so its envelope is an unmodulated comb whose harmonics fall off slowly (Randall
    & Antoni, MSSP 25 (2011), their typical fault signals), while an inner race or roller
    defect, carried through the load zone, moves harmonic energy into sidebands and may
    leave one harmonic weak. The healthy model bearing's varying-compliance line at BPFO,
    where the mesh rings the housing (76-82 km/h, 40 km/h), stood at 9-19 dB in two of its
    first three harmonics and at 9 dB or less in the other: with the median 1 of 100 and 4
    of 150 healthy 2 s windows and 2 of 200 1 s ones alarmed, now none
    (``benchmarks/detection.py``). Each harmonic h ≥ 2 is the window's largest bin within
    ±⌈h/2⌉ (:func:`~rotor_sim.dsp.line_evidence.comb_evidence`): asking for a peak within
    ±1 took real combs' third harmonics for absent (of 90 loaded spalls with 2 % cage slip
    the median finds, 20 lost; now 1), and exempting such windows let noise valleys through.

    Args:
        bank: the window's (or running average's) envelope bank.
        config: thresholds and geometry.
        shaft_hz: speed of the shaft carrying the bearing, Hz.
    """
    frequencies = characteristic_frequencies(config, shaft_hz)
    modulation = {INNER: shaft_hz, ROLLING: frequencies[CAGE]}
    resolved = [c for c in BEARING_COMPONENTS
                if frequencies[c] / bank.df >= MIN_LINE_BINS * (1 - 1e-9)]
    findings = [too_short(c, frequencies[c], bank.df)
                for c in BEARING_COMPONENTS if c not in resolved]
    if not resolved:
        return findings
    # every comb in one pass: (rows, entries, comb)
    comb_hz, comb_db, comb_harmonics_db = comb_evidence(
        bank.power, bank.df, np.array([frequencies[c] for c in resolved]), config.slip,
        config.harmonics, every_harmonic=np.array([c == OUTER for c in resolved]))
    # the sidebands of every modulated comb in one call: (rows, entries, comb, -/+)
    grid = comb_db.shape[:-1]
    modulated = [i for i, c in enumerate(resolved) if c in modulation]
    comb_sidebands_db = np.zeros((*grid, len(modulated), 2))
    if modulated:
        steps = np.array([modulation[resolved[i]] for i in modulated]) / bank.df
        centres = comb_hz[..., modulated, None] / bank.df + steps[:, None] * [-1.0, 1.0]
        comb_sidebands_db = line_margins(bank.power, centres.reshape((*grid, -1)), 1,
                                         exclude=2)[1].reshape(comb_sidebands_db.shape)
    evidence = {
        component: (comb_hz[..., i], comb_db[..., i], comb_harmonics_db[..., i, :],
                    comb_sidebands_db[..., modulated.index(i), :] if i in modulated
                    else np.zeros((*grid, 0)))
        for i, component in enumerate(resolved)
    }
    detect_db, fundamental_db = thresholds_db(config, bank.averages)
    # (comb, rows, entries)
    usable = np.moveaxis(comb_harmonics_db[..., 0] >= fundamental_db, -1, 0)
    margins = np.moveaxis(comb_db, -1, 0)
    judged = np.array([config.bearing_channels is None or c in config.bearing_channels
                       for c in bank.channels])
    usable &= judged[None, :, None]
    scores = np.where(usable, margins, -np.inf)
    if not np.isfinite(scores).any():
        # no line stands out anywhere: show the strongest candidate
        scores = np.where(judged[None, :, None], margins, -np.inf)
    ch, entry = np.unravel_index(int(np.argmax(scores.max(axis=0))), scores.shape[1:])
    for i, (component, (line_hz, margin, per_h, sidebands)) in enumerate(evidence.items()):
        value = float(margin[ch, entry])
        detected = bool(usable[i, ch, entry] and value >= detect_db)
        findings.append(
            Finding(
                component=component,
                detected=detected,
                frequency_hz=float(line_hz[ch, entry]),
                expected_hz=frequencies[component],
                margin_db=value,
                level=level_for(value, detected, detect_db, config),
                threshold_db=detect_db,
                fundamental_threshold_db=fundamental_db,
                harmonics_db=tuple(float(m) for m in per_h[ch, entry]),
                sidebands_db=tuple(float(m) for m in sidebands[ch, entry]),
                band_hz=bank.bands[entry],
                method=bank.methods[entry],
                channel=int(bank.channels[ch]),
                sideband_hz=modulation.get(component),
            )
        )
    return _explained(findings)


def _explained(findings: list[Finding]) -> list[Finding]:
    """Read an FTF line together with the 2·BSF family: a rolling-element fault's.

    A defective roller is carried round at the cage speed through the load zone, so its
    2·BSF impacts are modulated at FTF and the envelope shows an FTF line as part of the
    rolling-element signature (Randall & Antoni, MSSP 25 (2011), §2.2); a cage fault alone
    shows FTF without 2·BSF. So a cage line detected beside a detected rolling element is
    cleared, and a cage line detected where the 2·BSF line or one of its FTF sidebands stands
    over its fundamental threshold is taken as the rolling element's: the load zone moves
    the comb's energy into those sidebands and random slip smears its higher harmonics, so
    the comb's median can stay under its threshold while the cage line stands 15-20 dB
    over (the engine's 1 mm roller defect at 150 km/h in 3 of 8 seeds: 2·BSF 9.6-11.8 dB,
    sidebands 11.5-13.7 dB, the FTF line 26.8-29.2 dB, against 11.2).
    """
    by_name = {f.component: f for f in findings}
    rolling, cage = by_name.get(ROLLING), by_name.get(CAGE)
    if rolling is None or cage is None or not cage.detected:
        return findings
    if not rolling.detected:
        family = max((x for x in (rolling.fault_line_db, *rolling.sidebands_db)
                      if not math.isnan(x)), default=-math.inf)
        if not family >= rolling.fundamental_threshold_db:
            return findings
        rolling = replace(
            rolling, detected=True, level=Level.WARN,
            method=f"{rolling.method}; found through the FTF line ({cage.margin_db:.1f} dB) "
                   f"with the 2xBSF family {family:.1f} dB over its floor")
    cleared = replace(
        cage, detected=False, level=Level.OK, method=f"{cage.method}; FTF explained by {ROLLING}"
    )
    return [cleared if f.component == CAGE else rolling if f.component == ROLLING else f
            for f in findings]


def envelope_fmax(config: DiagnosisConfig, shaft_hz: float) -> float:
    """Highest envelope frequency the bearing verdicts look at, Hz (harmonics + floor)."""
    bearing_only = replace(config, gear=None, polygon_orders=())
    top = max(characteristic_frequencies(bearing_only, shaft_hz).values())
    return (config.harmonics + 0.5) * top * 1.15
