"""Fault verdicts from a vibration window: one :class:`Finding` per component.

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
``false_alarm`` (11.2 dB for one average; :func:`noise_margin_db`).

Gear: the time-synchronous average (TSA) of each gear's shaft, from the window resampled at
equal shaft angles; a localized tooth fault (a root crack, a pit) disturbs one mesh per turn
and spreads energy over the whole sideband family h·f_m ± n·f_shaft, n = 1..sideband_orders,
which the TSA keeps and the non-synchronous noise it is judged against does not (Stewart 1977;
McFadden 1987; the NA4 residual of Zakrajsek et al. 1993; Samuel & Pines, JSV 282 (2005)).
Steady mesh tones are healthy.
Wheel polygon: the N x axle orders of the axle's time-synchronous average, judged against
the non-synchronous part at the same order (random rail irregularity and the resonances it
excites average out; a polygon, a shape of the wheel, does not).
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from scipy import fft as sfft
from scipy.optimize import brentq
from scipy.signal.windows import tukey
from scipy.stats import f as fdist
from scipy.stats import gamma

from rotor_sim.dsp.envelope import band_bins, ses_power
from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.kurtogram import fast_kurtogram
from rotor_sim.dsp.order_tracking import angular_resample
from rotor_sim.dsp.prewhiten import whiten_spectrum
from rotor_sim.dsp.signals import as_channels, check_rate, segments
from rotor_sim.model.kinematics import (
    COMPONENTS,
    BearingGeometry,
    bearing_frequencies,
    mesh_frequency,
)

GEAR, OUTER, INNER, ROLLING, CAGE, POLYGON = COMPONENTS
BEARING_COMPONENTS = (OUTER, INNER, ROLLING, CAGE)


class Level(IntEnum):
    """Alarm levels, numbered as ``diagnostic_msgs/DiagnosticStatus`` numbers them."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class GearMesh:
    """A gear pair: the pinion drives the gear on the axle (the bearing's shaft).

    Attributes:
        pinion_teeth: teeth on the pinion, z1.
        gear_teeth: teeth on the axle gear, z2.
    """

    pinion_teeth: int
    gear_teeth: int

    def __post_init__(self) -> None:
        if self.pinion_teeth < 1 or self.gear_teeth < 1:
            raise SignalError(
                f"gear teeth = {self.pinion_teeth}, {self.gear_teeth}: both must be >= 1"
            )

    def pinion_hz(self, axle_hz: float) -> float:
        """Pinion speed, Hz, for an axle speed in Hz."""
        return axle_hz * self.gear_teeth / self.pinion_teeth


@dataclass(frozen=True)
class DiagnosisConfig:
    """What to look for and how sure to be.

    Attributes:
        bearing: geometry of the bearing on the shaft whose speed is given; None skips bearings.
        gear: the gear pair, or None.
        polygon_orders: wheel polygon orders N to look for at N x axle speed (empty: none).
        slip: fractional tolerance on bearing frequencies (rollers slip 1-2 %).
        harmonics: harmonics of each bearing frequency used as evidence.
        detect_db: margin over the noise floor that counts as detected, dB.
        fundamental_db: least margin of the fault frequency's own line, dB.
        error_db: margin that raises ERROR rather than WARN, dB.
        segment_s: Welch segment length, s (resolution 1/segment_s Hz); None: at least 1 s
            and long enough for the lowest characteristic frequency (see segment_length).
        max_level: finest kurtogram level of the band bank (2**max_level bands).
        sideband_orders: sidebands ±n·f_shaft, n = 1..sideband_orders, around each mesh
            harmonic: the family a localized tooth fault fills (the gear verdict's evidence).
        sideband_detect_db: least margin of the sideband family's TSA energy over its noise
            share that counts as a gear fault, dB (calibrated on healthy synthetic windows:
            see :func:`gear_finding`).
        preprocessing: removals of the deterministic part the envelope bank uses
            (``cpw``, ``sync``, or ``raw`` for none).
        band_selection: ``evidence`` (the tree's band where the fault lines stand out most)
            or ``kurtogram`` (each channel's fast-kurtogram band, Antoni 2007).
        false_alarm: chance that one noise bin stands ``margin`` above its floor; with few
            averages (a single 1 s window) this, not ``detect_db``, sets the threshold
            (see :func:`noise_margin_db`).
        bearing_channels: indices of the channels the bearing verdicts are judged on (None:
            all). Bearing monitoring reads the radial direction of the load zone (ISO
            13373-1 and the bearing makers' guides: the accelerometer "in the load zone"):
            there a race or roller defect's impacts are strongest, while a healthy bearing's
            varying compliance (rollers entering and leaving the load zone; Sunnersjö, JSV
            58 (1978)) modulates the stiffness across the load most. On the simulated axle
            box that is the vertical channel: with all three channels 47 of 100 healthy
            windows alarmed on the outer race (the longitudinal channel), with the vertical
            one none (``benchmarks/detection.py``).
    """

    bearing: BearingGeometry | None = None
    gear: GearMesh | None = None
    polygon_orders: tuple[int, ...] = ()
    slip: float = 0.015
    harmonics: int = 3
    detect_db: float = 6.0
    fundamental_db: float = 6.0
    error_db: float = 12.0
    segment_s: float | None = None
    max_level: int = 2
    sideband_orders: int = 10
    sideband_detect_db: float = 11.0
    preprocessing: tuple[str, ...] = ("cpw",)
    band_selection: str = "evidence"
    false_alarm: float = 1e-4
    bearing_channels: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.band_selection not in ("evidence", "kurtogram"):
            raise SignalError(
                f"band_selection = {self.band_selection!r}: allowed are 'evidence', 'kurtogram'"
            )
        checks = {
            "slip": (self.slip, 0.0, 0.1),
            "false_alarm": (self.false_alarm, 0.0, 0.5),
            "harmonics": (self.harmonics, 0.5, 20),
            "max_level": (self.max_level, -0.5, 12),
        }
        for name, (value, low, high) in checks.items():
            if not low < value <= high:
                raise SignalError(f"{name} = {value!r}: must lie in ({low}, {high}]")
        if self.segment_s is not None and not self.segment_s > 0:
            raise SignalError(f"segment_s = {self.segment_s!r}: must be positive (or None)")
        if any(int(n) != n or n < 1 for n in self.polygon_orders):
            raise SignalError(f"polygon_orders = {self.polygon_orders}: whole numbers >= 1")
        if self.bearing_channels is not None and (
            not self.bearing_channels or any(int(c) != c or c < 0 for c in self.bearing_channels)
        ):
            raise SignalError(
                f"bearing_channels = {self.bearing_channels}: channel indices >= 0 (or None)"
            )

    def components(self) -> tuple[str, ...]:
        """The components this configuration can give a verdict on, in COMPONENTS order."""
        wanted = set()
        if self.bearing is not None:
            wanted.update(BEARING_COMPONENTS)
        if self.gear is not None:
            wanted.add(GEAR)
        if self.polygon_orders:
            wanted.add(POLYGON)
        return tuple(c for c in COMPONENTS if c in wanted)


@dataclass(frozen=True)
class Finding:
    """The verdict on one component for one window or recording.

    Attributes:
        component: one of ``COMPONENTS``.
        detected: margin_db >= threshold_db (and, for a bearing, the fault line itself
            stands out by the fundamental threshold).
        frequency_hz: the characteristic frequency, Hz: the line found, within tolerance of
            ``expected_hz`` (the strongest candidate even when not detected; the tolerance
            is ``slip`` of the frequency but at least one bin either side); for the gear,
            the mesh frequency, whose sidebands hold the evidence.
        expected_hz: the characteristic frequency from geometry and speed, Hz.
        sideband_hz: spacing of the sidebands in ``sidebands_db``, Hz: the shaft speed
            (BPFI), FTF (2·BSF), the speed of the shaft whose synchronous average holds
            the evidence (gear: the pinion or the axle); None where there are none.
        margin_db: evidence over the local noise floor, dB (see the module docstring).
        level: OK / WARN / ERROR for this window alone (see :class:`LevelTracker`).
        threshold_db: the margin that counts as detected for this window (``detect_db``, or
            more with few averages: :func:`thresholds_db`).
        harmonics_db: margin of each harmonic used, dB (bearings); of each channel's sideband
            family or single order, whichever was reported (gear); of each polygon order's
            line (wheel); -inf where none found.
        sidebands_db: margins of the sidebands, dB: BPFI ± shaft, 2·BSF ± FTF (reported, not
            required), or the gear's mesh sidebands h·f_m ± n·f_shaft in the spectrum.
        band_hz: demodulation band used, Hz (None for spectrum-based components).
        method: ``cpw``, ``sync``, ``raw``, ``synchronous average`` (the gear's sideband
            family, a polygon), ``synchronous average, order N`` (the gear's single
            sideband order N of ``sideband_hz``) or ``spectrum``.
        channel: the channel the evidence came from.
    """

    component: str
    detected: bool
    frequency_hz: float
    expected_hz: float
    margin_db: float
    level: Level = Level.OK
    threshold_db: float = float("nan")
    harmonics_db: tuple[float, ...] = ()
    sidebands_db: tuple[float, ...] = ()
    band_hz: tuple[float, float] | None = None
    method: str = ""
    channel: int = 0
    sideband_hz: float | None = None

    def as_dict(self) -> dict:
        """JSON-ready form (the keys of ``rotor-sim analyze --json``); no line found is None."""

        def number(value: float, digits: int) -> float | None:
            return round(float(value), digits) if np.isfinite(value) else None

        return {
            "component": self.component,
            "detected": bool(self.detected),
            "frequency_hz": number(self.frequency_hz, 3),
            "expected_hz": number(self.expected_hz, 3),
            "margin_db": number(self.margin_db, 2),
            "level": self.level.name,
            "threshold_db": number(self.threshold_db, 2),
            "harmonics_db": [number(m, 2) for m in self.harmonics_db],
            "sidebands_db": [number(m, 2) for m in self.sidebands_db],
            "band_hz": None if self.band_hz is None else [round(b, 1) for b in self.band_hz],
            "method": self.method,
            "channel": int(self.channel),
            "sideband_hz": None if self.sideband_hz is None else number(self.sideband_hz, 3),
        }


def characteristic_frequencies(config: DiagnosisConfig, shaft_hz: float) -> dict[str, float]:
    """Fundamental fault frequency of each configured component, Hz.

    Uses :mod:`rotor_sim.model.kinematics`. The rolling element's is 2·BSF (a defect strikes
    both races); the gear's is the mesh frequency; the polygon's is the lowest order's line.
    """
    out: dict[str, float] = {}
    if config.bearing is not None:
        f = bearing_frequencies(config.bearing, shaft_hz)
        out.update({OUTER: f.bpfo, INNER: f.bpfi, ROLLING: 2.0 * f.bsf, CAGE: f.ftf})
    if config.gear is not None:
        out[GEAR] = mesh_frequency(config.gear.gear_teeth, shaft_hz)
    if config.polygon_orders:
        out[POLYGON] = min(config.polygon_orders) * shaft_hz
    return out


# --------------------------------------------------------------------------- line margins

#: A line closer to 0 Hz than this many bins cannot be told from the spectrum's low end: its
#: component is reported unresolved (a longer window or ``segment_s`` resolves it).
MIN_LINE_BINS = 10


def _floor_offsets(centre_bin: float, exclude: int, min_half: int = 8) -> np.ndarray:
    """Bin offsets of the neighbours that make the noise floor around a line.

    ±10 % of the line's frequency (at least ``min_half`` bins) on each side, leaving out the
    ``exclude`` bins next to it where the line itself (and its leakage) lies.
    """
    half = max(int(0.1 * centre_bin), min_half, exclude + 4)
    offsets = np.arange(exclude + 1, half + 1)
    return np.concatenate((-offsets[::-1], offsets))


def line_margins(
    power: np.ndarray, centre_bins: np.ndarray, half_width: int, exclude: int | None = None,
    require_peak: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Strongest line near given centres and its margin over the local median floor.

    A line must be a local maximum inside the search window: the flank of a stronger line
    just outside it (a shaft sideband 4 Hz away, say) is not a line at the frequency sought.
    With ``require_peak`` False the window's largest bin counts, a flank included.

    Args:
        power: spectra, shape (..., bins) (power units).
        centre_bins: k centres per spectrum, shape broadcastable to (..., k).
        half_width: search ±half_width bins around each centre.
        exclude: bins either side of the centre kept out of the floor (default half_width + 2).
        require_peak: the line must be a local maximum (False: the window's largest bin).

    Returns:
        ``(peak_bin, margin_db)``, shape (..., k); margin is 10·log10(peak/floor), -inf where
        there is no local maximum (with ``require_peak``), no power, or the window or its
        floor runs off the spectrum.
    """
    lead, n_bins = power.shape[:-1], power.shape[-1]
    centres = np.asarray(centre_bins)
    k = centres.shape[-1] if centres.ndim else 1
    centre = np.broadcast_to(np.rint(centres).astype(np.intp), (*lead, k)).reshape(-1, k)
    flat = power.reshape(-1, n_bins)
    rows = np.arange(flat.shape[0])[:, None, None]
    exclude = half_width + 2 if exclude is None else exclude
    search = centre[..., None] + np.arange(-half_width - 1, half_width + 2)
    inside = (search.min(axis=-1) >= 0) & (search.max(axis=-1) < n_bins)
    floor = np.empty(centre.shape)
    for j in range(k):
        # Each centre's floor spans ±10 % of its own frequency: a 15 Hz line looked at
        # beside a 350 Hz one keeps a floor that fits on the spectrum.
        floor_idx = centre[:, j, None] + _floor_offsets(float(centre[:, j].max()), exclude)
        inside[:, j] &= (floor_idx.min(axis=-1) >= 1) & (floor_idx.max(axis=-1) < n_bins)
        floor[:, j] = np.median(flat[rows[:, 0], np.clip(floor_idx, 0, n_bins - 1)], axis=-1)
    values = flat[rows, np.clip(search, 0, n_bins - 1)]
    core = values[..., 1:-1]
    peaks = (core >= values[..., :-2]) & (core >= values[..., 2:])
    candidates = np.where(peaks | (not require_peak), core, -1.0)
    best = np.argmax(candidates, axis=-1)
    peak = np.take_along_axis(candidates, best[..., None], axis=-1)[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        margin = 10.0 * np.log10(peak / floor)
    margin = np.where(inside & (peak > 0) & np.isfinite(margin), margin, -np.inf)
    shape = (*lead, k)
    return (centre + best - half_width).reshape(shape), margin.reshape(shape)


def comb_evidence(
    power: np.ndarray, df: float, fault_hz: float, slip: float, harmonics: int,
    every_harmonic: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evidence of a line and its harmonics in envelope spectra.

    Args:
        power: spectra, (..., bins), bins spaced ``df`` Hz from 0.
        df: bin spacing, Hz.
        fault_hz: expected fault frequency, Hz.
        slip: fractional search tolerance for the fundamental.
        harmonics: how many harmonics (1 = the fundamental alone).
        every_harmonic: the comb's margin is its weakest harmonic's, not the median's: for an
            outer race defect (see :func:`bearing_findings`). Each harmonic h is then the
            largest bin within ±⌈h/2⌉ of h times the line found (rounding the fundamental to
            its bin puts it up to h/2 bins off), a flank of a line smeared past the window
            included; a noise valley counts as such, not as no evidence.

    Returns:
        ``(line_hz, margin_db, harmonic_db)``: the line found, shape (...); the median (or
        least) of the harmonics' margins (each clipped at 0 dB); and each harmonic's
        margin, (..., harmonics), -inf where no peak lies in its window (the fundamental's
        always a local maximum; harmonics h ≥ 2 with ``every_harmonic`` the window's
        largest bin).
    """
    k_expected = fault_hz / df
    half = max(int(np.ceil(slip * k_expected)), 1)
    k1, m1 = line_margins(power, np.array([k_expected]), half)
    per_harmonic = [m1]
    for h in range(2, harmonics + 1):
        # The slip is in f_d itself: harmonic h sits at h times the line found, ± h/2 bins.
        half_h = -(-h // 2) if every_harmonic else max(h // 2, 1)
        per_harmonic.append(
            line_margins(power, h * k1, half_h, require_peak=not every_harmonic)[1])
    per_h = np.concatenate(per_harmonic, axis=-1)
    clipped = np.clip(per_h, 0.0, None)
    margin = clipped.min(axis=-1) if every_harmonic else np.median(clipped, axis=-1)
    return k1[..., 0] * df, margin, per_h


# --------------------------------------------------------------------------- envelope bank


@dataclass(frozen=True)
class EnvelopeBank:
    """Squared envelope spectra of every band of the bank, after each pre-processing.

    Attributes:
        df: bin spacing, Hz.
        power: SES power, shape (channels, entries, bins), Welch-averaged (float32).
        bands: (low, high) Hz of each entry.
        methods: ``cpw`` or ``sync`` for each entry.
        averages: independent averages behind each bin (see :func:`effective_averages`).
    """

    df: float
    power: np.ndarray
    bands: tuple[tuple[float, float], ...]
    methods: tuple[str, ...]
    averages: float


def band_counts(max_level: int) -> list[int]:
    """Bands per level of the 1/3-binary tree: 1, 2, 3, 4, 6, 8, ... up to 2**max_level."""
    return sorted({c for k in range(max_level + 1) for c in (2**k, 3 * 2 ** (k - 1) if k else 1)})


def prepare_spectra(
    spectrum: np.ndarray, n: int, fs: float, shafts_hz: tuple[float, ...], methods: tuple[str, ...]
) -> dict[str, np.ndarray]:
    """The segment spectra after each pre-processing asked for.

    ``raw``: unchanged; ``cpw``: cepstral pre-whitening; ``sync``: the harmonics of every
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
            prepared[method] = whiten_spectrum(spectrum)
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
) -> EnvelopeBank:
    """SES of a window in the band bank, after each pre-processing.

    Args:
        spectrum: rfft of the window's segments, shape (channels, segments, n // 2 + 1).
        n: samples per segment.
        fs: sample rate, Hz.
        fmax: highest envelope frequency needed, Hz; bands narrower than this are left out,
            and so are bands other than the whole band reaching below 2·fmax, where shaft and
            mesh lines dominate.
        shafts_hz: shaft speeds whose harmonics the ``sync`` pre-processing notches out, Hz.
        max_level: finest level of the tree.
        preprocessing: ``cpw``, ``sync`` and/or ``raw`` (see :func:`prepare_spectra`).
        bands: explicit (low, high) bands in Hz instead of the tree (e.g. a kurtogram's).
    """
    n_out = int(np.ceil(fmax * n / fs)) + 1
    prepared = prepare_spectra(spectrum, n, fs, shafts_hz, preprocessing)
    half_bins = spectrum.shape[-1] - 1
    powers, names, methods = [], [], []
    if bands is not None:
        for method, spec in prepared.items():
            for low, high in bands:
                k_lo, k_hi = band_bins((low, high), fs, n)
                if k_hi - k_lo + 1 < n_out:
                    continue
                power = ses_power(spec[..., None, k_lo:k_hi], n, n_out).mean(axis=-3)
                powers.append(power)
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
            powers.append(ses_power(blocks[..., keep, :], n, n_out).mean(axis=-3))
            names += [(float(low), float(low + width * fs / n)) for low in lows[keep]]
            methods += [method] * int(keep.sum())
    if not powers:
        raise SignalError(
            f"window too short or fs = {fs} Hz too low for envelope analysis up to {fmax:.0f} Hz"
        )
    return EnvelopeBank(
        df=fs / n,
        power=np.concatenate(powers, axis=-2),
        bands=tuple(names),
        methods=tuple(methods),
        averages=effective_averages(spectrum.shape[-2]),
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


# --------------------------------------------------------------------------- verdicts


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
    k = max(float(averages), 1.0)
    median = gamma.median(k, scale=1 / k)
    ratio = gamma.isf(false_alarm, k, scale=1 / k) / median
    if floor_bins is None:
        return 10.0 * np.log10(ratio)
    spread = 1.0 / (2.0 * math.sqrt(max(floor_bins, 1)) * gamma.pdf(median, k, scale=1 / k))
    nodes, weights = np.polynomial.hermite_e.hermegauss(32)
    floors = median * np.exp(spread / median * nodes)
    weights = weights / weights.sum()

    def excess(log_t: float) -> float:
        chance = weights @ gamma.sf(math.exp(log_t) * floors, k, scale=1 / k)
        return math.log(max(chance, 1e-300)) - math.log(false_alarm)

    log_t = brentq(excess, math.log(ratio), math.log(ratio) + 6.0)
    return 10.0 * log_t / math.log(10.0)


def thresholds_db(
    config: DiagnosisConfig, averages: float, floor_bins: int | None = None
) -> tuple[float, float]:
    """(detect, fundamental) thresholds in dB for spectra with ``averages`` averages.

    ``floor_bins``: the noise floor is the median of that many bins (see noise_margin_db).
    """
    floor = noise_margin_db(averages, config.false_alarm, floor_bins)
    return max(config.detect_db, floor), max(config.fundamental_db, floor)


def _level(margin_db: float, detected: bool, config: DiagnosisConfig) -> Level:
    if not detected:
        return Level.OK
    return Level.ERROR if margin_db >= config.error_db else Level.WARN


def _unresolved(component: str, expected_hz: float, needs: str) -> Finding:
    """A component the window cannot judge (``needs``: what it lacks, e.g. length)."""
    return Finding(
        component=component,
        detected=False,
        frequency_hz=expected_hz,
        expected_hz=expected_hz,
        margin_db=float("nan"),
        method=f"unresolved: needs {needs}",
    )


def _too_short(component: str, expected_hz: float, df: float) -> Finding:
    """A component whose line is too close to 0 Hz at this resolution to be judged."""
    return _unresolved(component, expected_hz, f"segments of {MIN_LINE_BINS / expected_hz:.2f} "
                                                f"s, has {1.0 / df:.2f} s")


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
    (``benchmarks/detection.py``). Each harmonic h ≥ 2 is the window's largest bin within ±⌈h/2⌉
    (:func:`comb_evidence`): asking for a peak within ±1 took real combs' third harmonics
    for absent (of 90 loaded spalls with 2 % cage slip the median finds, 20 lost; now 1),
    and exempting such windows let noise valleys through.

    Args:
        bank: the window's (or running average's) envelope bank.
        config: thresholds and geometry.
        shaft_hz: speed of the shaft carrying the bearing, Hz.
    """
    frequencies = characteristic_frequencies(config, shaft_hz)
    modulation = {INNER: shaft_hz, ROLLING: frequencies[CAGE]}
    evidence = {}
    for component in BEARING_COMPONENTS:
        if frequencies[component] / bank.df < MIN_LINE_BINS * (1 - 1e-9):
            continue
        line_hz, margin, per_h = comb_evidence(
            bank.power, bank.df, frequencies[component], config.slip, config.harmonics,
            every_harmonic=component == OUTER,
        )
        sidebands = np.zeros((*margin.shape, 0))
        if component in modulation:
            step = modulation[component] / bank.df
            centres = line_hz[..., None] / bank.df + np.array([-step, step])
            sidebands = line_margins(bank.power, centres, 1, exclude=2)[1]
        evidence[component] = (line_hz, margin, per_h, sidebands)
    findings = [
        _too_short(c, frequencies[c], bank.df) for c in BEARING_COMPONENTS if c not in evidence
    ]
    if not evidence:
        return findings
    detect_db, fundamental_db = thresholds_db(config, bank.averages)
    usable = np.stack([e[2][..., 0] >= fundamental_db for e in evidence.values()])
    margins = np.stack([e[1] for e in evidence.values()])
    judged = np.ones(margins.shape[1], dtype=bool)
    if config.bearing_channels is not None:
        judged[:] = False
        judged[list(config.bearing_channels)] = True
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
                level=_level(value, detected, config),
                threshold_db=detect_db,
                harmonics_db=tuple(float(m) for m in per_h[ch, entry]),
                sidebands_db=tuple(float(m) for m in sidebands[ch, entry]),
                band_hz=bank.bands[entry],
                method=bank.methods[entry],
                channel=int(ch),
                sideband_hz=modulation.get(component),
            )
        )
    return _explained(findings)


def _explained(findings: list[Finding]) -> list[Finding]:
    """Clear a cage verdict whose FTF line belongs to a rolling-element fault.

    A defective roller is carried round at the cage speed through the load zone, so its
    2·BSF impacts are modulated at FTF and the envelope shows an FTF line as part of the
    rolling-element signature (Randall & Antoni, MSSP 25 (2011), §2.2); a cage fault alone
    shows FTF without 2·BSF.
    """
    by_name = {f.component: f for f in findings}
    rolling, cage = by_name.get(ROLLING), by_name.get(CAGE)
    if rolling is None or cage is None or not (rolling.detected and cage.detected):
        return findings
    cleared = replace(
        cage, detected=False, level=Level.OK, method=f"{cage.method}; FTF explained by {ROLLING}"
    )
    return [cleared if f is cage else f for f in findings]


#: Fewest whole revolutions of a gear's shaft for its synchronous average to mean anything.
MIN_REVOLUTIONS = 4


def sideband_orders(teeth: int, config: DiagnosisConfig, samples_per_rev: int) -> np.ndarray:
    """Shaft orders h·z ± n (h = 1..harmonics, n = 1..sideband_orders) below Nyquist.

    Orders on a mesh harmonic (n a multiple of z) are left out: they are the healthy mesh.
    """
    orders = {
        h * teeth + sign * n
        for h in range(1, config.harmonics + 1)
        for n in range(1, config.sideband_orders + 1)
        for sign in (-1, 1)
    }
    kept = [o for o in sorted(orders) if 0 < o < samples_per_rev // 2 and o % teeth]
    return np.array(kept, dtype=np.intp)


def angular_rate(fs: float, shaft_hz: float) -> int:
    """Samples per shaft turn of the synchronous average: the mean rate kept (orders below
    half of it can be judged)."""
    return max(round(fs / shaft_hz), 2)


#: Noise bins either side of an order in :func:`synchronous_orders`, at most. A lightly damped
#: resonance changes the spectrum within half an order at speed: at 294 km/h a healthy
#: window's pinion order 17 stood on a hump 11.4 dB over the mean of the 253 bins of half an
#: order (±65 Hz) either side and 5 dB over the nearest 32 (±16 Hz in a 2 s window).
NOISE_SPAN_BINS = 32

#: Fraction of a record that :func:`synchronous_orders` tapers when asked to (half at each
#: end): a split cosine bell (Tukey window; Bingham, Godfrey & Tukey, IEEE Trans. Audio
#: Electroacoustics 15 (1967)).
TAPER_FRACTION = 0.05


def synchronous_orders(
    chans: np.ndarray, fs: float, shaft_hz: float, orders: np.ndarray, taper: bool = False
) -> tuple[np.ndarray, np.ndarray, int] | None:
    """Energy at given shaft orders in the time-synchronous average, and the noise's share.

    The window is resampled at equal angles of the shaft
    (:func:`rotor_sim.dsp.order_tracking.angular_resample`) and averaged over whole
    revolutions (TSA; Stewart 1977, McFadden 1987). Over R whole turns the TSA's order o is
    bin o·R of the whole record's DFT, divided by R (Braun 1975): what stays is locked to
    that shaft. The noise each order is judged against is the mean of the m bins
    k = o·R + j nearest it, j ≠ 0 within half an order (-⌊(R - 1)/2⌋ .. ⌊R/2⌋, the
    fractional orders the average removes) and within ±NOISE_SPAN_BINS. With Gaussian
    noise, signal / noise at one order is F(2, 2·m). (The variance over turns of each
    turn's own DFT estimates the same share only for white noise: each turn's rectangular
    window leaks the strong low-order content of the rail into every order, and at 300 km/h
    that put the share of a healthy engine 20 dB above what its TSA held.) Non-synchronous
    lines within the span count as noise, so the share errs high.

    ``taper``: the record's ends are tapered first (TAPER_FRACTION, a split cosine bell).
    Untapered, the jump between the record's end and its start leaks the rail's band
    (0-400 Hz, 40-50 dB over the gear's orders at 300 km/h) into orders far above it as
    1/f²: at 300 km/h it put the share at pinion order 4 (519 Hz) 12 dB over the tapered
    spectrum's. A line on its order keeps its energy (the taper's mean is divided out) and
    leaks -32 dB into every other bin, which caps a margin near 32 dB. Bins stay all but
    uncorrelated (0.001 in power) and a line 1 bin off is still all but rejected, which a
    Hann window would not do (-8 dB at 1.15 bins: the healthy bearing's 5 x BPFO line,
    1.15 bins from pinion order 8 in 1 s at 146 km/h, then alarmed the gear).

    Args:
        chans: window, (channels, samples).
        fs: sample rate, Hz (or samples per turn).
        shaft_hz: the shaft's speed, Hz.
        orders: whole shaft orders (cycles per turn), shape (k,).
        taper: taper the record's ends (see above).

    Returns:
        ``(signal, noise, noise_bins)``: per channel and order, shape (channels, k), the
        TSA's energy and the noise's expected share of it (same units), and the m bins
        behind each share; None below MIN_REVOLUTIONS turns or when an order is not
        between 1 and half of :func:`angular_rate` (callers keep their orders inside).
    """
    resampled, per_rev, _ = angular_resample(chans, fs, shaft_hz,
                                             samples_per_rev=angular_rate(fs, shaft_hz))
    revs = resampled.shape[-1] // per_rev
    if (revs < MIN_REVOLUTIONS or orders.size == 0 or orders.min() < 1
            or orders.max() >= per_rev // 2):
        return None
    whole = resampled[..., : revs * per_rev]
    gain = 1.0
    if taper:
        window = tukey(whole.shape[-1], TAPER_FRACTION, sym=False)
        whole = whole * window
        gain = float(window.mean())
    power = np.abs(sfft.rfft(whole, axis=-1)) ** 2 / (revs * gain) ** 2
    offsets = np.arange(-min((revs - 1) // 2, NOISE_SPAN_BINS),
                        min(revs // 2, NOISE_SPAN_BINS) + 1)
    offsets = offsets[offsets != 0]
    signal = power[..., orders * revs]
    noise = power[..., orders[:, None] * revs + offsets].mean(axis=-1)
    return signal, noise, int(offsets.size)


def synchronous_sideband_energy(
    chans: np.ndarray, fs: float, shaft_hz: float, teeth: int, config: DiagnosisConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
    """Energy of a gear's mesh sideband orders in its time-synchronous average, and of noise.

    The tapered TSA of the gear's shaft (:func:`synchronous_orders`; these orders lie far
    above the rail's band) with the mesh harmonics removed and the orders h·z ± n kept,
    the residual signal of NA4 (Zakrajsek, Townsend & Decker, NASA TM-105950, 1993; Samuel
    & Pines, JSV 282 (2005) review): a localized tooth fault
    (crack, pit) disturbs one mesh per turn and spreads energy over the family n = 1..N,
    healthy teeth leave it at the noise.

    Returns:
        ``(signal, noise, orders, noise_bins)``: per channel and order, shape (channels,
        k), the TSA's energy and the noise's expected share of it (same units), the orders
        and the bins behind each share; None when the window holds fewer than
        MIN_REVOLUTIONS turns or no order fits.
    """
    orders = sideband_orders(teeth, config, angular_rate(fs, shaft_hz))
    energy = synchronous_orders(chans, fs, shaft_hz, orders, taper=True)
    if energy is None:
        return None
    signal, noise, noise_bins = energy
    return signal, noise, orders, noise_bins


def _ratio_db(signal: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """10·log10(signal / noise), -inf where a channel has neither (0/0: no signal)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = 10.0 * np.log10(signal / noise)
    return np.where(np.isnan(ratio), -np.inf, ratio)


def sideband_threshold_db(orders: int, noise_dof: int, false_alarm: float) -> float:
    """Margin of the TSA sideband energy over its noise share that noise alone reaches.

    With Gaussian noise each order of the TSA is a complex normal, so the family's energy
    over the noise estimate is F-distributed with (2·orders, 2·noise_dof) degrees of freedom.
    """
    return 10.0 * math.log10(fdist.isf(false_alarm, 2 * orders, 2 * noise_dof))


class _SidebandTest(NamedTuple):
    """One statistic of :func:`gear_finding` on one gear's sideband orders."""

    margins: np.ndarray  # dB, (channels, columns)
    summed: int  # orders summed into each margin
    noise_dof: int  # complex noise values per order behind each share
    shaft_hz: float
    orders: np.ndarray | None  # the order of each column; None: one column, the family


def gear_finding(
    chans: np.ndarray,
    fs: float,
    spectrum_power: np.ndarray,
    df: float,
    mesh_hz: float,
    shafts: tuple[tuple[float, int], ...],
    config: DiagnosisConfig,
    average: Callable[[str, np.ndarray, float], tuple[np.ndarray, int]] | None = None,
) -> Finding:
    """Gear verdict: the mesh sideband orders in the time-synchronous average of each gear.

    Two statistics on each gear's sideband orders (see :func:`synchronous_sideband_energy`),
    each judged against the F-distribution's ``false_alarm`` quantile shared out over every
    test (Bonferroni) and never below ``sideband_detect_db``:

    - the family: its TSA energy summed over the orders, over the noise share, per channel
      (a fault spreading over many sidebands), over the orders that are not whole orders
      of the axle (on the pinion of 14/63 teeth, the odd ones; the axle gear has no
      others and sums all of its own);
    - the strongest single order among those same orders: a fault whose response sits in
      a few sidebands (the 0.5 mm crack of the engine: one order 26-29 dB at 60-150 km/h,
      17 dB at 300 km/h). The pinion's orders the axle shares (its even ones) are left
      out: the wheels turn with the axle and a polygon fills single axle orders; so does,
      with the cage's slip, the healthy bearing's 5 x BPFO line at 36.08 axle orders
      (pinion order 8, up to 15 dB), which in the family summed over all orders brought
      1 s healthy windows at 144-148 km/h to 10.3 dB against the 11 dB floor (7.2 dB
      now). A fault on the pinion fills its odd orders as much as its even ones.

    The finding reports the statistic, gear and channel that stands furthest over its
    threshold. Healthy engine windows carry some shaft-locked content of their own, which
    noise statistics alone would call a fault: in 250 healthy 2 s windows at 40-320 km/h
    (``benchmarks/detection.py``, seeds 1000 + i of 100 and 3000 + i of 150 windows) the
    largest family margin of either gear is 7.5 dB (seed 3008, 55 km/h) and the largest
    single pinion odd order 10.8 dB (seed 1003, 48 km/h); in 200 1 s windows (seeds 1000 +
    i) 7.2 and 9.5 dB; all under the floor and the F quantile.

    Args:
        chans: window, (channels, samples).
        fs: sample rate, Hz (or samples per axle turn after order tracking).
        spectrum_power: power spectra (channels, bins), ``df`` Hz apart; the sidebands
            h·f_m ± k·f_shaft of the gear found are reported from them.
        df: bin spacing, Hz.
        mesh_hz: mesh frequency, Hz.
        shafts: (speed in Hz, teeth) of each gear's shaft: the pinion's, the axle's.
        config: thresholds, harmonics and sideband orders (``config.gear`` set).
        average: as for :func:`analyse` (``"gear"``: the energies, so the noise steadies).
    """
    axle_teeth = config.gear.gear_teeth
    tests: list[_SidebandTest] = []
    for shaft_hz, teeth in shafts:
        energy = synchronous_sideband_energy(chans, fs, shaft_hz, teeth, config)
        if energy is None:
            continue
        signal, noise, orders, noise_bins = energy
        windows = 1
        if average is not None:
            (signal, noise), windows = average(f"gear {teeth}", np.stack((signal, noise)),
                                               shaft_hz)
        noise_dof = noise_bins * windows  # complex noise values per order and channel
        own = (orders * axle_teeth) % teeth != 0
        kept = own if own.any() else np.ones_like(own)
        family = _ratio_db(signal[:, kept].sum(axis=-1, keepdims=True),
                           noise[:, kept].sum(axis=-1, keepdims=True))
        tests.append(_SidebandTest(family, int(kept.sum()), noise_dof, shaft_hz, None))
        if own.any():
            tests.append(_SidebandTest(_ratio_db(signal[:, own], noise[:, own]), 1, noise_dof,
                                       shaft_hz, orders[own]))
    if not tests:
        return _too_short(GEAR, mesh_hz, df)
    looked = sum(t.margins.size for t in tests)
    best: tuple[float, float, int, _SidebandTest, int] | None = None
    for test in tests:
        threshold = max(config.sideband_detect_db, sideband_threshold_db(
            test.summed, test.summed * test.noise_dof, config.false_alarm / looked))
        ch, col = np.unravel_index(int(np.argmax(test.margins)), test.margins.shape)
        value = float(test.margins[ch, col])
        if best is None or value - threshold > best[0] - best[1]:
            best = (value, threshold, int(ch), test, int(col))
    value, threshold, ch, test, col = best
    shaft_found, per_channel = test.shaft_hz, test.margins[:, col]
    method = "synchronous average" if test.orders is None else \
        f"synchronous average, order {test.orders[col]}"
    centres = np.array(
        [
            h * mesh_hz + sign * k * shaft_found
            for h in range(1, config.harmonics + 1)
            for k in range(1, config.sideband_orders + 1)
            for sign in (-1, 1)
        ]
    )
    sidebands = line_margins(spectrum_power[ch], centres / df, 1, exclude=2)[1]
    detected = value >= threshold
    return Finding(
        component=GEAR,
        detected=detected,
        frequency_hz=mesh_hz,
        expected_hz=mesh_hz,
        margin_db=value,
        level=_level(value, detected, config),
        threshold_db=threshold,
        harmonics_db=tuple(float(m) for m in per_channel),
        sidebands_db=tuple(float(m) for m in sidebands),
        method=method,
        channel=ch,
        sideband_hz=shaft_found,
    )


def polygon_finding(
    chans: np.ndarray,
    fs: float,
    axle_hz: float,
    config: DiagnosisConfig,
    average: Callable[[str, np.ndarray, float], tuple[np.ndarray, int]] | None = None,
) -> Finding:
    """Wheel polygon verdict: the N x axle lines that are locked to the axle's angle.

    A polygon is a shape of the wheel, so the force it makes repeats exactly every wheel
    (axle) turn: its orders survive the axle's time-synchronous average, which the random
    rail irregularity and the wheel/rail and axle-box resonances it excites do not (a
    resonance hump's peak in a single spectrum near N x axle speed is not phase-locked to
    the wheel). Each order's ``margin`` is its TSA energy over the noise share at that same
    order (:func:`synchronous_orders`), F(2, 2·m)-distributed for noise (m noise bins), and
    the threshold is that distribution's quantile at ``false_alarm`` shared over every order
    and channel looked at (Bonferroni). In 140 healthy engine windows at 40-320 km/h (seeds
    1000 + i of 40 and of 100 windows, ``benchmarks/detection.py``) the largest margin,
    11.1 dB (order 2, 306 km/h), stays 0.4 dB under its threshold; the amplitude spectrum's
    N x axle lines over their median floor alarmed in 38 of 100. The TSA is not tapered as
    the gear's is (the polygon's low orders lie in the rail's band, whose own level there
    outweighs its leakage): tapered, no polygon case missed now was found, healthy windows
    came up to 1 dB closer to their thresholds (a line at order 2.015 on the lateral
    channel, 172 km/h, seed 3070 of ``--healthy-seed 3000``: 1.7 -> 0.7 dB under) and the
    taper's -32 dB floor capped the high-order polygon's margins at 18-23 dB over them.

    An order on a pinion harmonic (n·z1/z2 a whole number: with 14/63 teeth, orders 9, 18,
    27, ...) is locked to the axle as well and cannot be told from the pinion's own lines
    (unbalance, mesh modulation): it is shown but not judged (-inf).
    """
    wanted = np.array(sorted(set(config.polygon_orders)), dtype=np.intp)
    nyquist = angular_rate(fs, axle_hz) // 2
    orders = wanted[wanted < nyquist]
    if orders.size == 0:
        return _unresolved(POLYGON, float(wanted.min() * axle_hz),
                           f"orders below {nyquist} at this rate and speed")
    energy = synchronous_orders(chans, fs, axle_hz, orders)
    if energy is None:
        turns = chans.shape[-1] / fs * axle_hz
        return _unresolved(POLYGON, float(orders.min() * axle_hz),
                           f"{MIN_REVOLUTIONS} axle turns, has {turns:.1f}")
    signal, noise, noise_bins = energy
    windows = 1
    if average is not None:
        (signal, noise), windows = average("polygon", np.stack((signal, noise)), axle_hz)
    with np.errstate(divide="ignore", invalid="ignore"):
        margins = 10.0 * np.log10(signal / noise)
    margins = np.where(np.isfinite(margins), margins, -np.inf)
    method = "synchronous average"
    if orders.size < wanted.size:
        method += "; above the angular Nyquist: orders " + ", ".join(
            f"{n:d}" for n in wanted[wanted >= nyquist])
    if config.gear is not None:
        shared = (orders * config.gear.pinion_teeth) % config.gear.gear_teeth == 0
        if shared.any():
            margins = np.where(shared, -np.inf, margins)
            method += "; not judged (pinion harmonics): orders " + ", ".join(
                f"{n:d}" for n in orders[shared]
            )
    ch, i = np.unravel_index(int(np.argmax(margins)), margins.shape)
    value = float(margins[ch, i])
    threshold = sideband_threshold_db(1, noise_bins * windows, config.false_alarm / margins.size)
    detected = value >= threshold
    return Finding(
        component=POLYGON,
        detected=detected,
        frequency_hz=float(orders[i] * axle_hz),
        expected_hz=float(orders[i] * axle_hz),
        margin_db=value,
        level=_level(value, detected, config),
        threshold_db=threshold,
        harmonics_db=tuple(float(m) for m in margins[ch]),
        method=method,
        channel=int(ch),
    )


def envelope_fmax(config: DiagnosisConfig, shaft_hz: float) -> float:
    """Highest envelope frequency the bearing verdicts look at, Hz (harmonics + floor)."""
    bearing_only = replace(config, gear=None, polygon_orders=())
    top = max(characteristic_frequencies(bearing_only, shaft_hz).values())
    return (config.harmonics + 0.5) * top * 1.15


def hann_power(spectrum: np.ndarray, n: int) -> np.ndarray:
    """Hann-windowed amplitude² spectrum from a rectangular-window rfft, segment-averaged.

    The periodic Hann window is the 3-tap convolution (-1/4, 1/2, -1/4) in frequency, so one
    FFT serves both the envelope bank and the spectrum.

    Args:
        spectrum: rfft of segments, (channels, segments, n // 2 + 1).
        n: samples per segment.

    Returns:
        Peak amplitude² of a sinusoid at each bin, (channels, n // 2 + 1).
    """
    windowed = 0.5 * spectrum
    windowed[..., 1:] -= 0.25 * spectrum[..., :-1]
    windowed[..., :-1] -= 0.25 * spectrum[..., 1:]
    windowed[..., 0] = 0.0  # the mean says nothing about faults
    return (np.abs(windowed) * (4.0 / n)).astype(np.float32).__pow__(2).mean(axis=-2)


@dataclass
class Analysis:
    """Everything behind a verdict, for plots and live topics.

    Attributes:
        findings: one per configured component.
        bank: the envelope bank (None without a bearing).
        spectrum_df: bin spacing of ``spectrum``, Hz.
        spectrum: Hann-windowed amplitude² spectrum (channels, bins) of the window.
        shaft_hz: shaft speed used, Hz.
    """

    findings: list[Finding]
    bank: EnvelopeBank | None
    spectrum_df: float
    spectrum: np.ndarray
    shaft_hz: float

    def envelope_spectrum(self) -> tuple[np.ndarray, np.ndarray, Finding] | None:
        """The squared envelope spectrum the bearing verdicts were judged on.

        Returns:
            ``(freqs_hz, amplitude, finding)``: frequencies from 0 Hz, the SES amplitude
            (u², or dimensionless after CPW) in the chosen band and channel, and a bearing
            finding naming that band, method and channel; None without a bearing or when
            every bearing line was unresolved.
        """
        if self.bank is None:
            return None
        for f in self.findings:
            if f.component in BEARING_COMPONENTS and f.band_hz is not None:
                entry = next(
                    i
                    for i, (band, method) in enumerate(
                        zip(self.bank.bands, self.bank.methods, strict=True)
                    )
                    if band == f.band_hz and method == f.method
                )
                power = self.bank.power[f.channel, entry]
                return np.arange(power.size) * self.bank.df, np.sqrt(power), f
        return None


def segment_length(config: DiagnosisConfig, fs: float, n_samples: int, shaft_hz: float) -> int:
    """Samples per Welch segment: ``segment_s``, or (None) enough for the lowest line.

    Automatic: at least 1 s, and long enough to put the lowest characteristic frequency
    MIN_LINE_BINS bins from 0 Hz; never longer than the window.
    """
    if config.segment_s is not None:
        seconds = config.segment_s
    else:
        lowest = [f for f in characteristic_frequencies(config, shaft_hz).values() if f > 0]
        seconds = max(1.0, MIN_LINE_BINS / min(lowest)) if lowest else 1.0
    return max(min(math.ceil(seconds * fs), n_samples), 16)


def analyse(
    x: np.ndarray,
    fs: float,
    shaft_hz: float,
    config: DiagnosisConfig,
    average: Callable[[str, np.ndarray, float], tuple[np.ndarray, int]] | None = None,
) -> Analysis:
    """All verdicts for one window at constant speed.

    Args:
        x: window, (samples,) or (samples, channels), any unit (e.g. m/s² or g).
        fs: sample rate, Hz.
        shaft_hz: speed of the shaft carrying the bearing (the axle), Hz.
        config: what to look for.
        average: called as ``average(name, power, shaft_hz)`` for the envelope bank's power
            (``"bank"``), the spectrum's (``"spectrum"``) and the synchronous energies and
            noise shares of the polygon orders (``"polygon"``) and each gear (``"gear z"``);
            returns what to judge and how many windows it averages (the :class:`Diagnoser`
            passes its running mean).

    Raises:
        SignalError: bad window, rate or speed, or nothing configured.
    """
    chans = as_channels(x)
    fs = check_rate(fs)
    shaft_hz = check_rate(shaft_hz, "shaft_hz")
    if not config.components():
        raise SignalError("nothing to diagnose: give a bearing, a gear or polygon orders")
    if config.bearing_channels is not None and max(config.bearing_channels) >= chans.shape[0]:
        raise SignalError(
            f"bearing_channels = {config.bearing_channels}: the window has "
            f"{chans.shape[0]} channel(s), indices 0 to {chans.shape[0] - 1}"
        )
    n = segment_length(config, fs, chans.shape[1], shaft_hz)
    frequencies = characteristic_frequencies(config, shaft_hz)
    shortest_s = MIN_LINE_BINS / max(frequencies.values())
    if n < shortest_s * fs:
        raise SignalError(
            f"window of {chans.shape[1] / fs:.3f} s is too short to resolve any fault line at "
            f"shaft_hz = {shaft_hz} (needs at least {shortest_s:.3f} s)"
        )
    segs = segments(chans.astype(np.float32), n)
    spectrum = sfft.rfft(segs - segs.mean(axis=-1, keepdims=True), axis=-1)
    shafts = (shaft_hz,)
    if config.gear is not None:
        shafts = (config.gear.pinion_hz(shaft_hz), shaft_hz)
    findings: list[Finding] = []
    bank = None
    if config.bearing is not None:
        fmax = envelope_fmax(config, shaft_hz)
        bands = None
        if config.band_selection == "kurtogram":
            bands = kurtogram_bands(chans, fs, fmax, config.max_level)
        bank = envelope_bank(
            spectrum, n, fs, fmax, shafts, config.max_level, config.preprocessing, bands
        )
        if average is not None:
            power, windows = average("bank", bank.power, shaft_hz)
            bank = replace(bank, power=power, averages=effective_averages(segs.shape[-2], windows))
        findings += bearing_findings(bank, config, shaft_hz)
    power = hann_power(spectrum, n)
    if average is not None:
        power, _ = average("spectrum", power, shaft_hz)
    df = fs / n
    if config.polygon_orders:
        findings.append(polygon_finding(chans, fs, shaft_hz, config, average))
    if config.gear is not None:
        # An inner-race defect and a wheel polygon turn with the axle: both load the mesh
        # once per axle turn or N times, which puts axle-locked sidebands around it. With
        # either found, only the pinion can speak for the gear.
        axle_found = any(f.component in (INNER, POLYGON) and f.detected for f in findings)
        teeth = (config.gear.pinion_teeth, config.gear.gear_teeth)
        gear_shafts = tuple(zip(shafts, teeth, strict=True))
        if axle_found:
            gear_shafts = gear_shafts[:1]
        findings.append(
            gear_finding(chans, fs, power, df, frequencies[GEAR], gear_shafts, config, average)
        )
    order = {c: i for i, c in enumerate(COMPONENTS)}
    findings.sort(key=lambda f: order[f.component])
    return Analysis(findings, bank, df, power, shaft_hz)


def diagnose(x: np.ndarray, fs: float, shaft_hz: float, config: DiagnosisConfig) -> list[Finding]:
    """One :class:`Finding` per configured component for a window or a whole recording.

    See :func:`analyse` for the arguments; this returns only the findings.
    """
    return analyse(x, fs, shaft_hz, config).findings


def analyse_tracked(
    x: np.ndarray,
    fs: float,
    config: DiagnosisConfig,
    shaft_hz: float | np.ndarray | None = None,
    tacho_times: np.ndarray | None = None,
    average: Callable[[str, np.ndarray, float], tuple[np.ndarray, int]] | None = None,
) -> Analysis:
    """:func:`analyse` at constant or varying speed, order-tracking the window when needed.

    Args:
        x: window, (samples,) or (samples, channels).
        fs: sample rate, Hz.
        config: what to look for.
        shaft_hz: axle speed, Hz: a constant, or one value per sample. When it varies by more
            than a tenth of the slip tolerance the window is resampled at equal shaft angles
            (:func:`rotor_sim.dsp.order_tracking.angular_resample`), analysed in orders and
            reported in Hz at the mean speed.
        tacho_times: once-per-rev pulse times, s from the first sample, instead of shaft_hz.
        average: as for :func:`analyse`.

    Raises:
        SignalError: bad window (every channel constant among them), rate or speed, or no
            speed.
    """
    chans = as_channels(x)
    # Only an all-flat window is refused: one flat channel beside live ones (a model axis
    # without motion) is judged as having no signal.
    flat = np.flatnonzero(np.ptp(chans, axis=1) == 0)
    if flat.size == len(chans):
        raise SignalError(f"channel {', '.join(map(str, flat))} constant at "
                          f"{chans[flat[0], 0]:g}: a flat line (sensor dead or disconnected?)")
    fs = check_rate(fs)
    if shaft_hz is None and tacho_times is None:
        raise SignalError("no shaft speed: give shaft_hz or tacho_times")
    varying = tacho_times is not None or (
        np.ndim(shaft_hz) > 0
        and np.ptp(shaft_hz) > 0.1 * config.slip * abs(float(np.mean(shaft_hz)))
    )
    if not varying:
        return analyse(chans.T, fs, float(np.mean(shaft_hz)), config, average)
    resampled, per_rev, mean_hz = angular_resample(chans, fs, shaft_hz, tacho_times)
    return _orders_to_hz(analyse(resampled.T, float(per_rev), 1.0, config, average), mean_hz)


def verdict(findings: list[Finding]) -> list[str]:
    """Names of the components detected, in COMPONENTS order (empty: healthy)."""
    return [f.component for f in findings if f.detected]


# --------------------------------------------------------------------------- live use


class LevelTracker:
    """OK / WARN / ERROR per component with hysteresis across successive windows.

    A level rises only after ``raise_after`` consecutive windows at or above it, and falls
    only after ``clear_after`` consecutive windows whose margin is ``hysteresis_db`` below
    that level's threshold, so a margin hovering at a threshold does not make the level flicker.
    """

    def __init__(
        self,
        warn_db: float = 6.0,
        error_db: float = 12.0,
        hysteresis_db: float = 2.0,
        raise_after: int = 2,
        clear_after: int = 3,
    ) -> None:
        if not warn_db <= error_db:
            raise ValueError(f"warn_db = {warn_db} must not exceed error_db = {error_db}")
        self.thresholds = {Level.WARN: warn_db, Level.ERROR: error_db}
        self.hysteresis_db = hysteresis_db
        self.raise_after = max(int(raise_after), 1)
        self.clear_after = max(int(clear_after), 1)
        self._level: dict[str, Level] = {}
        self._up: dict[str, int] = {}
        self._down: dict[str, int] = {}

    def level(self, component: str) -> Level:
        """The current level of a component (OK before any window)."""
        return self._level.get(component, Level.OK)

    def update(self, component: str, margin_db: float, detected: bool = True) -> Level:
        """Feed one window's margin; returns the component's level after it."""
        current = self.level(component)
        raw = Level.OK
        if detected:
            for lvl in (Level.ERROR, Level.WARN):
                if margin_db >= self.thresholds[lvl]:
                    raw = lvl
                    break
        if raw > current:
            self._up[component] = self._up.get(component, 0) + 1
            self._down[component] = 0
            if self._up[component] >= self.raise_after:
                self._level[component] = raw
                self._up[component] = 0
            return self.level(component)
        self._up[component] = 0
        still = detected and margin_db >= self.thresholds.get(current, 0.0) - self.hysteresis_db
        if current > Level.OK and not still:
            self._down[component] = self._down.get(component, 0) + 1
            if self._down[component] >= self.clear_after:
                self._level[component] = Level(current - 1)
                self._down[component] = 0
        else:
            self._down[component] = 0
        return self.level(component)


class Diagnoser:
    """Stateful diagnostics for a stream of windows: call :meth:`update` once per window.

    Keeps a running mean, over the last ``average_windows`` windows at the same rate, length
    and speed (within a quarter of the slip tolerance), of the envelope bank and the spectrum,
    which steadies the noise floor the way a longer record would; and a :class:`LevelTracker`
    for the alarm levels. A speed change restarts the mean.

    Example::

        diagnoser = Diagnoser(DiagnosisConfig(bearing=geometry))
        for window in windows:                       # (samples, channels), m/s²
            findings = diagnoser.update(window, fs=25600.0, shaft_hz=axle_hz)
    """

    def __init__(
        self,
        config: DiagnosisConfig,
        average_windows: int = 4,
        tracker: LevelTracker | None = None,
    ) -> None:
        self.config = config
        self.average_windows = max(int(average_windows), 1)
        self.tracker = tracker or LevelTracker(config.detect_db, config.error_db)
        self._means: dict[str, tuple[np.ndarray, float, int]] = {}
        self.last: Analysis | None = None

    def reset(self) -> None:
        """Forget the running average and the levels (e.g. after a speed step)."""
        self._means = {}
        self.tracker = LevelTracker(self.config.detect_db, self.config.error_db)

    def update(
        self,
        window: np.ndarray,
        fs: float,
        shaft_hz: float | np.ndarray | None = None,
        tacho_times: np.ndarray | None = None,
    ) -> list[Finding]:
        """Verdicts after one more window; each Finding's ``level`` has the hysteresis applied.

        Args:
            window: (samples,) or (samples, channels), any unit.
            fs: sample rate, Hz.
            shaft_hz: axle speed, Hz: a constant, or one value per sample when it varies
                (the window is then order-tracked first).
            tacho_times: once-per-rev pulse times, s from the window's first sample, instead
                of ``shaft_hz``.

        Raises:
            SignalError: bad window, rate or speed (the caller warns and skips the window).
        """
        analysis = analyse_tracked(window, fs, self.config, shaft_hz, tacho_times, self._average)
        findings = []
        for f in analysis.findings:
            level = self.tracker.update(f.component, f.margin_db, f.detected)
            findings.append(replace(f, level=level))
        analysis.findings = findings
        self.last = analysis
        return findings

    def _average(self, name: str, power: np.ndarray, shaft_hz: float) -> tuple[np.ndarray, int]:
        """Running mean of the last ``average_windows`` powers at the same grid and speed."""
        previous = self._means.get(name)
        same = (
            previous is not None
            and previous[0].shape == power.shape
            and abs(previous[1] - shaft_hz) <= 0.25 * self.config.slip * shaft_hz
        )
        if not same:
            self._means[name] = (power, shaft_hz, 1)
            return power, 1
        mean, _, count = previous
        count = min(count + 1, self.average_windows)
        mean = mean + (power - mean) / count
        self._means[name] = (mean, shaft_hz, count)
        return mean, count


def _orders_to_hz(analysis: Analysis, shaft_hz: float) -> Analysis:
    """An analysis made in orders (shaft_hz = 1) expressed in Hz at the mean speed."""

    def scaled(band: tuple[float, float] | None) -> tuple[float, float] | None:
        return None if band is None else (band[0] * shaft_hz, band[1] * shaft_hz)

    findings = [
        replace(
            f,
            frequency_hz=f.frequency_hz * shaft_hz,
            expected_hz=f.expected_hz * shaft_hz,
            band_hz=scaled(f.band_hz),
            sideband_hz=None if f.sideband_hz is None else f.sideband_hz * shaft_hz,
        )
        for f in analysis.findings
    ]
    bank = analysis.bank
    if bank is not None:
        bank = replace(bank, df=bank.df * shaft_hz, bands=tuple(scaled(b) for b in bank.bands))
    return Analysis(findings, bank, analysis.spectrum_df * shaft_hz, analysis.spectrum, shaft_hz)
