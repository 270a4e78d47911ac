"""Time the diagnostics on 1 s of 3-channel data at 25.6 kHz (target: under 20 ms).

Run: .venv/bin/python benchmarks/diagnostics_speed.py [--windows N]

Uses the seed paper's axle box: NJ2232 bearing (17 rollers, d = 34 mm, D = 225 mm; DESIGN.md
§6) on the axle at 5.926 Hz, gear 14/63, the wheelset's polygon orders (1-3, 18-24), and the
live path (`Diagnoser.update`, with its running average), on noise with an outer-race
impulse train.
"""

import argparse
import time

import numpy as np

from rotor_sim.dsp.diagnose import Diagnoser
from rotor_sim.dsp.findings import WHEEL_POLYGON_ORDERS, DiagnosisConfig, GearMesh
from rotor_sim.dsp.indicators import indicators
from rotor_sim.model.kinematics import BearingGeometry, bearing_frequencies

FS = 25_600.0
AXLE_HZ = 1600 / 60 * 14 / 63


def window(rng: np.random.Generator, bpfo: float) -> np.ndarray:
    """1 s, 3 channels: Gaussian noise plus a 4 kHz resonance struck at BPFO (1 % slip)."""
    n = int(FS)
    x = rng.standard_normal((n, 3))
    t = np.arange(200) / FS
    ring = np.exp(-1500 * t) * np.sin(2 * np.pi * 4000 * t)
    periods = (1.0 + 0.01 * rng.standard_normal(int(1.2 * bpfo))) / bpfo
    times = np.cumsum(periods)
    strikes = np.zeros(n)
    strikes[(times[times < 1.0] * FS).astype(int)] = 3.0
    x[:, 0] += np.convolve(strikes, ring)[:n]
    return x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--windows", type=int, default=30, help="windows to time")
    args = parser.parse_args()
    geometry = BearingGeometry(17, 0.034, 0.225)
    config = DiagnosisConfig(
        bearing=geometry,
        gear=GearMesh(14, 63),
        polygon_orders=WHEEL_POLYGON_ORDERS,
    )
    rng = np.random.default_rng(0)
    windows = [window(rng, bearing_frequencies(geometry, AXLE_HZ).bpfo) for _ in range(5)]
    diagnoser = Diagnoser(config)
    diagnoser.update(windows[0], FS, AXLE_HZ)  # warm-up (imports, FFT plans)
    times = []
    for i in range(args.windows):
        x = windows[i % len(windows)]
        start = time.perf_counter()
        findings = diagnoser.update(x, FS, AXLE_HZ)
        indicators(x)
        times.append(time.perf_counter() - start)
    ms = np.array(times) * 1e3
    print(
        f"diagnostics, 1 s x 3 channels at {FS:.0f} Hz: median {np.median(ms):.1f} ms, "
        f"p90 {np.percentile(ms, 90):.1f} ms, max {ms.max():.1f} ms over {len(ms)} windows "
        f"(target < 20 ms)"
    )
    print("last verdict:", [f.component for f in findings if f.detected])


if __name__ == "__main__":
    main()
