"""Bearing faults in the live node's windows: how many consecutive windows find them.

Run: .venv/bin/python benchmarks/live_windows.py [--window-s 1] [--hop-s 0.5] [--record-s 5]
     [--detect-db 13] [--speeds 60,150,300]

For each bearing fault scenario at the seed's size and 1/4 of it, at each speed, the engine
runs ``--record-s`` after its start-up transient (``benchmarks/detection.py``) and every window
of ``--window-s`` hopping ``--hop-s`` is diagnosed on its own with the live node's detection
margin (``config/diagnostics.yaml``: 13 dB; bearings on the load channel). Prints,
per case, each window's margin of the fault's component (``*``: right, the fault and nothing
else) and the share of windows right per fault and size. The node raises a level after two
windows in a row (``raise_after``), so runs of misses matter as much as the share.
"""

import argparse

import detection

from rotor_sim.dsp.diagnose import analyse_tracked
from rotor_sim.dsp.findings import verdict

BEARING_FAULTS = ("outer_race", "inner_race", "rolling_element")


def window_margins(case: detection.Case, record_s: float, window_s: float, hop_s: float,
                   detect_db: float) -> list[tuple[float, bool]]:
    """(margin of the case's component in dB, right) for each window of one run."""
    sim = detection.scaled_simulation(case)
    block = detection.window(sim, record_s)
    config = detection.diagnosis_config(sim, detect_db)
    n, hop = round(window_s * sim.fs_out), round(hop_s * sim.fs_out)
    out = []
    for start in range(0, block.accel.shape[0] - n + 1, hop):
        part = slice(start, start + n)
        findings = analyse_tracked(block.accel[part], sim.fs_out, config,
                                   block.axle_speed_hz[part]).findings
        margin = next(f.margin_db for f in findings if f.component == case.expected)
        out.append((margin, set(verdict(findings)) == {case.expected}))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--window-s", type=float, default=1.0, help="window, s")
    parser.add_argument("--hop-s", type=float, default=0.5, help="hop between windows, s")
    parser.add_argument("--record-s", type=float, default=5.0, help="run per case, s")
    parser.add_argument("--detect-db", type=float, default=13.0, help="detection margin, dB")
    parser.add_argument("--speeds", default="60,150,300", help="train speeds, km/h")
    args = parser.parse_args()
    speeds = tuple(float(v) for v in args.speeds.split(","))
    for scenario in BEARING_FAULTS:
        for scale in (1.0, 0.25):
            right = total = 0
            for speed in speeds:
                case = detection.Case(scenario, scale, speed)
                rows = window_margins(case, args.record_s, args.window_s, args.hop_s,
                                      args.detect_db)
                right += sum(ok for _, ok in rows)
                total += len(rows)
                shown = " ".join(f"{m:.1f}{'*' if ok else ''}" for m, ok in rows)
                print(f"{scenario} {scale:g} {speed:.0f} km/h: {shown}")
            print(f"{scenario} at {scale:g} x the seed's size: right in {right} of {total} "
                  f"windows ({100 * right / total:.0f} %)\n")


if __name__ == "__main__":
    main()
