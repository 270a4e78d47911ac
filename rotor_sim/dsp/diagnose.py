"""Fault verdicts from a vibration window: one :class:`~rotor_sim.dsp.findings.Finding` per
component.

:func:`analyse` runs the bearing verdicts on envelope spectra
(:mod:`rotor_sim.dsp.bearing_findings`) and the gear and wheel polygon verdicts on
synchronous averages (:mod:`rotor_sim.dsp.synchronous`) on one window at constant speed;
:func:`analyse_tracked` resamples a window at varying speed to the axle's angle first;
:class:`LevelTracker` and :class:`Diagnoser` carry levels and running means across the
successive windows of a live stream.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy import fft as sfft

from rotor_sim.dsp.bearing_findings import (
    EnvelopeBank,
    bank_level,
    bearing_findings,
    effective_averages,
    envelope_bank,
    envelope_fmax,
    kurtogram_bands,
)
from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.findings import (
    BEARING_COMPONENTS,
    GEAR,
    INNER,
    POLYGON,
    DiagnosisConfig,
    Finding,
    Level,
    characteristic_frequencies,
    error_threshold_db,
    level_for,
)
from rotor_sim.dsp.line_evidence import MIN_LINE_BINS
from rotor_sim.dsp.order_tracking import angular_resample
from rotor_sim.dsp.prewhiten import remove_discrete_lines
from rotor_sim.dsp.signals import (
    MAX_RATE_HZ,
    MAX_SHAFT_HZ,
    SHAFT_HINT,
    as_channels,
    check_rate,
    segments,
)
from rotor_sim.dsp.synchronous import ShaftRecords, gear_finding, polygon_finding
from rotor_sim.model.kinematics import (
    COMPONENTS,
)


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
        """The squared envelope spectrum the bearing verdicts were judged on, relative to
        the squared envelope's mean: without a unit, and the same whatever the band's gain,
        the pre-whitening or the segment length (a line of 0.5 is a modulation of half the
        mean).

        Returns:
            ``(freqs_hz, amplitude, finding)``: frequencies from 0 Hz, the SES amplitude over
            the mean square in the chosen band and channel, and a bearing finding naming
            that band, method and channel; None without a bearing or when every bearing
            line was unresolved.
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
                row = self.bank.channels.index(f.channel)
                power = self.bank.power[row, entry]
                relative = np.sqrt(power) / self.bank.mean_square[row, entry]
                return np.arange(power.size) * self.bank.df, relative, f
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


def _bearing_verdicts(
    chans: np.ndarray,
    segs: np.ndarray,
    spectrum: np.ndarray,
    fs: float,
    shaft_hz: float,
    shafts: tuple[float, ...],
    config: DiagnosisConfig,
    average: Callable[[str, np.ndarray, float], tuple[np.ndarray, int]] | None,
) -> tuple[EnvelopeBank, list[Finding]]:
    """The envelope bank of a window and the bearing verdicts on it (see :func:`analyse`).

    Args:
        chans: the window, (channels, samples).
        segs: its segments, (channels, segments, n).
        spectrum: their rfft.
        fs, shaft_hz, config, average: as for :func:`analyse`.
        shafts: the shafts' speeds (Hz) whose harmonics the ``sync`` pre-processing notches.
    """
    n = segs.shape[-1]
    # The bank holds the channels the bearings are judged on only (the live node's
    # one load channel: a third of the work), in the window's order.
    rows = None if config.bearing_channels is None else \
        tuple(sorted(set(config.bearing_channels)))
    fmax = envelope_fmax(config, shaft_hz)
    level = bank_level(config, fs)
    bands = None
    if config.band_selection == "kurtogram":
        bands = kurtogram_bands(chans, fs, fmax, level)  # every channel's
    lines_cut = None
    # With the segment as long as the window, CPW sets each bin's magnitude to one
    # whether its line was cut or not: nothing to do (the live node's 1 s windows).
    if config.line_removal_db is not None and "cpw" in config.preprocessing \
            and n < chans.shape[-1]:
        judged = chans if rows is None else chans[list(rows)]
        random_part = segments(
            remove_discrete_lines(judged, config.line_removal_db).astype(np.float32), n)
        lines_cut = sfft.rfft(random_part - random_part.mean(axis=-1, keepdims=True),
                              axis=-1)
    bank = envelope_bank(spectrum if rows is None else spectrum[list(rows)], n, fs, fmax,
                         shafts, level, config.preprocessing, bands, lines_cut,
                         rows)
    if average is not None:
        power, windows = average("bank", bank.power, shaft_hz)
        bank = replace(bank, power=power, averages=effective_averages(segs.shape[-2], windows))
    return bank, bearing_findings(bank, config, shaft_hz)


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
    fs = check_rate(fs, high=MAX_RATE_HZ)
    shaft_hz = check_rate(shaft_hz, "shaft_hz", MAX_SHAFT_HZ, SHAFT_HINT)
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
    shafts = (shaft_hz,)
    if config.gear is not None:
        shafts = (config.gear.pinion_hz(shaft_hz), shaft_hz)
    # the synchronous records on the worker thread while the bearings are judged here: the
    # polygon's (untapered), then each gear's, in the order they are used
    records = ShaftRecords(chans, fs)
    records.compute_ahead([(shaft_hz, False)] * bool(config.polygon_orders)
                          + [(hz, True) for hz in shafts] * (config.gear is not None))
    try:
        segs = segments(chans.astype(np.float32), n)
        spectrum = sfft.rfft(segs - segs.mean(axis=-1, keepdims=True), axis=-1)
        bank, findings = None, []
        if config.bearing is not None:
            bank, findings = _bearing_verdicts(chans, segs, spectrum, fs, shaft_hz, shafts, config,
                                               average)
        power = hann_power(spectrum, n)
        if average is not None:
            power, _ = average("spectrum", power, shaft_hz)
        df = fs / n
        if config.polygon_orders:
            findings.append(polygon_finding(records, shaft_hz, config, average))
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
                gear_finding(records, power, df, frequencies[GEAR], gear_shafts, config, average)
            )
        order = {c: i for i, c in enumerate(COMPONENTS)}
        findings.sort(key=lambda f: order[f.component])
        return Analysis(findings, bank, df, power, shaft_hz)
    finally:
        records.close()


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
    # the bank's depth from the rate in Hz: per_rev x mean_hz is fs only to a rounding
    # (25 610 Hz at 25.01 Hz), which took 25.6 kHz windows a level deeper (a review)
    config = replace(config, max_level=bank_level(config, fs), finest_band_hz=None)
    return _orders_to_hz(analyse(resampled.T, float(per_rev), 1.0, config, average), mean_hz)




class LevelTracker:
    """OK / WARN / ERROR per component with hysteresis across successive windows.

    A window's own level is :func:`~rotor_sim.dsp.findings.level_for` its finding: WARN when
    detected (at the finding's ``threshold_db``), ERROR well over that. A level rises only
    after ``raise_after`` consecutive windows at or above it, and falls only after
    ``clear_after`` consecutive windows that no longer hold it: a window holds a level while
    its margin is at most ``hysteresis_db`` under that level's threshold and, for a bearing,
    its fault line still stands ``fundamental_db`` over its floor (raising may ask more of
    the line: the noise quantile of a single window), or with many averages, where that
    quantile is lower, ``hysteresis_db`` under its threshold. So a margin hovering at a
    threshold does not make the level flicker (a fault held at WARN by 14 dB against 13
    stays WARN through windows of 12 dB), and a comb whose fault line has gone does not hold
    it. With the line held to its raising threshold (11.2 dB in 1 s windows) less 2 dB, the
    seed's inner race at 61.7 km/h, its line at 9.8 dB in the median window, flipped OK/WARN
    7 times in 60 s live and was WARN in 44 of 120 windows; so, once in 60 s and 92 of 120
    (a review's log).
    """

    def __init__(self, config: DiagnosisConfig, hysteresis_db: float = 2.0,
                 raise_after: int = 2, clear_after: int = 3) -> None:
        self.config = config
        self.hysteresis_db = hysteresis_db
        self.raise_after = max(int(raise_after), 1)
        self.clear_after = max(int(clear_after), 1)
        self._level: dict[str, Level] = {}
        self._up: dict[str, int] = {}
        self._down: dict[str, int] = {}

    def level(self, component: str) -> Level:
        """The current level of a component (OK before any window)."""
        return self._level.get(component, Level.OK)

    def clear(self) -> None:
        """Every component back to OK (a new stream)."""
        self._level, self._up, self._down = {}, {}, {}

    def holds(self, finding: Finding, level: Level) -> bool:
        """Whether ``finding`` is within the hysteresis of ``level``'s thresholds."""
        threshold = finding.threshold_db if level == Level.WARN else \
            error_threshold_db(finding.threshold_db, self.config)
        line_ok = math.isnan(finding.fundamental_threshold_db) or finding.fault_line_db >= min(
            self.config.fundamental_db, finding.fundamental_threshold_db - self.hysteresis_db)
        return finding.margin_db >= threshold - self.hysteresis_db and line_ok

    def update(self, finding: Finding) -> Level:
        """Feed one window's finding; returns its component's level after it."""
        component, current = finding.component, self.level(finding.component)
        raw = level_for(finding.margin_db, finding.detected, finding.threshold_db, self.config)
        if raw > current:
            self._up[component] = self._up.get(component, 0) + 1
            self._down[component] = 0
            if self._up[component] >= self.raise_after:
                self._level[component] = raw
                self._up[component] = 0
            return self.level(component)
        self._up[component] = 0
        if current > Level.OK and not self.holds(finding, current):
            self._down[component] = self._down.get(component, 0) + 1
            if self._down[component] >= self.clear_after:
                self._level[component] = Level(current - 1)
                self._down[component] = 0
        else:
            self._down[component] = 0
        return self.level(component)


class Diagnoser:
    """Stateful diagnostics for a stream of windows: call :meth:`update` once per window.

    Keeps a running mean of the envelope bank and the spectrum over windows at the same
    rate, length and speed (within a quarter of the slip tolerance): the mean of the first
    ``average_windows``, then each new window weighted 1/``average_windows`` (an exponential
    mean, whose old windows fade rather than drop out), which steadies the noise floor the way
    a longer record would; and a :class:`LevelTracker` for the alarm levels. A speed change
    restarts the mean. Thresholds count ``average_windows`` averages, however the windows
    overlap.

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
        self.tracker = tracker or LevelTracker(config)
        self._means: dict[str, tuple[np.ndarray, float, int]] = {}
        self.last: Analysis | None = None

    def restart(self) -> None:
        """Forget the running means and the levels: the next window starts a new stream."""
        self._means = {}
        self.tracker.clear()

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
            level = self.tracker.update(f)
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
