"""Spectral line evidence (rotor_sim.dsp.line_evidence)."""

import numpy as np
import pytest

from rotor_sim.dsp.line_evidence import comb_evidence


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
