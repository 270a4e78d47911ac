"""Synthetic axle-box signals with known answers, shared by the dsp tests."""

import numpy as np
import pytest

from rotor_sim.model.kinematics import BearingGeometry

#: The synthetic windows of the verdict tests: 4 s at 12.8 kHz.
FS = 12_800.0
SECONDS = 4
N = int(SECONDS * FS)
T = np.arange(N) / FS


def impacts(
    n: int,
    fs: float,
    rate_hz: float,
    resonance_hz: float,
    amplitude: float,
    rng: np.random.Generator,
    slip: float = 0.01,
    damping_per_s: float = 1500.0,
) -> np.ndarray:
    """A resonance struck at ``rate_hz`` with random slip, as a defect strikes (n samples).

    Real bearings jitter by 1-2 % (Randall & Antoni, MSSP 25 (2011), §2.1); that is what makes
    the impacts cyclostationary rather than a line spectrum that pre-whitening would remove.
    """
    periods = (1.0 + slip * rng.standard_normal(int(n / fs * rate_hz) + 4)) / rate_hz
    times = np.cumsum(periods) - periods[0] * rng.uniform()
    times = times[(times >= 0) & (times < n / fs)]
    strikes = np.zeros(n)
    np.add.at(strikes, (times * fs).astype(int), amplitude)
    t = np.arange(int(8 * fs / damping_per_s)) / fs
    ring = np.exp(-damping_per_s * t) * np.sin(2 * np.pi * resonance_hz * t)
    return np.convolve(strikes, ring)[:n]


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20070101)


@pytest.fixture
def nj2232() -> BearingGeometry:
    """The seed axle-box bearing as DESIGN.md §6 sizes it (17 rollers, d 34 mm, D 225 mm)."""
    return BearingGeometry(17, 0.034, 0.225)
