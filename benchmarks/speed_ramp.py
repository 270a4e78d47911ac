"""Late blocks of the engine paced in real time through speed ramps, with the propagators
built ahead on the worker thread and on the caller's thread (the baseline, same run).

Run: .venv/bin/python benchmarks/speed_ramp.py

Each ramp starts from the seed's 61.7 km/h (a healthy run), set as the live simulator sets
a ``speed_profile`` (``Simulation.reconfigure``); blocks of 1024 samples at 25.6 kHz are due
every 40 ms as the simulator node paces them, and a block is late when it starts more than
one block period after it was due (the node's ``late_blocks``). A rebuild comes every 2 %
of speed change (``REBUILD_SPEED_CHANGE``); a train accelerates at about 1 m/s² at most.
"""

import argparse
import time
from contextlib import nullcontext
from unittest import mock

import numpy as np

from rotor_sim.commands.simulate import make_simulation
from rotor_sim.model import simulation
from rotor_sim.nodes.simulator import with_speed
from rotor_sim.worker import NoWorker

BLOCK = 1024
START_KMH = 61.7
#: (end speed km/h, ramp s): 0.7, 1.1 and 3.2 m/s².
RAMPS = ((100.0, 15.0), (100.0, 10.0), (120.0, 5.0))


def paced(end_kmh: float, ramp_s: float, ahead: bool) -> str:
    """Late blocks and step times of the ramp plus 1 s, paced in real time."""
    with nullcontext() if ahead else mock.patch.object(simulation, "_PROPAGATORS",
                                                       NoWorker()):
        sim = make_simulation(None, "healthy", START_KMH, 1)
        period = BLOCK / sim.fs_out
        sim.step(BLOCK)
        sim.reconfigure(with_speed(sim.scenario, START_KMH, [0.0, START_KMH, ramp_s, end_kmh],
                                   sim.time))
        count = round((ramp_s + 1.0) / period)
        start, late, steps = time.perf_counter(), 0, []
        for i in range(count):
            due = start + (i + 1) * period
            now = time.perf_counter()
            if now < due:
                time.sleep(due - now)
            elif now - due > period:
                late += 1
            begin = time.perf_counter()
            sim.step(BLOCK)
            steps.append(time.perf_counter() - begin)
    ms = np.array(steps) * 1e3
    return (f"{late:3d} late of {count}, a block's step median {np.median(ms):.1f} ms, p90 "
            f"{np.percentile(ms, 90):.1f}, max {ms.max():.0f}")


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    for end_kmh, ramp_s in RAMPS:
        accel = (end_kmh - START_KMH) / 3.6 / ramp_s
        print(f"{START_KMH:g} -> {end_kmh:g} km/h in {ramp_s:g} s ({accel:.1f} m/s²):")
        print(f"  built ahead on the worker: {paced(end_kmh, ramp_s, True)}")
        print(f"  on the caller's thread:    {paced(end_kmh, ramp_s, False)}")


if __name__ == "__main__":
    main()
