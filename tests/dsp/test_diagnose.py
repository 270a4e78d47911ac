"""Verdicts on synthetic signals with known faults, and on healthy ones."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import f as fdist

from rotor_sim.dsp.diagnose import (
    CAGE,
    GEAR,
    INNER,
    OUTER,
    POLYGON,
    ROLLING,
    Diagnoser,
    DiagnosisConfig,
    EnvelopeBank,
    GearMesh,
    Level,
    LevelTracker,
    analyse,
    analyse_tracked,
    bearing_findings,
    comb_evidence,
    diagnose,
    noise_margin_db,
    synchronous_orders,
    verdict,
)
from rotor_sim.dsp.errors import SignalError
from rotor_sim.model.kinematics import bearing_frequencies

from .conftest import impacts

FS = 12_800.0
SECONDS = 4
N = int(SECONDS * FS)
T = np.arange(N) / FS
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


def _mesh(rng, modulation: float) -> tuple[np.ndarray, DiagnosisConfig, float]:
    """Mesh tones of a 14/63 pair (axle 5 Hz), amplitude-modulated at the pinion speed."""
    gear = GearMesh(14, 63)
    axle_hz = 5.0
    pinion_hz = gear.pinion_hz(axle_hz)
    mesh_hz = 63 * axle_hz
    envelope = 1 + modulation * np.cos(2 * np.pi * pinion_hz * T)
    tones = sum(np.cos(2 * np.pi * h * mesh_hz * T) / h for h in (1, 2, 3))
    return 0.3 * rng.standard_normal(N) + envelope * tones, DiagnosisConfig(gear=gear), axle_hz


def test_pure_mesh_tones_are_healthy(rng):
    x, config, axle_hz = _mesh(rng, 0.0)
    assert verdict(diagnose(x, FS, axle_hz, config)) == []


def test_mesh_modulated_by_a_damaged_pinion_is_a_gear_fault(rng):
    # A local tooth fault modulates the mesh once per pinion turn: sidebands at f_m ± k·f_pinion
    # (Randall, "Vibration-based condition monitoring", 2011, §3.6).
    x, config, axle_hz = _mesh(rng, 0.3)
    assert verdict(diagnose(x, FS, axle_hz, config)) == [GEAR]


def test_a_cracked_pinion_tooth_fills_the_mesh_sideband_family(rng):
    # A root crack softens one tooth: the mesh dips for about one tooth period once per
    # pinion turn, which spreads over the sidebands f_m ± n·f_pinion, n = 1..10, that the
    # pinion's synchronous average keeps (McFadden 1987; Zakrajsek et al., NASA TM-105950).
    gear = GearMesh(14, 63)
    axle_hz = 5.0
    pinion_hz = gear.pinion_hz(axle_hz)
    turn = (pinion_hz * T) % 1.0
    dip = 0.3 * np.exp(-0.5 * ((turn - 0.5) * 2 * gear.pinion_teeth) ** 2)
    tones = sum(np.cos(2 * np.pi * h * 63 * axle_hz * T) / h for h in (1, 2, 3))
    x = 0.3 * rng.standard_normal(N) + (1.0 - dip) * tones
    findings = diagnose(x, FS, axle_hz, DiagnosisConfig(gear=gear))
    assert verdict(findings) == [GEAR]
    assert findings[0].frequency_hz == pytest.approx(14 * pinion_hz)  # the mesh frequency
    assert findings[0].sideband_hz == pytest.approx(pinion_hz)  # the cracked pinion's speed
    assert findings[0].method.startswith("synchronous average")


def test_one_strong_pinion_sideband_is_a_gear_fault_one_axle_order_is_not(rng):
    # The engine's 0.5 mm crack answers in a few sidebands (one order 23-27 dB over the
    # noise, its family of 46 orders 6-10 dB). A sine of amplitude a at a whole order of a
    # shaft with P samples per turn over R turns stands (a·P/2)²/(P/R) = a²·P·R/4 over the
    # white noise (σ = 1): 0.08 at pinion order 9 (22.5 Hz: P = 569, R = 89) 81, 19 dB;
    # the family of 46 orders (81 + 46)/46, 4.4 dB. The same at axle order 60, in the axle
    # gear's family 63 ± 10 but a wheel's order too, is left to that family (3.7 dB).
    gear = GearMesh(14, 63)
    axle_hz = 5.0
    config = DiagnosisConfig(gear=gear)
    pinion = rng.standard_normal(N) + 0.08 * np.sin(2 * np.pi * 9 * gear.pinion_hz(axle_hz) * T)
    found = diagnose(pinion, FS, axle_hz, config)
    assert verdict(found) == [GEAR]
    assert found[0].method == "synchronous average, order 9"
    assert found[0].margin_db == pytest.approx(19.1, abs=1.5)  # 200 seeds: 19.2 ± 0.8 dB
    # Bonferroni over 1 channel x (2 families + the pinion's 24 odd orders); noise from the
    # nearest 2 x 32 of the R - 1 = 88 bins within half an order
    assert found[0].threshold_db == pytest.approx(
        max(config.sideband_detect_db, 10 * math.log10(fdist.isf(1e-4 / 26, 2, 2 * 64))))
    axle = rng.standard_normal(N) + 0.08 * np.sin(2 * np.pi * 60 * axle_hz * T)
    assert verdict(diagnose(axle, FS, axle_hz, config)) == []
    # Pinion order 8 is axle order 36 (the healthy bearing's 5 x BPFO with the cage's
    # slip): a 0.3 sine there stands 30.6 dB, and summed into the pinion's whole family
    # of 46 orders (1140 + 45) / 46, 14.1 dB over the 11 dB floor; it is left out.
    shared = rng.standard_normal(N) + 0.3 * np.sin(2 * np.pi * 8 * gear.pinion_hz(axle_hz) * T)
    assert verdict(diagnose(shared, FS, axle_hz, config)) == []


def test_order_tracked_gear_finding_reports_its_shaft_speed_in_hz(rng):
    # Axle 4.5 -> 5.5 Hz: the window is order-tracked and analysed in orders; the finding's
    # sideband spacing (the pinion speed) comes back in Hz at the mean speed, 22.5 Hz.
    gear = GearMesh(14, 63)
    axle_hz = 4.5 + T / SECONDS
    pinion_angle = 2 * np.pi * np.cumsum(gear.pinion_hz(axle_hz)) / FS
    x = rng.standard_normal(N) + 0.1 * np.sin(9 * pinion_angle)
    found = analyse_tracked(x, FS, DiagnosisConfig(gear=gear), axle_hz).findings
    assert verdict(found) == [GEAR]
    assert found[0].sideband_hz == pytest.approx(gear.pinion_hz(5.0), rel=1e-3)


def test_synchronous_noise_share_ignores_strong_content_below_the_first_order(rng):
    # White noise (σ = 1) alone: each order's TSA energy over its noise share is
    # F(2, 2(R - 1)), mean ≈ 1. A sine of amplitude a at a whole order o puts (a·P/2)² in
    # the TSA against a share P/R (P samples per turn, R turns): 0.05 at order 40 with
    # P = 640, R = 80 stands at 32, 15 dB. A rail-like sine 30 x the noise at 0.37 orders
    # must change neither: a per-turn DFT leaks it into every order (as 1/o²), which put
    # a healthy engine's share 20 dB too high at 300 km/h, and the line here at 1 dB.
    shaft_hz = 20.0
    x = (rng.standard_normal((1, N)) + 30.0 * np.sin(2 * np.pi * 0.37 * shaft_hz * T)
         + 0.05 * np.sin(2 * np.pi * 40 * shaft_hz * T))
    orders = np.arange(5, 100)
    signal, noise, noise_bins = synchronous_orders(x, FS, shaft_hz, orders)
    ratio = signal[0] / noise[0]
    assert noise_bins == 64  # the nearest 2 x 32 of the R - 1 = 79 within half an order
    assert np.mean(np.delete(ratio, 35)) == pytest.approx(1.0, abs=0.35)  # 94 orders: 3.4 σ
    assert 10 * math.log10(ratio[35]) == pytest.approx(15.0, abs=4.0)  # F(2, 128) spread


def test_tapered_synchronous_orders_keep_the_rail_band_out_of_high_orders(rng):
    # A record's ends do not meet: its jump leaks strong low-frequency content into every
    # order as 1/f² (the rail's band, 0-400 Hz, 40-50 dB over the gear's orders at
    # 300 km/h). Here a 100 Hz band (orders 0-5) 65 dB over the white noise (σ = 1),
    # whose own spectrum is under the noise from order 20 (8th-order filter). White noise
    # alone shares P/R = 8 of each order's TSA energy (P = 640 samples per turn, R = 80
    # turns); a 0.05 sine at order 40 stands a²·P·R/4 = 32 over it, 15 dB. Tapered, the
    # share stays the white noise's; untapered it stood 1.3-11.8 dB over it in these 4 records.
    from scipy import signal

    shaft_hz = 20.0
    orders = np.arange(20, 100)
    lowpass = signal.butter(8, 100.0, fs=FS, output="sos")
    excess = {False: [], True: []}
    for _ in range(4):
        rail = signal.sosfilt(lowpass, rng.standard_normal(N))
        x = (rng.standard_normal(N) + 300.0 * rail / rail.std()
             + 0.05 * np.sin(2 * np.pi * 40 * shaft_hz * T))
        for taper in (False, True):
            s, n, _ = synchronous_orders(x[None], FS, shaft_hz, orders, taper=taper)
            excess[taper].append(10 * math.log10(np.delete(n[0], 20).mean() / 8.0))
            if taper:
                assert 10 * math.log10(s[0, 20] / n[0, 20]) == pytest.approx(15.0, abs=3.0)
    assert np.abs(excess[True]).max() < 0.5  # 64 bins x 79 orders: ±0.06 dB (1σ)
    assert np.mean(excess[False]) > 3.0


def test_wheel_polygon_line(rng):
    # A third-order polygon forces the wheel at 3 x axle speed.
    axle_hz = 8.0
    x = rng.standard_normal(N) + 0.2 * np.sin(2 * np.pi * 3 * axle_hz * T)
    findings = diagnose(x, FS, axle_hz, DiagnosisConfig(polygon_orders=(1, 2, 3)))
    assert verdict(findings) == [POLYGON]
    assert findings[0].frequency_hz == pytest.approx(24.0)


def test_polygon_orders_beyond_the_angular_nyquist_are_named_not_fatal(rng):
    # 12.8 kHz at 8 Hz is 1600 samples per turn: order 900 cannot be judged; order 3 still is.
    axle_hz = 8.0
    x = rng.standard_normal(N) + 0.2 * np.sin(2 * np.pi * 3 * axle_hz * T)
    findings = diagnose(x, FS, axle_hz, DiagnosisConfig(polygon_orders=(3, 900)))
    assert verdict(findings) == [POLYGON]
    assert "above the angular Nyquist: orders 900" in findings[0].method
    alone = diagnose(x, FS, axle_hz, DiagnosisConfig(polygon_orders=(900,)))
    assert alone[0].method == "unresolved: needs orders below 800 at this rate and speed"


def test_low_polygon_order_is_judged_beside_high_orders(rng):
    # Each line's floor spans ±10 % of its own frequency: looking at order 22 (176 Hz) too
    # must not push the floor of the order-3 line (24 Hz) off the spectrum's low end.
    axle_hz = 8.0
    x = rng.standard_normal(N) + 0.2 * np.sin(2 * np.pi * 3 * axle_hz * T)
    findings = diagnose(x, FS, axle_hz, DiagnosisConfig(polygon_orders=(1, 2, 3, 20, 21, 22)))
    assert verdict(findings) == [POLYGON]
    assert findings[0].frequency_hz == pytest.approx(24.0)


def test_random_resonance_at_a_polygon_order_is_not_a_polygon(rng):
    # Rail irregularity excites wheel/rail resonances at random: a lightly damped hump at
    # 20 x axle speed peaks in a single spectrum, but is not locked to the wheel's angle,
    # so the axle's synchronous average keeps nothing of it; a polygon line of the
    # hump's rms is locked to it and found (15-17 dB against an 11 dB threshold).
    from scipy import signal

    axle_hz = 8.0
    b, a = signal.iirpeak(20 * axle_hz, 40.0, FS)
    hump = signal.lfilter(b, a, rng.standard_normal(N))
    hump *= 1.0 / hump.std()
    config = DiagnosisConfig(polygon_orders=(1, 2, 3, 20, 21, 22))
    x = 0.3 * rng.standard_normal(N) + hump
    assert verdict(diagnose(x, FS, axle_hz, config)) == []
    line = math.sqrt(2) * np.sin(2 * np.pi * 20 * axle_hz * T)
    findings = diagnose(x + line, FS, axle_hz, config)
    assert verdict(findings) == [POLYGON]
    assert findings[0].frequency_hz == pytest.approx(160.0)
    assert findings[0].method == "synchronous average"


def test_polygon_order_on_a_pinion_harmonic_is_not_judged(rng):
    # Gear 14/63: the pinion turns 4.5 times per axle turn, so its 4th harmonic is axle
    # order 18; a line there is the pinion's as much as the wheel's.
    axle_hz = 8.0
    x = rng.standard_normal(N) + 0.2 * np.sin(2 * np.pi * 18 * axle_hz * T)
    config = DiagnosisConfig(gear=GearMesh(14, 63), polygon_orders=(3, 18, 20))
    polygon = next(f for f in diagnose(x, FS, axle_hz, config) if f.component == POLYGON)
    assert not polygon.detected
    assert polygon.harmonics_db[1] == -np.inf
    assert "orders 18" in polygon.method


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


def test_level_tracker_hysteresis():
    tracker = LevelTracker(
        warn_db=6.0, error_db=12.0, hysteresis_db=2.0, raise_after=2, clear_after=3
    )
    margins = [7, 7, 13, 13, 13, 11, 11, 11, 11, 5, 5, 5, 5, 3, 3, 3]
    levels = [tracker.update(OUTER, m) for m in margins]
    # WARN after two windows >= 6 dB; ERROR after two >= 12; 11 dB stays ERROR (within 2 dB
    # hysteresis), 9.9 would not; then three windows below 10 fall to WARN, three below 4 to OK.
    assert levels[:2] == [Level.OK, Level.WARN]
    assert levels[3] == Level.ERROR
    assert levels[5:9] == [Level.ERROR] * 4
    assert levels[11] == Level.WARN
    assert levels[12] == Level.WARN
    assert levels[15] == Level.OK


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
    bank = EnvelopeBank(df, power, ((1000.0, 2000.0),), ("cpw",), 50.0)
    finding = next(f for f in bearing_findings(bank, config, SHAFT_HZ)
                   if f.component == component)
    assert finding.harmonics_db[0] == pytest.approx(14.8, abs=0.3)
    assert finding.harmonics_db[2] < 1.0
    assert finding.detected is found


def test_outer_race_harmonic_is_sought_where_rounding_puts_it_and_alone_stands_for_itself():
    # The fundamental rounded to its bin puts harmonic h up to h/2 bins off h·k1: the third
    # two bins off still counts, a slope or noise valley without a peak counts as its own
    # small margin (not as no evidence: about 1 in 7 noise windows of ±1 bin holds no peak),
    # and with one harmonic the comb is its line.
    df = 0.25
    power = np.ones((1, 4000))

    def weakest(harmonics: int = 3) -> float:
        return comb_evidence(power, df, 720 * df, 0.015, harmonics, every_harmonic=True)[1][0]

    power[0, [720, 1440, 2162]] = 30.0  # 14.8 dB; the third at 3·720 + 2
    assert weakest() == pytest.approx(14.8, abs=0.1)
    power[0, 2161:2165] = [10.0, 20.0, 30.0, 20.0]  # smeared, centred past the ±2 window:
    assert weakest() == pytest.approx(13.0, abs=0.1)  # its flank at 2162, no peak in the window
    power[0, 2161:2165] = 1.0  # the third harmonic gone: the flat floor, 0 dB
    assert weakest() == 0.0
    power[0, 2150:2170] = np.linspace(1.0, 1.5, 20)  # a slope with no peak near 3·720:
    assert weakest() < 2.0
    assert weakest(harmonics=1) == pytest.approx(14.8, abs=0.1)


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
