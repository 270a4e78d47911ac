"""Gear and wheel polygon verdicts on the synchronous average (rotor_sim.dsp.synchronous)."""

import math

import numpy as np
import pytest
from scipy.stats import f as fdist

from rotor_sim.dsp import synchronous
from rotor_sim.dsp.diagnose import analyse_tracked, diagnose
from rotor_sim.dsp.errors import SignalError
from rotor_sim.dsp.findings import GEAR, POLYGON, DiagnosisConfig, GearMesh, verdict
from rotor_sim.dsp.synchronous import (
    ShaftRecords,
    effective_orders,
    fast_angular_rate,
    largest_prime_factor,
    order_limit,
    periodic_tukey,
    sideband_threshold_db,
    synchronous_orders,
)
from rotor_sim.worker import NoWorker

from .conftest import FS, SECONDS, N, T


@pytest.mark.parametrize("n", [0, 1, 2, 16, 37, 1001, 51200])
@pytest.mark.parametrize("fraction", [0.0, 0.05, 0.5, 0.9, 1.0, 1.5])
def test_the_periodic_tukey_window_is_scipys(n, fraction):
    from scipy.signal.windows import tukey  # the reference, too slow to import in the package

    np.testing.assert_allclose(periodic_tukey(n, fraction), tukey(n, fraction, sym=False),
                               rtol=0, atol=1e-12)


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
    # White noise (σ = 1) alone: each order's TSA energy over its noise share is F(2, 2·m)
    # for m noise bins, mean ≈ 1. A sine of amplitude a at a whole order o puts (a·P/2)² in
    # the TSA against a share P/R (P samples per turn, R turns): 0.05 at order 40 with
    # P = 640, R = 80 stands at 32, 15 dB. A rail-like sine 30 x the noise at 0.37 orders
    # must change neither: a per-turn DFT leaks it into every order (as 1/o²), which put
    # a healthy engine's share 20 dB too high at 300 km/h, and the line here at 1 dB.
    shaft_hz = 20.0
    x = (rng.standard_normal((1, N)) + 30.0 * np.sin(2 * np.pi * 0.37 * shaft_hz * T)
         + 0.05 * np.sin(2 * np.pi * 40 * shaft_hz * T))
    orders = np.arange(5, 100)
    signal, noise, noise_bins = synchronous_orders(ShaftRecords(x, FS), shaft_hz, orders)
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
            s, n, _ = synchronous_orders(ShaftRecords(x[None], FS), shaft_hz, orders,
                                         taper=taper)
            excess[taper].append(10 * math.log10(np.delete(n[0], 20).mean() / 8.0))
            if taper:
                assert 10 * math.log10(s[0, 20] / n[0, 20]) == pytest.approx(15.0, abs=3.0)
    assert np.abs(excess[True]).max() < 0.5  # 64 bins x 79 orders: ±0.06 dB (1σ)
    assert np.mean(excess[False]) > 3.0
    # The taper's gain is divided out: the line alone keeps (a·P/2)² = 256 exactly.
    line = 0.05 * np.sin(2 * np.pi * 40 * shaft_hz * T)
    alone = synchronous_orders(ShaftRecords(line[None], FS), shaft_hz, np.array([40]),
                               taper=True)[0]
    assert alone[0, 0] == pytest.approx((0.05 * 640 / 2) ** 2, rel=1e-3)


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
    assert findings[0].method == "synchronous average, order 20"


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


def test_family_threshold_holds_when_one_orders_noise_outweighs_the_rest(rng):
    # Under noise each order's TSA energy is its share N_i times an exponential, and each
    # share is estimated from m = 64 bins. With equal shares the family's energy over its
    # noise is F(2k, 2km); when three of 24 orders hold 3000, 1000 and 300 x the others'
    # noise (the rail's band at pinion orders 4-6 at low speed) the sum is worth about 2
    # orders (Satterthwaite 1946), and the F quantile for 24 is exceeded 18 x too often.
    k, m, draws = 24, 64, 20_000
    shares = np.ones(k)
    shares[:3] = (3000.0, 1000.0, 300.0)
    energy = shares * rng.exponential(size=(draws, k))
    estimate = shares * rng.chisquare(2 * m, size=(draws, k)) / (2 * m)
    family_db = 10 * np.log10(energy.sum(axis=-1) / estimate.sum(axis=-1))
    effective = effective_orders(estimate)[:, 0]
    assert np.median(effective) == pytest.approx(1.85, abs=0.1)  # (ΣN)² / ΣN² = 1.85
    rate = np.mean(family_db > sideband_threshold_db(effective, effective * m, 1e-2))
    assert rate == pytest.approx(1e-2, rel=0.4)  # 1.2e-2 measured
    assert np.mean(family_db > sideband_threshold_db(k, k * m, 1e-2)) > 0.1
    equal = effective_orders(np.ones((1, k)))
    assert equal[0, 0] == pytest.approx(k)


def test_a_window_of_too_few_pinion_turns_says_so(rng):
    # 0.15 s at axle 5 Hz holds 3.4 turns of the 22.5 Hz pinion, fewer than MIN_REVOLUTIONS.
    x = rng.standard_normal(int(0.15 * FS))
    gear = next(f for f in diagnose(x, FS, 5.0, DiagnosisConfig(gear=GearMesh(14, 63)))
                if f.component == GEAR)
    assert not gear.detected
    assert gear.method == "unresolved: needs 4 pinion turns, has 3.4"


def test_a_slow_dft_length_per_turn_is_moved_only_a_little():
    # 61.7 km/h (the seed's 1600 rpm): 25600 / 5.9299 Hz = 4317 = 3 x 1439 samples per axle
    # turn, whose DFT took 1 ms; 4320 is 0.07 % away. 224 km/h: 1190 = 2·5·7·17 stays, and
    # so does 268 = 4 x 67 (the fast 270 would be 0.75 % off); the orders judged keep the
    # mean rate's Nyquist.
    assert largest_prime_factor(4317) == 1439 and largest_prime_factor(1190) == 17
    assert fast_angular_rate(25600.0, 5.9299) == 4320
    assert fast_angular_rate(25600.0, 21.51) == 1190
    assert fast_angular_rate(25600.0, 95.6) == 268
    assert order_limit(25600.0, 5.9299) == 4317 // 2


def test_records_computed_ahead_on_the_worker_equal_those_computed_on_demand(rng):
    # ShaftRecords.compute_ahead runs the resampling and DFTs on a worker thread; the
    # spectra, and so every verdict, must be the ones the caller would compute itself.
    x, _, axle_hz = _mesh(rng, 0.3)
    chans = np.stack((x, rng.standard_normal(N)))
    pinion_hz = GearMesh(14, 63).pinion_hz(axle_hz)
    wanted = [(axle_hz, False), (pinion_hz, True), (axle_hz, True)]
    ahead = ShaftRecords(chans, FS)
    ahead.compute_ahead(wanted)
    for shaft_hz, taper in wanted:
        spectrum, revs, gain = ahead.spectrum(shaft_hz, taper)
        expected, expected_revs, expected_gain = ShaftRecords(chans, FS).spectrum(shaft_hz, taper)
        np.testing.assert_array_equal(spectrum, expected)
        assert (revs, gain) == (expected_revs, expected_gain)
    assert gain < 1.0 and revs == math.floor(N / FS * axle_hz)  # tapered, whole turns
    assert not spectrum.flags.writeable  # shared by every caller


def test_records_closed_no_longer_read_the_window(rng):
    # analyse closes its records however it ends (an error in the bearing part included),
    # so the caller may reuse its window's array the moment analyse returns.
    chans = rng.standard_normal((1, N))
    records = ShaftRecords(chans, FS)
    records.compute_ahead([(5.0, False)])
    records.close()
    expected = ShaftRecords(chans.copy(), FS).spectrum(5.0, False)[0]
    chans[:] = 0.0
    np.testing.assert_array_equal(records.spectrum(5.0, False)[0], expected)


def test_records_are_computed_where_asked_when_the_worker_takes_no_more(rng, monkeypatch):
    # While the interpreter shuts down the executor refuses work: a thread still diagnosing
    # then got a RuntimeError, not a verdict.
    monkeypatch.setattr(synchronous, "_AHEAD", NoWorker())
    records = ShaftRecords(rng.standard_normal((1, N)), FS)
    records.compute_ahead([(5.0, False)])
    assert records.spectrum(5.0, False) is not None


def test_an_error_on_the_worker_is_raised_to_the_caller(rng):
    # The speed is checked where the record is resampled, on the worker: the caller's
    # first spectrum must raise it, not a later window, and not lose it.
    records = ShaftRecords(rng.standard_normal((1, N)), FS)
    records.compute_ahead([(-5.0, False)])
    with pytest.raises(SignalError, match="shaft_hz"):
        records.spectrum(5.0, False)
    assert records.spectrum(5.0, False) is not None  # the worker's error is raised once
