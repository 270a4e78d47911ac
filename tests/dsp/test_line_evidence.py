"""Spectral line evidence (rotor_sim.dsp.line_evidence)."""

import numpy as np
import pytest

from rotor_sim.dsp.line_evidence import comb_evidence, line_margins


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


def test_the_fundamental_is_sought_in_the_bins_a_line_within_the_slip_can_peak_in():
    # A line at f within ±slip peaks in the nearest bin of some f' in f·(1 ± slip): at
    # 12.73 bins and 1.5 % only bin 13 (12.54-12.92), so a peak at bin 14, 10 % off, is
    # not the line (it was, with a floor of ±1 bin: a healthy window's cage alarm); at 564.2
    # bins the window is 556-573, as ceil(slip·k) gave it.
    power = np.ones((1, 2000))
    power[0, 14] = 30.0

    def fundamental(k: float) -> tuple[float, float]:
        line_bin, _, per_h = comb_evidence(power, 1.0, k, 0.015, 1)
        return float(line_bin[0]), float(per_h[0, 0])

    assert fundamental(12.73)[1] < 1.0  # a flat floor there: no line
    power[0, 13] = 30.0
    assert fundamental(12.73) == (13.0, pytest.approx(14.8, abs=0.1))
    power[0, [13, 14, 556, 573]] = [1.0, 1.0, 30.0, 1.0]
    assert fundamental(564.2) == (556.0, pytest.approx(14.8, abs=0.1))  # 1.46 % low
    power[0, [556, 574]] = [1.0, 30.0]
    assert fundamental(564.2)[1] < 1.0  # 1.7 % high: outside


def test_a_comb_without_its_fundamental_reports_the_expected_line_and_its_multiples():
    # A review (2026-12-17): with no local maximum in the fundamental's window the edge of
    # the window was reported as the line (CWRU 130's rolling element "at 139.0 Hz" of
    # 141.1, harmonics none), and the harmonics were sought at its multiples. With a
    # falling slope over the window there is no line: the expected bin is reported, and
    # the second harmonic, a line at exactly 2 x 400 bins, is found there (14.8 dB).
    power = np.ones((1, 2000))
    power[0, 390:411] = np.linspace(3.0, 2.0, 21)  # no peak within ±6 of bin 400
    power[0, 800] = 30.0
    line_bin, _, per_h = comb_evidence(power, 1.0, 400.0, 0.015, 2)
    assert float(line_bin[0]) == 400.0 and per_h[0, 0] == -np.inf
    assert per_h[0, 1] == pytest.approx(14.8, abs=0.1)
    power[0, 380:420] = 0.0  # no power there: every bin a tied "peak" (a second review)
    assert float(comb_evidence(power, 1.0, 400.0, 0.015, 2)[0][0]) == 400.0


def test_each_line_has_its_own_floor_of_neighbours_within_a_tenth_of_its_frequency():
    # The definition, computed directly: a line's floor is the median of the bins from
    # exclude + 1 to max(10 % of its bin, 8, exclude + 4) on either side. Here four lines of
    # floor lengths 16 to 700 bins are judged in one call on a skewed (exponential) spectrum,
    # where a floor of the wrong bins or a padded median shows at once.
    rng = np.random.default_rng(3)
    power = rng.exponential(size=(2, 8000))
    centres = np.array([[40, 400, 2500, 3600], [41, 380, 2490, 3590]])
    power[np.arange(2)[:, None], centres] = 50.0  # the lines, far over exponential noise
    exclude = 2
    _, margin = line_margins(power, centres, 1, exclude=exclude)
    for row in range(2):
        for j in range(4):
            half = max(int(0.1 * centres[:, j].max()), 8, exclude + 4)  # widest over the rows
            c = centres[row, j]
            side = np.r_[power[row, c - half:c - exclude], power[row, c + exclude + 1:c + half + 1]]
            assert margin[row, j] == pytest.approx(10 * np.log10(50.0 / np.median(side)),
                                                   abs=1e-9)


def test_one_spectrum_and_one_fault_frequency_give_scalars():
    # power (bins,) and a float fault_hz: a line, a margin and the harmonics without any
    # leading axis (a reshape to () had raised TypeError; a review).
    power = np.ones(1000)
    power[[100, 200, 300]] = 30.0  # 14.8 dB over a flat floor
    line_hz, margin, per_h = comb_evidence(power, 1.0, 100.2, 0.015, 3)
    assert line_hz.shape == margin.shape == () and per_h.shape == (3,)
    assert float(line_hz) == 100.0
    assert float(margin) == pytest.approx(14.8, abs=0.1)
