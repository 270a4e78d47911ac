"""Time the diagnostics on 1 s of 3-channel data at 25.6 kHz (target: under 20 ms).

Run: .venv/bin/python benchmarks/diagnostics_speed.py [--windows N]

Uses the seed paper's axle box: NJ2232 bearing (17 rollers, d = 34 mm, D = 225 mm; DESIGN.md
§6) on the axle at 5.926 Hz, gear 14/63, the wheelset's polygon orders (1-3, 18-24), and the
live path (`Diagnoser.update`, with its running average, and the condition indicators), on
noise with an outer-race impulse train in the load channel az.

Four figures, each with the ratio to a baseline timed in the same run (a plain squared
envelope spectrum of the window's 3 channels over the whole band: one FFT pair, what a simple
envelope analysis costs) and the CPU time of all threads: the live node's set-up (bearings
judged on the load channel, as the node does with the simulator's accel/info; glibc keeping
freed memory, as every ``rotor-sim`` process does: rotor_sim.allocator; the synchronous
records computed ahead on a worker thread, rotor_sim.dsp.synchronous.ShaftRecords), the same
on one thread, the same with glibc's default thresholds (measured first, before they are
changed), and every channel judged for the bearings (a recording without a load channel,
e.g. ``rotor-sim analyze``).
"""

import argparse
import dataclasses
import time
from unittest import mock

import numpy as np

from rotor_sim.allocator import keep_freed_memory
from rotor_sim.dsp import synchronous
from rotor_sim.dsp.diagnose import Diagnoser
from rotor_sim.dsp.envelope import squared_envelope_spectrum
from rotor_sim.dsp.findings import WHEEL_POLYGON_ORDERS, DiagnosisConfig, GearMesh
from rotor_sim.dsp.indicators import indicators
from rotor_sim.model.channels import CHANNELS, LOAD_CHANNEL
from rotor_sim.model.config import node_params
from rotor_sim.model.kinematics import BearingGeometry, bearing_frequencies
from rotor_sim.nodes import DIAGNOSTICS_NODE
from rotor_sim.paths import config_dir
from rotor_sim.worker import NoWorker

FS = 25_600.0
AXLE_HZ = 1600 / 60 * 14 / 63
LOAD = CHANNELS.index(LOAD_CHANNEL)  # az


def window(rng: np.random.Generator, bpfo: float) -> np.ndarray:
    """1 s, 3 channels: Gaussian noise plus a 4 kHz resonance struck at BPFO (1 % slip) in az."""
    n = int(FS)
    x = rng.standard_normal((n, 3))
    t = np.arange(200) / FS
    ring = np.exp(-1500 * t) * np.sin(2 * np.pi * 4000 * t)
    periods = (1.0 + 0.01 * rng.standard_normal(int(1.2 * bpfo))) / bpfo
    times = np.cumsum(periods)
    strikes = np.zeros(n)
    strikes[(times[times < 1.0] * FS).astype(int)] = 3.0
    x[:, LOAD] += np.convolve(strikes, ring)[:n]
    return x


def baseline_ms(windows: list[np.ndarray], count: int) -> float:
    """Median time of a plain squared envelope spectrum of a window's 3 channels, ms."""
    times = []
    for i in range(count):
        x = windows[i % len(windows)]
        start = time.perf_counter()
        squared_envelope_spectrum(x.T, FS)
        times.append(time.perf_counter() - start)
    return float(np.median(times) * 1e3)


def time_windows(config: DiagnosisConfig, windows: list[np.ndarray], count: int) -> str:
    """Median, p90 and max wall time of ``count`` windows through a fresh Diagnoser, the
    median's ratio to :func:`baseline_ms` timed just after, the CPU time of every thread a
    window, and the last verdict."""
    diagnoser = Diagnoser(config)
    diagnoser.update(windows[0], FS, AXLE_HZ)  # warm-up (imports, FFT plans)
    times, cpu = [], []
    for i in range(count):
        x = windows[i % len(windows)]
        start, start_cpu = time.perf_counter(), time.process_time()
        findings = diagnoser.update(x, FS, AXLE_HZ)
        indicators(x)
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    ms = np.array(times) * 1e3
    found = [f.component for f in findings if f.detected]
    baseline = baseline_ms(windows, count)
    return (f"median {np.median(ms):.1f} ms ({np.median(ms) / baseline:.1f} x the plain SES's "
            f"{baseline:.1f} ms), p90 {np.percentile(ms, 90):.1f} ms, max {ms.max():.1f} ms "
            f"over {len(ms)} windows, CPU {np.median(cpu) * 1e3:.1f} ms; verdict {found}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--windows", type=int, default=30, help="windows to time")
    args = parser.parse_args()
    geometry = BearingGeometry(17, 0.034, 0.225)
    _, p = node_params(config_dir() / "diagnostics.yaml", DIAGNOSTICS_NODE)
    node = DiagnosisConfig(
        bearing=geometry,
        gear=GearMesh(14, 63),
        polygon_orders=WHEEL_POLYGON_ORDERS,
        search_excess_db=p["search_excess_db"],
        bearing_channels=(LOAD,),
    )
    rng = np.random.default_rng(0)
    windows = [window(rng, bearing_frequencies(geometry, AXLE_HZ).bpfo) for _ in range(5)]
    print(f"diagnostics, 1 s x 3 channels at {FS:.0f} Hz (target < 20 ms):")
    defaults = time_windows(node, windows, args.windows)
    if not keep_freed_memory():
        print("  (not glibc: the allocator keeps its own thresholds)")
    print(f"  live node's set-up:          {time_windows(node, windows, args.windows)}")
    with mock.patch.object(synchronous, "_AHEAD", NoWorker()):  # the records where used
        print(f"  the same on one thread:      {time_windows(node, windows, args.windows)}")
    print(f"  the same, glibc's defaults:  {defaults}")
    every = dataclasses.replace(node, bearing_channels=None)
    print(f"  bearings on every channel:   {time_windows(every, windows, args.windows)}")


if __name__ == "__main__":
    main()
