"""Gear and wheel polygon verdicts on the time-synchronous average of their shaft.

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

import functools
from collections.abc import Callable, Sequence
from concurrent.futures import Future, wait
from typing import NamedTuple

import numpy as np
from scipy import fft as sfft
from scipy.special import fdtri

from rotor_sim.dsp.findings import (
    GEAR,
    POLYGON,
    DiagnosisConfig,
    Finding,
    level_for,
    unresolved,
)
from rotor_sim.dsp.line_evidence import line_margins
from rotor_sim.dsp.order_tracking import angular_resample
from rotor_sim.worker import Worker

#: Fewest whole revolutions of a gear's shaft for its synchronous average to mean anything.
MIN_REVOLUTIONS = 4


def sideband_orders(teeth: int, config: DiagnosisConfig, limit: int) -> np.ndarray:
    """Shaft orders h·z ± n (h = 1..harmonics, n = 1..sideband_orders) below ``limit`` (the
    Nyquist order, :func:`order_limit`).

    Orders on a mesh harmonic (n a multiple of z) are left out: they are the healthy mesh.
    """
    orders = {
        h * teeth + sign * n
        for h in range(1, config.harmonics + 1)
        for n in range(1, config.sideband_orders + 1)
        for sign in (-1, 1)
    }
    kept = [o for o in sorted(orders) if 0 < o < limit and o % teeth]
    return np.array(kept, dtype=np.intp)


def angular_rate(fs: float, shaft_hz: float) -> int:
    """Samples per shaft turn of the synchronous average: the mean rate kept (orders below
    half of it can be judged: :func:`order_limit`)."""
    return max(round(fs / shaft_hz), 2)


#: A rate per turn whose largest prime factor exceeds this makes the record's DFT slow.
SLOW_PRIME = 50
#: How far :func:`fast_angular_rate` may move the rate to avoid that, fraction.
FAST_RATE_TOLERANCE = 0.002


def fast_angular_rate(fs: float, shaft_hz: float) -> int:
    """The rate the record is resampled at: :func:`angular_rate`, or, when a large prime
    factor would make the record's DFT slow, the next fast length if it lies within
    FAST_RATE_TOLERANCE. The DFT has turns x this many points: at 61.7 km/h the axle's 4317
    = 3 x 1439 made each take 1 ms, and the live node 21 ms a window on the simulator's
    data against 14 ms on the benchmark's 4320 (a review of the session's diff). Moving
    rates further changed verdicts: with every rate rounded up (1190 to 1200 at 224 km/h)
    a healthy window's gear margin went from 5.3 to 14.7 dB."""
    rate = angular_rate(fs, shaft_hz)
    if largest_prime_factor(rate) <= SLOW_PRIME:
        return rate
    fast = sfft.next_fast_len(rate, real=True)
    return fast if fast <= rate * (1 + FAST_RATE_TOLERANCE) else rate


def largest_prime_factor(n: int) -> int:
    """The largest prime factor of ``n`` >= 2 (trial division: ``n`` is a few thousand)."""
    largest, factor = 1, 2
    while factor * factor <= n:
        while n % factor == 0:
            largest, n = factor, n // factor
        factor += 1
    return max(largest, n)


def order_limit(fs: float, shaft_hz: float) -> int:
    """The first shaft order that cannot be judged: half the mean rate (the Nyquist order)."""
    return angular_rate(fs, shaft_hz) // 2


#: Noise bins either side of an order in :func:`synchronous_orders`, at most. A lightly damped
#: resonance changes the spectrum within half an order at speed: at 294 km/h a healthy
#: window's pinion order 17 stood on a hump 11.4 dB over the mean of the 253 bins of half an
#: order (±65 Hz) either side and 5 dB over the nearest 32 (±16 Hz in a 2 s window, ±32 Hz
#: in 1 s).
NOISE_SPAN_BINS = 32

#: Fraction of a record that :func:`synchronous_orders` tapers when asked to (half at each
#: end): a split cosine bell (Tukey window; Bingham, Godfrey & Tukey, IEEE Trans. Audio
#: Electroacoustics 15 (1967)).
TAPER_FRACTION = 0.05


def periodic_tukey(n: int, fraction: float) -> np.ndarray:
    """Tukey window of ``n`` samples, periodic (for a DFT), ``fraction`` of it in the cosine
    tapers: ``scipy.signal.windows.tukey(n, fraction, sym=False)`` without importing
    scipy.signal (1-2 s). As scipy's: no taper for n <= 1 or fraction <= 0, a periodic Hann
    window for fraction >= 1."""
    if n <= 1 or fraction <= 0:
        return np.ones(n)
    # the symmetric window of n + 1 samples (its ends n apart), its last sample dropped
    fraction = min(fraction, 1.0)
    ramp = int(np.floor(fraction * n / 2.0))
    k = np.arange(n, dtype=float)
    window = np.ones(n)
    rising = k <= ramp
    window[rising] = 0.5 * (1 + np.cos(np.pi * (-1 + 2.0 * k[rising] / fraction / n)))
    falling = k >= n - ramp
    window[falling] = 0.5 * (1 + np.cos(np.pi * (-2.0 / fraction + 1
                                                 + 2.0 * k[falling] / fraction / n)))
    return window


#: Computes :class:`ShaftRecords` ahead, one record at a time (the records' caches are
#: written by one thread while the caller waits).
_AHEAD = Worker("rotor_sim-shaft-records")


class ShaftRecords:
    """A window resampled at equal angles of each shaft asked about and its DFT, once per
    shaft and taper (the polygon and the axle gear share the axle's resampling).

    :meth:`compute_ahead` computes them on a worker thread while the caller goes on (the
    envelope bank): numpy and pocketfft release the GIL, so a free core takes the
    resampling and the DFTs, about 10 ms of the 26-29 ms a window takes on one thread
    here (docs/history.md, session 13). A record asked for but then not used (the axle
    gear's, with an inner race or polygon found) costs its DFT on the worker.

    Attributes:
        chans: the window, (channels, samples); not to be changed until :meth:`close`.
        fs: its sample rate, Hz (or samples per turn).
    """

    def __init__(self, chans: np.ndarray, fs: float) -> None:
        self.chans = chans
        self.fs = fs
        self._turns: dict[float, tuple[np.ndarray, int]] = {}
        self._spectra: dict[tuple[float, bool], tuple[np.ndarray, int, float] | None] = {}
        self._ahead: Future | None = None

    def turns(self, shaft_hz: float) -> float:
        """How many turns of the shaft at ``shaft_hz`` Hz the window holds."""
        return self.chans.shape[-1] / self.fs * shaft_hz

    def compute_ahead(self, wanted: Sequence[tuple[float, bool]]) -> None:
        """Start computing :meth:`spectrum` for each ``(shaft_hz, taper)``, in order, on the
        worker thread (while the interpreter shuts down, none: each is then computed when
        asked for). The first :meth:`spectrum` waits for them and raises the first error
        among them, if any."""
        self._ahead = _AHEAD.submit(lambda: [self._spectrum(*w) for w in wanted])

    def close(self) -> None:
        """Wait for what :meth:`compute_ahead` started, so that nothing reads ``chans`` after
        this; an error in a record nobody asked for is dropped."""
        if self._ahead is not None:
            wait([self._ahead])
            self._ahead = None

    def spectrum(self, shaft_hz: float, taper: bool) -> tuple[np.ndarray, int, float] | None:
        """rfft of the window at :func:`fast_angular_rate` samples per turn of the shaft
        (:func:`rotor_sim.dsp.order_tracking.angular_resample`), cut to whole turns and, with
        ``taper``, tapered (:func:`synchronous_orders`): ``(spectrum, turns, taper's mean)``
        (mean 1 untapered); None below MIN_REVOLUTIONS turns.

        The record is float32: that halves the memory its DFT streams through; its
        round-off lies about 120 dB under the record's energy, and the rail's band, the
        strongest content, stands 40-50 dB over the gear's orders at 300 km/h."""
        if self._ahead is not None:
            ahead, self._ahead = self._ahead, None
            ahead.result()
        return self._spectrum(shaft_hz, taper)

    def _spectrum(self, shaft_hz: float, taper: bool) -> tuple[np.ndarray, int, float] | None:
        """:meth:`spectrum` without waiting for :meth:`compute_ahead`."""
        key = (shaft_hz, taper)
        if key not in self._spectra:
            whole, revs = self._whole_turns(shaft_hz)
            record = None
            if revs >= MIN_REVOLUTIONS:
                gain = 1.0
                if taper:
                    window, gain = _taper(whole.shape[-1])
                    whole = whole * window
                spectrum = sfft.rfft(whole, axis=-1)
                spectrum.flags.writeable = False  # shared by every caller
                record = (spectrum, revs, gain)
            self._spectra[key] = record
        return self._spectra[key]

    def _whole_turns(self, shaft_hz: float) -> tuple[np.ndarray, int]:
        """The resampled window cut to whole turns, (channels, turns x rate) in float32,
        and the number of turns."""
        if shaft_hz not in self._turns:
            resampled, per_rev, _ = angular_resample(
                self.chans, self.fs, shaft_hz,
                samples_per_rev=fast_angular_rate(self.fs, shaft_hz), dtype=np.float32)
            revs = resampled.shape[-1] // per_rev
            self._turns[shaft_hz] = (resampled[..., : revs * per_rev], revs)
        return self._turns[shaft_hz]


@functools.lru_cache(maxsize=16)
def _taper(n: int) -> tuple[np.ndarray, float]:
    """The record taper of :func:`synchronous_orders` for ``n`` samples (read-only) and its
    mean, made once per length."""
    window = periodic_tukey(n, TAPER_FRACTION).astype(np.float32)
    window.flags.writeable = False
    return window, float(window.mean())


def synchronous_orders(
    records: ShaftRecords, shaft_hz: float, orders: np.ndarray, taper: bool = False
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
    lines within the span count as noise, so the share errs high there; on a resonance hump
    narrower than the span it errs low (a review: +3.2 dB for Q = 100 at 1 kHz, R = 259).

    ``taper``: the record's ends are tapered first (TAPER_FRACTION, a split cosine bell).
    Untapered, the jump between the record's end and its start leaks the rail's band
    (0-400 Hz, 40-50 dB over the gear's orders at 300 km/h) into orders far above it as
    1/f²: on a fault-free 300 km/h window the untapered share stood 7 dB over the tapered
    one at pinion order 4 (519 Hz), 16-17 dB at orders 5 and 9, 6 dB at order 35 (vertical
    channel). A line on its order keeps its energy (the taper's mean is divided out) and
    leaks about -32 dB into the bins within ±30 of it (-50 dB at 32), which caps a margin
    near 35 dB. Bins stay all but
    uncorrelated (0.001 in power) and a line 1 bin off is still all but rejected, which a
    Hann window would not do (-8 dB at 1.15 bins: the healthy bearing's 5 x BPFO line,
    1.15 bins from pinion order 8 in 1 s at 146 km/h, then alarmed the gear).

    Args:
        records: the window (:class:`ShaftRecords`).
        shaft_hz: the shaft's speed, Hz.
        orders: whole shaft orders (cycles per turn), shape (k,).
        taper: taper the record's ends (see above).

    Returns:
        ``(signal, noise, noise_bins)``: per channel and order, shape (channels, k), the
        TSA's energy and the noise's expected share of it (same units), and the m bins
        behind each share; None below MIN_REVOLUTIONS turns or when an order is not
        between 1 and :func:`order_limit` (callers keep their orders inside).
    """
    if orders.size == 0 or orders.min() < 1 or orders.max() >= order_limit(records.fs, shaft_hz):
        return None
    record = records.spectrum(shaft_hz, taper)
    if record is None:
        return None
    spectrum, revs, gain = record
    offsets = np.arange(-min((revs - 1) // 2, NOISE_SPAN_BINS),
                        min(revs // 2, NOISE_SPAN_BINS) + 1)
    offsets = offsets[offsets != 0]
    # each order's own bin first, then its noise bins
    bins = spectrum[..., orders[:, None] * revs + np.concatenate(([0], offsets))]
    power = (bins.real**2 + bins.imag**2).astype(np.float64) / (revs * gain) ** 2
    return power[..., 0], power[..., 1:].mean(axis=-1), int(offsets.size)


def synchronous_sideband_energy(
    records: ShaftRecords, shaft_hz: float, teeth: int, config: DiagnosisConfig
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
    orders = sideband_orders(teeth, config, order_limit(records.fs, shaft_hz))
    energy = synchronous_orders(records, shaft_hz, orders, taper=True)
    if energy is None:
        return None
    signal, noise, noise_bins = energy
    return signal, noise, orders, noise_bins


def _ratio_db(signal: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """10·log10(signal / noise), -inf where a channel has neither (0/0: no signal)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = 10.0 * np.log10(signal / noise)
    return np.where(np.isnan(ratio), -np.inf, ratio)


def sideband_threshold_db(
    orders: float | np.ndarray, noise_dof: float | np.ndarray, false_alarm: float
) -> float | np.ndarray:
    """Margin of the TSA sideband energy over its noise share that noise alone reaches.

    With Gaussian noise each order of the TSA is a complex normal, so the energy of
    ``orders`` orders with equal noise over the noise estimate is F-distributed with
    (2·orders, 2·noise_dof) degrees of freedom (for unequal noise, ``orders`` is the
    effective number: :func:`effective_orders`).
    """
    # the upper quantile, fdtri(d1, d2, 1 - p): scipy.stats takes 1-2 s to import
    return 10.0 * np.log10(fdtri(2 * orders, 2 * noise_dof, 1.0 - false_alarm))


def effective_orders(noise: np.ndarray) -> np.ndarray:
    """How many orders of equal noise a sum of orders with these noise shares is worth.

    A sum of k exponentials of means N_i is close to (ΣN)·χ²_ν/ν with ν = 2·(ΣN)²/ΣN²
    (Satterthwaite, Biometrics Bulletin 2 (1946)): k for equal shares, 1 when one order's
    share outweighs the rest, as the rail's band at pinion orders 4-6 does at low speed
    (a review: with k assumed, a family over such orders alarmed 25 of 250 noise windows at
    a 1e-2 false-alarm rate). Shape (channels, 1) for noise shares (channels, k); k where a
    channel holds no noise at all. It matches two moments, not the far tail, which a few
    dominant orders make heavier: a second review measured 1.2 / 1.7 / 2.5 x the nominal
    rate at 1e-2 / 1e-3 / 1e-4 on the test's shares, and 7-14 x at the 1e-6 a family is
    judged at by default on rail-shaped noise; the 11 dB floor (``sideband_detect_db``)
    stands over that quantile at the defaults. An exact tail (hypoexponential, Imhof) is
    the mend if the floor is lowered.
    """
    total = noise.sum(axis=-1, keepdims=True)
    squares = (noise**2).sum(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        effective = total**2 / squares
    return np.where(squares > 0, effective, noise.shape[-1])


class _SidebandTest(NamedTuple):
    """One statistic of :func:`gear_finding` on one gear's sideband orders."""

    margins: np.ndarray  # dB, (channels, columns)
    summed: float | np.ndarray  # orders of equal noise each margin sums (effective_orders)
    noise_dof: int  # complex noise values per order behind each share
    shaft_hz: float
    orders: np.ndarray | None  # the order of each column; None: one column, the family


def gear_finding(
    records: ShaftRecords,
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
      others and sums all of its own), its F quantile taken for the effective number of
      orders (:func:`effective_orders`: one loud order makes the sum worth one);
    - the strongest single order among those same orders: a fault whose response sits in
      a few sidebands (the 0.5 mm crack of the engine: one order 26-29 dB at 60-150 km/h,
      17 dB at 300 km/h). The pinion's orders the axle shares (its even ones) are left
      out: the wheels turn with the axle and a polygon fills single axle orders; so does,
      with the cage's slip, the healthy bearing's 5 x BPFO line at 36.08 axle orders
      (pinion order 8, up to 15 dB), which in the family summed over all orders brought
      1 s healthy windows at 144-148 km/h to 10.3 dB against the 11 dB floor (0.7 dB
      now). A fault on the pinion fills its odd orders as much as its even ones.

    The finding reports the statistic, gear and channel that stands furthest over its
    threshold. Healthy engine windows carry some shaft-locked content of their own, which
    noise statistics alone would call a fault: in 250 healthy 2 s windows at 40-320 km/h
    (``benchmarks/detection.py``, seeds 1000 + i of 100 and 3000 + i of 150 windows) the
    largest family margin of either gear is 7.5 dB (seed 3008, 55 km/h) and the largest
    single pinion odd order 10.8 dB (seed 1003, 48 km/h); in 200 1 s windows (seeds 1000 +
    i) 7.2 and 9.5 dB; all under the floor and the F quantile.

    Args:
        records: the window (:class:`ShaftRecords`; its rate in samples per axle turn after
            order tracking).
        spectrum_power: power spectra (channels, bins), ``df`` Hz apart; the sidebands
            h·f_m ± k·f_shaft of the gear found are reported from them.
        df: bin spacing, Hz.
        mesh_hz: mesh frequency, Hz.
        shafts: (speed in Hz, teeth) of each gear's shaft: the pinion's, the axle's.
        config: thresholds, harmonics and sideband orders (``config.gear`` set).
        average: as for :func:`~rotor_sim.dsp.diagnose.analyse` (``"gear"``: the energies, so
            the noise steadies).
    """
    axle_teeth = config.gear.gear_teeth
    tests: list[_SidebandTest] = []
    for shaft_hz, teeth in shafts:
        energy = synchronous_sideband_energy(records, shaft_hz, teeth, config)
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
        tests.append(_SidebandTest(family, effective_orders(noise[:, kept]), noise_dof,
                                   shaft_hz, None))
        if own.any():
            tests.append(_SidebandTest(_ratio_db(signal[:, own], noise[:, own]), 1, noise_dof,
                                       shaft_hz, orders[own]))
    if not tests:
        turns = records.turns(max(hz for hz, _ in shafts))
        return unresolved(GEAR, mesh_hz, f"{MIN_REVOLUTIONS} pinion turns, has {turns:.1f}"
                          if turns < MIN_REVOLUTIONS else "sideband orders below the angular "
                          "Nyquist at this rate and speed")
    looked = sum(t.margins.size for t in tests)
    best: tuple[float, float, int, _SidebandTest, int] | None = None
    for test in tests:
        thresholds = np.broadcast_to(np.maximum(config.sideband_detect_db, sideband_threshold_db(
            test.summed, test.summed * test.noise_dof, config.false_alarm / looked)),
            test.margins.shape)
        ch, col = np.unravel_index(int(np.argmax(test.margins - thresholds)), test.margins.shape)
        value, threshold = float(test.margins[ch, col]), float(thresholds[ch, col])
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
        level=level_for(value, detected, threshold, config),
        threshold_db=threshold,
        harmonics_db=tuple(float(m) for m in per_channel),
        sidebands_db=tuple(float(m) for m in sidebands),
        method=method,
        channel=ch,
        sideband_hz=shaft_found,
    )


def polygon_finding(
    records: ShaftRecords,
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
    taper's leakage floor capped the high-order polygon's margins at 18-23 dB over them.

    An order on a pinion harmonic (n·z1/z2 a whole number: with 14/63 teeth, orders 9, 18,
    27, ...) is locked to the axle as well and cannot be told from the pinion's own lines
    (unbalance, mesh modulation): it is shown but not judged (-inf).
    """
    wanted = np.array(sorted(set(config.polygon_orders)), dtype=np.intp)
    nyquist = order_limit(records.fs, axle_hz)
    orders = wanted[wanted < nyquist]
    if orders.size == 0:
        return unresolved(POLYGON, float(wanted.min() * axle_hz),
                           f"orders below {nyquist} at this rate and speed")
    energy = synchronous_orders(records, axle_hz, orders)
    if energy is None:
        return unresolved(POLYGON, float(orders.min() * axle_hz),
                           f"{MIN_REVOLUTIONS} axle turns, has {records.turns(axle_hz):.1f}")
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
    method = method.replace("synchronous average", f"synchronous average, order {orders[i]}", 1)
    return Finding(
        component=POLYGON,
        detected=detected,
        frequency_hz=float(orders[i] * axle_hz),
        expected_hz=float(orders[i] * axle_hz),
        margin_db=value,
        level=level_for(value, detected, threshold, config),
        threshold_db=threshold,
        harmonics_db=tuple(float(m) for m in margins[ch]),
        method=method,
        channel=int(ch),
    )
