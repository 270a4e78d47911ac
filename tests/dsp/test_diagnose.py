"""Verdicts on synthetic signals with known faults, and on healthy ones."""

import math
from dataclasses import replace

import numpy as np
import pytest

from rotor_sim.dsp.bearing_findings import (
    EnvelopeBank,
    bearing_findings,
    noise_margin_db,
    thresholds_db,
)
from rotor_sim.dsp.diagnose import Diagnoser, LevelTracker, analyse, analyse_tracked, diagnose
from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.findings import (
    CAGE,
    GEAR,
    INNER,
    OUTER,
    ROLLING,
    DiagnosisConfig,
    Finding,
    GearMesh,
    Level,
    verdict,
)
from rotor_sim.model.kinematics import BearingGeometry, bearing_frequencies

from .conftest import FS, SECONDS, N, T, impacts

SHAFT_HZ = 25.0  # the seed bearing on a shaft this fast: BPFO 180 Hz, FTF 10.6 Hz


@pytest.fixture
def config(nj2232) -> DiagnosisConfig:
    return DiagnosisConfig(bearing=nj2232)


def _fault(rng, nj2232, component: str) -> np.ndarray:
    """Noise plus the impacts of one bearing defect on a 3.5 kHz resonance (in-band SNR < 0 dB)."""
    f = bearing_frequencies(nj2232, SHAFT_HZ)
    if component == OUTER:
        hits = impacts(N, FS, f.bpfo, 3500.0, 2.0, rng)
    elif component == INNER:
        # The defect turns with the shaft through the load zone: amplitude modulated at f_shaft.
        hits = impacts(N, FS, f.bpfi, 3500.0, 2.5, rng) * (1 + np.cos(2 * np.pi * SHAFT_HZ * T))
    else:
        # A rolling element strikes both races (2·BSF) and is carried round at the cage speed.
        hits = impacts(N, FS, 2 * f.bsf, 3500.0, 2.5, rng) * (1 + np.cos(2 * np.pi * f.ftf * T))
    return rng.standard_normal(N) + hits


@pytest.mark.parametrize("component", [OUTER, INNER, ROLLING])
def test_a_bearing_defect_is_found_and_named(rng, nj2232, config, component):
    findings = diagnose(_fault(rng, nj2232, component), FS, SHAFT_HZ, config)
    assert verdict(findings) == [component]
    found = next(f for f in findings if f.component == component)
    # Within the slip tolerance of the kinematic frequency (Randall & Antoni 2011, eqs. 1-4).
    assert found.frequency_hz == pytest.approx(found.expected_hz, rel=config.slip + 1 / SECONDS)
    assert found.margin_db >= config.detect_db


def test_outer_race_impacts_found_on_one_of_three_channels(rng, nj2232, config):
    x = np.column_stack(
        [rng.standard_normal(N), _fault(rng, nj2232, OUTER), rng.standard_normal(N)]
    )
    findings = diagnose(x, FS, SHAFT_HZ, config)
    assert verdict(findings) == [OUTER]
    assert next(f for f in findings if f.component == OUTER).channel == 1


def test_bearings_are_judged_on_the_chosen_channels_only(rng, nj2232, config):
    # The impacts are on channel 1: judged on channels 0 and 2 they are not seen, judged on
    # 1 they are; the channel reported keeps its index in the window.
    x = np.column_stack(
        [rng.standard_normal(N), _fault(rng, nj2232, OUTER), rng.standard_normal(N)]
    )
    elsewhere = diagnose(x, FS, SHAFT_HZ, replace(config, bearing_channels=(0, 2)))
    assert verdict(elsewhere) == []
    assert {f.channel for f in elsewhere} <= {0, 2}
    there = diagnose(x, FS, SHAFT_HZ, replace(config, bearing_channels=(1,)))
    assert verdict(there) == [OUTER]
    assert next(f for f in there if f.component == OUTER).channel == 1
    with pytest.raises(SignalError, match=r"bearing_channels = \(3,\): the window has 3"):
        diagnose(x, FS, SHAFT_HZ, replace(config, bearing_channels=(3,)))
    with pytest.raises(SignalError, match="channel indices >= 0"):
        replace(config, bearing_channels=(-1,))


@pytest.mark.parametrize("seed", range(5))
def test_noise_raises_no_alarm(nj2232, seed):
    config = DiagnosisConfig(
        bearing=nj2232, gear=GearMesh(14, 63), polygon_orders=(1, 2, 3, 20, 21, 22)
    )
    x = np.random.default_rng(seed).standard_normal((N, 3))
    assert verdict(diagnose(x, FS, SHAFT_HZ, config)) == []


def test_threshold_rises_when_the_floor_is_the_median_of_few_bins():
    # The median of m noise bins scatters; a margin over it is likelier than over the true
    # median, the more so the fewer bins (and it tends to the true-median value).
    few, many = noise_margin_db(1, 1e-4, 12), noise_margin_db(1, 1e-4, 10_000)
    assert few > many + 1.0
    assert many == pytest.approx(noise_margin_db(1, 1e-4), abs=0.05)


def test_cage_line_too_low_for_the_window_is_reported_unresolved(rng, nj2232):
    # Seed axle box, 5.926 Hz: FTF 2.515 Hz needs 10 bins = 4 s; a 1 s window cannot tell it.
    findings = diagnose(rng.standard_normal(int(FS)), FS, 5.926, DiagnosisConfig(bearing=nj2232))
    cage = next(f for f in findings if f.component == CAGE)
    assert not cage.detected
    assert math.isnan(cage.margin_db)
    assert cage.method.startswith("unresolved")


def test_strictly_periodic_impacts_need_the_sync_preprocessing(rng, nj2232):
    # Without slip the impacts are a line spectrum: pre-whitening flattens them away, notching
    # only the shaft harmonics keeps them (why the bank offers both).
    f = bearing_frequencies(nj2232, SHAFT_HZ)
    x = rng.standard_normal(N) + impacts(N, FS, f.bpfo, 3500.0, 2.0, rng, slip=0.0)
    both = DiagnosisConfig(bearing=nj2232, preprocessing=("cpw", "sync"))
    assert verdict(diagnose(x, FS, SHAFT_HZ, both)) == [OUTER]


def window(component: str, margin: float, threshold: float, line: float | None = None,
           line_threshold: float = math.nan) -> Finding:
    """One window's finding: detected at ``threshold`` (and the fault line's own one)."""
    line = margin if line is None else line
    return Finding(component=component, detected=margin >= threshold and not
                   line < line_threshold, frequency_hz=1.0, expected_hz=1.0, margin_db=margin,
                   threshold_db=threshold, harmonics_db=(line,),
                   fundamental_threshold_db=line_threshold)


def test_level_tracker_hysteresis():
    tracker = LevelTracker(DiagnosisConfig(detect_db=6.0, error_db=12.0), hysteresis_db=2.0,
                           raise_after=2, clear_after=3)
    margins = [7, 7, 13, 13, 13, 11, 11, 11, 11, 5, 5, 5, 5, 3, 3, 3]
    levels = [tracker.update(window(OUTER, m, 6.0)) for m in margins]
    # Detected at 6 dB: WARN after two windows >= 6 dB; ERROR after two >= 12; 11 dB stays
    # ERROR (within 2 dB hysteresis), 9.9 would not; then three windows below 10 fall to
    # WARN, three below 4 to OK.
    assert levels[:2] == [Level.OK, Level.WARN]
    assert levels[3] == Level.ERROR
    assert levels[5:9] == [Level.ERROR] * 4
    assert levels[11] == Level.WARN
    assert levels[12] == Level.WARN
    assert levels[15] == Level.OK


def test_level_tracker_holds_a_level_within_the_hysteresis_of_the_findings_own_threshold():
    # A live review: an inner race fault at 14 dB against 13 fell back to OK after three
    # windows of 12 dB (not detected, but within the 2 dB band); and a gear detected at its
    # own 11.5 dB never rose while a fixed 13 dB stood for WARN.
    tracker = LevelTracker(DiagnosisConfig(detect_db=13.0, error_db=20.0), hysteresis_db=2.0,
                           raise_after=2, clear_after=3)
    margins = [14, 14, 12, 12.1, 11.2, 12, 10.9, 10.9, 10.9]
    levels = [tracker.update(window(INNER, m, 13.0)) for m in margins]
    assert levels == [Level.OK] + [Level.WARN] * 7 + [Level.OK]
    gear = [tracker.update(window(GEAR, m, 11.5)) for m in (12.6, 12.6, 18.4, 18.5, 18.5)]
    assert gear == [Level.OK, Level.WARN, Level.WARN, Level.WARN, Level.ERROR]  # at 11.5 + 7
    # A second review: a comb that stays strong after its fault line has gone (under the
    # configured fundamental_db, 6 dB) must not hold WARN for ever; a line short of its
    # raising threshold (11.2 dB) but over 6 dB holds it (a third: 7 flips a minute live).
    roller = [tracker.update(window(ROLLING, m, 13.0, line, 11.2)) for m, line in
              ((15, 12), (15, 12), (15, 7.6), (15, 7.6), (15, 7.6), (15, 5.9), (15, 5.9),
               (15, 5.9))]
    assert roller == [Level.OK] + [Level.WARN] * 6 + [Level.OK]
    # With many averages the line's raising threshold is fundamental_db itself (6 dB): it
    # is then held down to 2 dB under that (a fourth review: else no hysteresis at all).
    averaged = [tracker.update(window(OUTER, 15, 13.0, line, 6.0)) for line in
                (6.5, 6.5, 4.1, 4.1, 4.1, 3.9, 3.9, 3.9)]
    assert averaged == [Level.OK] + [Level.WARN] * 6 + [Level.OK]
    assert tracker.level(GEAR) == Level.ERROR
    tracker.clear()  # a new stream (the node, after a stale gap): every level from OK
    assert tracker.level(GEAR) == Level.OK
    assert tracker.update(window(GEAR, 18.5, 11.5)) == Level.OK  # two windows to rise again


def test_diagnoser_raises_warn_then_error_over_windows(rng, nj2232, config):
    fault = _fault(rng, nj2232, OUTER)
    healthy = rng.standard_normal(N)
    diagnoser = Diagnoser(config)
    second = int(FS)
    levels = []
    for i in range(SECONDS):
        findings = diagnoser.update(healthy[i * second : (i + 1) * second], FS, SHAFT_HZ)
        levels.append({f.component: f.level for f in findings})
    assert all(level == Level.OK for step in levels for level in step.values())
    for i in range(SECONDS):
        findings = diagnoser.update(fault[i * second : (i + 1) * second], FS, SHAFT_HZ)
    outer = next(f for f in findings if f.component == OUTER)
    assert outer.level >= Level.WARN
    assert {f.component for f in findings if f.level > Level.OK} == {OUTER}


def test_diagnoser_order_tracks_a_varying_speed(rng, nj2232, config):
    # Speed ramps 24 -> 26 Hz over the window: the analysis runs in orders and reports Hz at
    # the mean speed, 25 Hz.
    speed = np.linspace(24.0, 26.0, N)
    findings = Diagnoser(config).update(rng.standard_normal(N), FS, shaft_hz=speed)
    outer = next(f for f in findings if f.component == OUTER)
    expected = bearing_frequencies(nj2232, 25.0).bpfo
    assert outer.expected_hz == pytest.approx(expected, rel=1e-3)


def test_analysis_carries_the_envelope_bank_for_plots(rng, nj2232, config):
    analysis = analyse(_fault(rng, nj2232, OUTER), FS, SHAFT_HZ, config)
    assert analysis.bank is not None
    assert analysis.bank.power.shape[:2] == (1, len(analysis.bank.bands))
    assert analysis.spectrum.shape == (1, int(FS) // 2 + 1)


@pytest.mark.parametrize(
    ("window", "fs", "shaft_hz", "match"),
    [
        (np.array([]), FS, SHAFT_HZ, "samples"),
        (np.full(N, np.nan), FS, SHAFT_HZ, "NaN"),
        (np.zeros((N, 3, 1)), FS, SHAFT_HZ, "shape"),
        (np.zeros((0, 3)), FS, SHAFT_HZ, "samples"),
        (np.zeros(N), 0.0, SHAFT_HZ, "fs"),
        (np.zeros(N), FS, -1.0, "shaft_hz"),
        (np.zeros(N), FS, float("nan"), "shaft_hz"),
        (np.zeros(64), FS, SHAFT_HZ, "too short"),
    ],
)
def test_bad_windows_raise_signal_error(config, window, fs, shaft_hz, match):
    with pytest.raises(SignalError, match=match):
        diagnose(window, fs, shaft_hz, config)


def test_nothing_configured_is_an_error():
    with pytest.raises(SignalError, match="nothing to diagnose"):
        diagnose(np.zeros(N), FS, SHAFT_HZ, DiagnosisConfig())


def test_diagnoser_without_speed_is_an_error(config):
    with pytest.raises(SignalError, match="shaft"):
        Diagnoser(config).update(np.random.default_rng(1).standard_normal(N), FS)


def test_kurtogram_band_selection_finds_the_outer_race_too(rng, nj2232):
    config = DiagnosisConfig(bearing=nj2232, band_selection="kurtogram", max_level=5)
    findings = diagnose(_fault(rng, nj2232, OUTER), FS, SHAFT_HZ, config)
    assert verdict(findings) == [OUTER]
    low, high = next(f for f in findings if f.component == OUTER).band_hz
    assert low <= 3500.0 <= high  # the struck resonance


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"band_selection": "best"}, "band_selection"),
        ({"preprocessing": ("dsr",)}, "preprocessing"),
        ({"slip": 0.5}, "slip"),
        ({"polygon_orders": (0,)}, "polygon_orders"),
        ({"segment_s": -1.0}, "segment_s"),
        # a math domain error and an OverflowError in bank_level (a review)
        ({"finest_band_hz": float("inf")}, "finest_band_hz"),
        ({"finest_band_hz": 1e-320}, "finest_band_hz"),
    ],
)
def test_bad_options_are_errors(nj2232, kwargs, match):
    with pytest.raises(SignalError, match=match):
        diagnose(np.zeros(N), FS, SHAFT_HZ, replace(DiagnosisConfig(bearing=nj2232), **kwargs))


def test_hundred_healthy_single_windows_at_different_speeds(nj2232):
    # 1 s windows, so one average per bin: the threshold rises from detect_db to the margin
    # noise reaches with chance 1e-4 (11.2 dB, noise_margin_db). Target: about 1 % of windows.
    config = DiagnosisConfig(bearing=nj2232, gear=GearMesh(14, 63), polygon_orders=(1, 2, 3, 20))
    t = np.arange(int(FS)) / FS
    alarms = 0
    for seed in range(100):
        rng = np.random.default_rng(1000 + seed)
        axle_hz = rng.uniform(10.0, 30.0)
        mesh = np.cos(2 * np.pi * 63 * axle_hz * t)
        x = rng.standard_normal((t.size, 3)) + mesh[:, None]
        alarms += bool(verdict(diagnose(x, FS, axle_hz, config)))
    assert alarms <= 2


def test_noise_threshold_falls_with_averages():
    # Gamma(K, 1/K) quantiles: exponential for K = 1, ratio ln(1e4)/ln(2) = 13.3 -> 11.2 dB.
    assert noise_margin_db(1, 1e-4) == pytest.approx(10 * np.log10(np.log(1e4) / np.log(2)))
    assert noise_margin_db(10, 1e-4) < 6.0 < noise_margin_db(1, 1e-4)


def test_ftf_line_of_a_rolling_element_fault_is_not_a_cage_fault(rng, nj2232, config):
    # Strong roller impacts fully modulated at the cage speed: the envelope shows FTF too,
    # which belongs to the rolling-element signature (Randall & Antoni 2011, §2.2).
    f = bearing_frequencies(nj2232, SHAFT_HZ)
    hits = impacts(N, FS, 2 * f.bsf, 3500.0, 5.0, rng) * (1 + np.cos(2 * np.pi * f.ftf * T))
    findings = diagnose(rng.standard_normal(N) + hits, FS, SHAFT_HZ, config)
    assert verdict(findings) == [ROLLING]
    cage = next(f for f in findings if f.component == CAGE)
    assert cage.margin_db >= cage.threshold_db
    assert "explained by" in cage.method


@pytest.mark.parametrize(("sideband_over_db", "found"), [(3.0, ROLLING), (-3.0, CAGE)])
def test_a_cage_line_with_the_2xbsf_family_over_its_floor_is_the_rolling_element(
        rng, nj2232, config, sideband_over_db, found):
    # The load zone moves a defective roller's energy into 2xBSF's FTF sidebands and random
    # slip smears its higher harmonics, so the comb's median can stay under its threshold
    # while the FTF line stands far over (the engine's 1 mm roller at 150 km/h in 3 of 8
    # seeds). With 2xBSF's sidebands over the fundamental threshold the FTF line is read as
    # the roller's (Randall & Antoni 2011, §2.2); without, it stays a cage line.
    df = 0.25
    power = rng.gamma(50.0, 1 / 50.0, size=(1, 1, 4000))  # 50 averages of noise, floor 1
    bank = EnvelopeBank(df, power, np.ones((1, 1)), ((1000.0, 2000.0),), ("cpw",), 50.0, (0,))
    detect_db, fundamental_db = thresholds_db(config, bank.averages)
    f = bearing_frequencies(nj2232, SHAFT_HZ)
    for h in (1, 2, 3):  # the FTF comb
        power[0, 0, round(h * f.ftf / df)] = 10 ** ((detect_db + 10) / 10)
    power[0, 0, round(2 * f.bsf / df)] = 10 ** ((fundamental_db - 3) / 10)
    for side in (-1, 1):
        power[0, 0, round((2 * f.bsf + side * f.ftf) / df)] = \
            10 ** ((fundamental_db + sideband_over_db) / 10)
    findings = bearing_findings(bank, config, SHAFT_HZ)
    assert verdict(findings) == [found]
    rolling = next(x for x in findings if x.component == ROLLING)
    assert rolling.margin_db < detect_db  # its comb alone does not reach the threshold


@pytest.mark.parametrize(("component", "found"), [(OUTER, False), (INNER, True)])
def test_outer_race_needs_every_harmonic_the_others_the_median(rng, nj2232, config,
                                                                component, found):
    # An outer race defect is struck alike by each roller: an unmodulated comb whose
    # harmonics all stand out (Randall & Antoni 2011). A BPFO line at its first two
    # harmonics with the third at the noise (the healthy model bearing's varying compliance
    # where the mesh rings the housing) is not one; an inner race comb may lose a harmonic
    # to its sidebands.
    df = 0.25
    power = rng.gamma(50.0, 1 / 50.0, size=(1, 1, 4000))  # 50 averages of noise, floor 1
    line_hz = {OUTER: bearing_frequencies(nj2232, SHAFT_HZ).bpfo,
               INNER: bearing_frequencies(nj2232, SHAFT_HZ).bpfi}[component]
    for h in (1, 2):
        power[0, 0, round(h * line_hz / df)] = 30.0  # 14.8 dB over the floor
    bank = EnvelopeBank(df, power, np.ones((1, 1)), ((1000.0, 2000.0),), ("cpw",), 50.0, (0,))
    finding = next(f for f in bearing_findings(bank, config, SHAFT_HZ)
                   if f.component == component)
    assert finding.harmonics_db[0] == pytest.approx(14.8, abs=0.3)
    assert finding.harmonics_db[2] < 1.0
    assert finding.detected is found


def test_inner_race_fault_is_not_taken_for_an_axle_gear_fault(rng, nj2232):
    # The inner race turns with the axle, so its impacts carry the axle speed into the mesh
    # region's envelope as well; with the bearing diagnosed, that is not a gear verdict.
    config = DiagnosisConfig(bearing=nj2232, gear=GearMesh(14, 63))
    assert verdict(diagnose(_fault(rng, nj2232, INNER), FS, SHAFT_HZ, config)) == [INNER]


def test_a_flat_channel_beside_live_ones_is_judged_as_no_signal(rng, nj2232):
    # The simulator's along-the-axle channel is exactly 0 without sensor noise (no axial DOF):
    # its 0/0 margins took the gear's best channel to NaN; only all-flat windows are refused.
    config = DiagnosisConfig(bearing=nj2232, gear=GearMesh(14, 63))
    x = np.column_stack((_fault(rng, nj2232, OUTER), np.zeros(N)))
    findings = analyse_tracked(x, FS, config, SHAFT_HZ).findings
    assert verdict(findings) == [OUTER]
    gear = next(f for f in findings if f.component == GEAR)
    assert math.isfinite(gear.margin_db) and gear.channel == 0
    with pytest.raises(SignalError, match="channel 0, 1 constant at 0: a flat line"):
        analyse_tracked(np.zeros((N, 2)), FS, config, SHAFT_HZ)


def test_bearing_channels_in_any_order_give_the_same_findings(rng, nj2232):
    # The bank holds the judged channels in the window's order, so a tie between two
    # identical channels goes to the lower one whatever order the config lists them in.
    x = _fault(rng, nj2232, OUTER)
    window = np.column_stack((x, rng.standard_normal(N), x))
    found = [analyse(window, FS, SHAFT_HZ, DiagnosisConfig(bearing=nj2232,
                                                           bearing_channels=channels)).findings
             for channels in ((0, 2), (2, 0), (2, 0, 2))]
    assert found[0] == found[1] == found[2]
    assert {f.channel for f in found[0]} == {0}


@pytest.mark.parametrize("finest_band_hz", [3200.0, None])
def test_a_higher_sample_rate_offers_the_bands_a_lower_one_does(rng, finest_band_hz):
    # A review (2026-12-17): an outer race of a 6205 at 25 Hz ringing a 3 kHz resonance, 1 %
    # jitter, was found at 12 kHz in the 2-4 kHz band and called healthy at 48 kHz, whose
    # level-2 bands are 6 kHz wide (the lowest, reaching below 2·fmax, left out). The bank
    # now goes as deep as 3.2 kHz bands (DiagnosisConfig.finest_band_hz): the same verdict
    # and band at both rates; without that, the miss at 48 kHz.
    from scipy.signal import decimate  # the test's reference resampler

    fs, seconds = 48_000.0, 4.0
    n = int(fs * seconds)
    bearing = BearingGeometry(9, 0.00794, 0.03904)
    bpfo = bearing_frequencies(bearing, 25.0).bpfo
    x = (impacts(n, fs, bpfo, 3000.0, 0.35, rng, damping_per_s=942.0)
         + 0.3 * rng.standard_normal(n))
    config = DiagnosisConfig(bearing=bearing, finest_band_hz=finest_band_hz)
    high = {f.component: f for f in diagnose(x, fs, 25.0, config)}[OUTER]
    low = {f.component: f for f in diagnose(decimate(x, 4, ftype="fir"), fs / 4, 25.0,
                                            config)}[OUTER]
    assert low.detected and low.band_hz[1] <= 4000.0
    if finest_band_hz is None:
        assert not high.detected and high.band_hz == (0.0, 24000.0)
    else:
        assert high.detected and high.band_hz == pytest.approx(low.band_hz, abs=1.0)
        assert high.margin_db == pytest.approx(low.margin_db, abs=1.5)


@pytest.mark.parametrize("fs", [25_600.0, 48_000.0])
def test_an_order_tracked_window_has_the_bank_depth_of_its_rate_in_hz(rng, fs):
    # Order tracking resamples at a whole number of samples per turn, so per_rev x the mean
    # speed is fs only to a rounding (25 610 Hz at 25.01 Hz): taken as the rate, it put a
    # 25.6 kHz window a level deeper (29 bands, not 12; a review). The depth comes from
    # the rate in Hz: the same bands as at a constant speed, at 25.6 and at 48 kHz.
    n = int(4 * fs)
    config = DiagnosisConfig(bearing=BearingGeometry(9, 0.00794, 0.03904))
    x = rng.standard_normal(n)
    constant = analyse(x, fs, 25.0, config).bank.bands
    for speeds in (np.linspace(24.5, 25.52, n), np.linspace(24.48, 25.5, n)):
        tracked = analyse_tracked(x, fs, config, speeds).bank.bands
        assert len(tracked) == len(constant), (len(tracked), len(constant))
        widths = sorted({round(hi - lo, -2) for lo, hi in tracked})
        assert widths == pytest.approx(sorted({round(hi - lo, -2) for lo, hi in constant}),
                                       rel=0.02)
