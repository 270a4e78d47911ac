"""Where a simulated fault is detectable: its matched-filter deflection d² by band and by bin.

Run: .venv/bin/python benchmarks/fault_response.py SCENARIO:SCALE:KMH [...] [--window-s S]
     [--top N]     e.g. wheel_polygon:0.25:150 root_crack:0.25:300

Each case is built as in ``benchmarks/detection.py`` (same seed, transient and window). The
fault run less the fault-free run with the same seed is the fault's own response; each rfft
bin's share of its d² against 8 fault-free windows (``rotor_sim.dsp.detectability``) is
summed per channel over frequency bands, and the strongest bins are listed in axle and
pinion orders. A line on a whole order of a shaft is locked to it and a detector can find
it without knowing the rail; d² spread over a band is the fault's change of the random
response, which the bound of ``detection.py`` counts as known but no detector can know.
"""

import argparse
import itertools

import numpy as np
from detection import Case, fault_deflection, scaled_simulation, window

from rotor_sim.model.channels import ACCEL_CHANNELS

BAND_EDGES_HZ = (0, 20, 50, 100, 200, 500, 1000, 2000, 4000, 8000, 12800)


def parse_case(text: str) -> Case:
    """``SCENARIO:SCALE:KMH`` -> Case (the scenario's seed)."""
    try:
        scenario, scale, speed = text.split(":")
        return Case(scenario, float(scale), float(speed))
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"{text!r}: expected SCENARIO:SCALE:KMH") from error


def report(case: Case, window_s: float, top: int) -> str:
    """The case's d² in dB (total, per channel), per band and channel, and its ``top`` bins."""
    sim = scaled_simulation(case)
    block = window(sim, window_s)
    d2 = fault_deflection(case, block.accel, window_s)
    freqs = np.fft.rfftfreq(block.accel.shape[0], 1.0 / sim.fs_out)
    axle_hz = float(np.mean(block.axle_speed_hz))
    pinion_hz = axle_hz / sim.axle_ratio
    with np.errstate(divide="ignore"):
        per_channel = " / ".join(f"{10 * np.log10(v):.1f}" for v in d2.sum(axis=-1))
        lines = [
            f"{case.scenario} x{case.scale:g} at {case.speed_kmh:g} km/h (axle {axle_hz:.2f} Hz, "
            f"pinion {pinion_hz:.2f} Hz): d² {10 * np.log10(d2.sum()):.1f} dB, "
            f"{' / '.join(ACCEL_CHANNELS)} {per_channel} dB",
            "",
            f"| band Hz | d² {' | '.join(ACCEL_CHANNELS)} |",
            "|---" * (len(ACCEL_CHANNELS) + 1) + "|",
        ]
    for low, high in itertools.pairwise(BAND_EDGES_HZ):
        inside = (freqs >= low) & (freqs < high)
        lines.append(f"| {low}-{high} | "
                     + " | ".join(f"{v:.2f}" for v in d2[:, inside].sum(axis=-1)) + " |")
    lines += ["", f"| Hz | axle order | pinion order | d² {' | '.join(ACCEL_CHANNELS)} |",
              "|---" * (len(ACCEL_CHANNELS) + 3) + "|"]
    for k in np.argsort(d2.sum(axis=0))[::-1][:top]:
        lines.append(f"| {freqs[k]:.1f} | {freqs[k] / axle_hz:.2f} | {freqs[k] / pinion_hz:.2f} | "
                     + " | ".join(f"{v:.2f}" for v in d2[:, k]) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="+", type=parse_case, help="SCENARIO:SCALE:KMH")
    parser.add_argument("--window-s", type=float, default=2.0, help="analysis window, s")
    parser.add_argument("--top", type=int, default=12, help="strongest bins listed")
    args = parser.parse_args()
    print("\n\n".join(report(case, args.window_s, args.top) for case in args.cases))


if __name__ == "__main__":
    main()
