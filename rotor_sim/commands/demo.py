"""``rotor-sim demo``: a faulty run through the real nodes, recorded, diagnosed and plotted.

The simulator, diagnostics and recorder nodes run as processes under
:class:`rotor_sim.supervisor.Supervisor`, exactly as ``rotor-sim up`` starts them. The demo
itself publishes ``/clock`` and the simulator follows it (``use_sim_time``, ``real_time``):

- the clock starts only once the recorder and the diagnostics node subscribe to the sensor's
  topics, so the bag and the live verdicts both begin at the first accelerometer table;
- the clock runs as fast as the slowest node keeps up (or ``--speedup`` x wall clock): it
  stays ``LEAD_TABLES`` tables ahead of what the simulator has published and ``MAX_LEAD_S``
  ahead of the last verdict (less than the subscriptions' 100-table queues), so nothing is
  dropped; it stops at the end of the last table, and the demo then stops the nodes;
- the recorder stamps with that clock (``record --use-sim-time``): the bag spans the
  simulated time and replays at its pace, however fast the run went.

Afterwards the bag is read back (:class:`rotor_sim.bag.BagReader`): the live node's last
``/diagnostics`` and the whole recording's analysis (as ``rotor-sim analyze BAG`` makes it)
are each compared with ``ground_truth/faults``, the latter deciding the exit code, and the
plots next to the bag show the recorded samples.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import time
from collections import defaultdict, deque
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.node import Node

    from rotor_sim.dsp.diagnose import Analysis
    from rotor_sim.dsp.findings import DiagnosisConfig
    from rotor_sim.dsp.io import Recording


MAX_LEAD_S = 2.0  # s of samples the clock may run ahead of the last verdict (50 tables)
LEAD_TABLES = 4.5  # tables the clock may run ahead of the simulator (half a table: rounding)
MATCH_DELAY_S = 2.0  # s between seeing every subscription and starting the clock
READY_TIMEOUT_S = 60.0  # s for the nodes to start and find each other
IDLE_S = 5.0  # s of wall time without a new verdict after which the run is taken as over
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
STALE = 3  # diagnostic_msgs/DiagnosticStatus.STALE: a verdict repeated with no new input
TAIL_LINES = 10  # last lines of its output shown for a node that stopped on its own


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rotor-sim demo``."""
    parser.add_argument("--fault", default="outer_race",
                        help="scenario name in config/scenarios/ (default outer_race: the seed's "
                             "1 mm outer race spall) or a YAML path")
    parser.add_argument("--duration", type=float, default=20.0, metavar="S",
                        help="simulated seconds recorded (default 20)")
    parser.add_argument("--out", type=Path, default=Path("bags"),
                        help="directory the bag directory is created in (default bags/)")
    parser.add_argument("--speedup", type=float, default=0.0, metavar="X",
                        help="simulated time per wall time (default 0: as fast as the nodes "
                             "keep up)")
    parser.add_argument("--campbell-steps", type=int, default=21, help=argparse.SUPPRESS)


# -- the run ------------------------------------------------------------------------------


class DemoError(RuntimeError):
    """The nodes could not be started, or one of them stopped during the run (``nodes``:
    those that stopped)."""

    def __init__(self, message: str, nodes: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.nodes = nodes


def simulator_params(scenario: str, path: Path) -> Path:
    """``config/simulator.yaml`` with the scenario and ``use_sim_time`` (the demo's clock).

    No ``duration_s``: a simulator that ends by itself may exit before its last tables reach
    the subscribers; the demo's clock stops at the end instead and the demo stops the node.
    """
    import yaml

    from rotor_sim.model.config import parse_yaml
    from rotor_sim.paths import config_dir

    document = parse_yaml((config_dir() / "simulator.yaml").read_text())
    params = document["/**"]["ros__parameters"]
    params.update(scenario=scenario, duration_s=0.0, real_time=True, use_sim_time=True)
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def diagnostics_windows() -> tuple[float, float]:
    """``window_s`` and ``hop_s`` of ``config/diagnostics.yaml``."""
    from rotor_sim.model.config import read_params
    from rotor_sim.paths import config_dir

    path = config_dir() / "diagnostics.yaml"
    return float(read_params(path, "window_s")), float(read_params(path, "hop_s"))


def expected_verdicts(duration_s: float, window_s: float, hop_s: float) -> int:
    """Windows the diagnostics node completes in ``duration_s`` of gapless samples."""
    if duration_s + 1e-9 < window_s:
        return 0
    return math.floor((duration_s - window_s) / hop_s + 1e-9) + 1


def make_pacer(context: Context, namespace: str) -> Node:
    """The demo's node: publishes ``/clock``, follows the simulator and the verdicts."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from rotor_sim.nodes import sample_table
    from rotor_sim.nodes.qos import CLOCK_QOS, DATA_QOS, LATCHED_QOS

    class Pacer(Node):
        def __init__(self) -> None:
            super().__init__("rotor_sim_demo", namespace=namespace, context=context)
            self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
            self.first_stamp_s: float | None = None
            self.last_stamp_s: float | None = None
            self.block_s: float | None = None  # table duration, from the first two stamps
            self.verdict_ends: list[float] = []
            self.engine_ready = False  # the simulator's accel/info: its engine built, settled
            self.create_subscription(DiagnosticStatus, "accel/info", self._on_info, LATCHED_QOS)
            self.create_subscription(JointState, "joint_states", self._on_joints, DATA_QOS)
            self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics,
                                     DATA_QOS)

        def _on_info(self, msg: DiagnosticStatus) -> None:
            self.engine_ready = True

        def _on_joints(self, msg: JointState) -> None:
            stamp = sample_table.stamp_to_seconds(msg.header.stamp)
            if self.first_stamp_s is None:
                self.first_stamp_s = stamp
            elif self.block_s is None:
                self.block_s = stamp - self.first_stamp_s
            self.last_stamp_s = stamp

        def _on_diagnostics(self, msg: DiagnosticArray) -> None:
            for status in msg.status:  # a STALE status repeats an old verdict
                if status.name == "bearing_outer_race" and status.level != DiagnosticStatus.STALE:
                    values = {kv.key: kv.value for kv in status.values}
                    self.verdict_ends.append(float(values["window_end_s"]))

        def publish_clock(self, seconds: float) -> None:
            self.clock_pub.publish(Clock(clock=sample_table.seconds_to_stamp(seconds)))

        def subscribed(self, topic: str) -> int:
            return self.count_subscribers(self.resolve_topic_name(topic))

    return Pacer()


def record_run(
    args: argparse.Namespace, bag: Path, log: Callable[[str, str], None]
) -> tuple[dict, float]:
    """Run the nodes and the clock until the simulator has finished and every window is
    judged; returns the processes' exit codes and the wall time of the run, s."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from tqdm import tqdm

    from rotor_sim.commands.up import record_regex, sensor_namespace
    from rotor_sim.supervisor import Child, Supervisor

    namespace = sensor_namespace()
    window_s, hop_s = diagnostics_windows()
    wanted = expected_verdicts(args.duration, window_s, hop_s)
    workdir = Path(tempfile.mkdtemp(prefix="rotor_sim_demo_"))  # the simulator's params
    params = simulator_params(args.fault, workdir / "simulator.yaml")
    children = [
        Child("diagnostics", ["diagnostics"]),
        Child("recorder", ["record", "-o", str(bag), "-e", record_regex(namespace),
                           "--use-sim-time"],
              ready=r"^Recording to "),
        Child("simulator", ["simulator", "--params-file", str(params)]),
    ]
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    pacer = make_pacer(context, namespace)
    executor.add_node(pacer)
    guess_s = 1024 / 25600.0  # table duration until two stamps give it (DESIGN.md §3)
    clock_s = 1.0  # /clock starts here (0 would be "no time yet" for the simulator's timer)
    codes: dict[str, int] = {}
    try:
        with Supervisor(children, on_line=log) as supervisor:
            # The run starts when every consumer listens: diagnostics and recorder on the
            # tables, the recorder on the verdicts (the demo listens too), the simulator on
            # /clock (rclpy's TimeSource with use_sim_time), and once the simulator has
            # built and settled its engine (its accel/info): it subscribes to /clock before
            # that, and a fresh clone's first run compiles the engine for 10-16 s, which the
            # clock ran through in real time (a review's 10 s demo bag began 16.5 s before
            # its first table).
            def ready() -> bool:
                return (pacer.engine_ready and pacer.subscribed("accel") >= 2
                        and pacer.subscribed("joint_states") >= 3
                        and pacer.subscribed("/diagnostics") >= 2
                        and pacer.subscribed("envelope_spectrum") >= 1
                        and pacer.subscribed("/clock") >= 1)

            deadline = time.monotonic() + READY_TIMEOUT_S
            while not supervisor.stopping.is_set() and not ready():
                if supervisor.failures():
                    break  # reported below
                if time.monotonic() > deadline:
                    raise DemoError(f"the nodes did not connect, or the simulator did not "
                                    f"build its engine, within {READY_TIMEOUT_S:g} s")
                executor.spin_once(timeout_sec=0.05)
            # The demo sees the subscriptions; the simulator's publisher must match them too
            # before the first table goes out (a fresh CI run lost 9 tables with 0.3 s).
            time.sleep(MATCH_DELAY_S)
            start_wall = time.monotonic()
            # shutil falls back to 80 columns where the terminal reports 0 (tqdm would draw nothing)
            progress = tqdm(total=args.duration, unit="s", desc="simulated", leave=True,
                            ncols=min(shutil.get_terminal_size().columns, 100),
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:g} s "
                                       "[{elapsed}<{remaining}{postfix}]")
            last_wall = start_wall
            last_verdict_wall = start_wall
            seen = 0
            while not supervisor.stopping.is_set() and not supervisor.failures():
                executor.spin_once(timeout_sec=0.002)
                now = time.monotonic()
                if len(pacer.verdict_ends) != seen:
                    seen, last_verdict_wall = len(pacer.verdict_ends), now
                if seen >= wanted:
                    break
                if now - last_verdict_wall > IDLE_S + 60.0 * (seen == 0):
                    log("demo", f"no new verdict for {now - last_verdict_wall:.0f} s: stopping")
                    break
                first, last = pacer.first_stamp_s, pacer.last_stamp_s
                block_s = pacer.block_s or guess_s
                # The simulator publishes a table once the clock passes its end: let it
                # run a few tables ahead, and at most MAX_LEAD_S ahead of the verdicts.
                # Until the first table, real time: the simulator's stamps start where its
                # first tick finds the clock.
                limit = clock_s + (now - last_wall) if last is None else \
                    last + LEAD_TABLES * block_s
                judged = pacer.verdict_ends[-1] if pacer.verdict_ends else (
                    (first if first is not None else clock_s) + window_s)
                limit = min(limit, judged + MAX_LEAD_S)
                if first is not None:  # the last table's end, not the next one's
                    limit = min(limit, first + args.duration + block_s / 2)
                if args.speedup > 0:
                    limit = min(limit, clock_s + args.speedup * (now - last_wall))
                last_wall = now
                if limit > clock_s:
                    clock_s = limit
                    pacer.publish_clock(clock_s)
                done_s = 0.0 if first is None else min(last + block_s - first, args.duration)
                if done_s > progress.n:
                    progress.set_postfix_str(f"{seen}/{wanted} verdicts", refresh=False)
                    progress.update(done_s - progress.n)
            # the verdicts after the last table (a review saw the bar end at "5/9 verdicts")
            progress.set_postfix_str(f"{seen}/{wanted} verdicts")
            progress.close()
            elapsed = time.monotonic() - start_wall
            executor.spin_once(timeout_sec=0.5)  # the recorder's last messages in flight
            failed = supervisor.failures()
            codes = supervisor.stop()
    finally:
        executor.shutdown()
        pacer.destroy_node()
        context.try_shutdown()
        shutil.rmtree(workdir, ignore_errors=True)
    if failed:
        raise DemoError("node(s) stopped on their own: "
                        + ", ".join(f"{n} (exit code {c})" for n, c in failed.items()),
                        tuple(failed))
    return codes, elapsed


# -- reading the bag back -----------------------------------------------------------------


def read_verdicts(bag: Path) -> tuple[list, dict]:
    """The component verdict arrays on ``/diagnostics`` and the last ground truth, from the
    bag: ``([{component: (level, message, values)}, ...], {component: (level, values)})``."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    from rotor_sim.bag import BagReader
    from rotor_sim.model.kinematics import COMPONENTS

    verdicts, truth = [], {}
    with BagReader(bag) as reader:
        truth_topics = [t for t in reader.topics if t.endswith("/ground_truth/faults")]
        for record in reader.messages(["/diagnostics", *truth_topics]):
            msg = deserialize_message(record.data, DiagnosticArray)
            statuses = {s.name: (s.level[0] if isinstance(s.level, bytes) else int(s.level),
                                 s.message, {kv.key: kv.value for kv in s.values})
                        for s in msg.status}
            if record.topic == "/diagnostics":
                if set(COMPONENTS) <= set(statuses) and statuses[COMPONENTS[0]][0] != STALE:
                    verdicts.append({c: statuses[c] for c in COMPONENTS})
            else:
                truth = {c: (statuses[c][0], statuses[c][2]) for c in COMPONENTS
                         if c in statuses}
    return verdicts, truth


def injected_components(truth: dict) -> list[str]:
    """The components the ground truth marks as faulty (level ERROR)."""
    return [c for c, (level, _) in truth.items() if level >= 2]


def match_line(found: list[str], truth: dict) -> tuple[str, bool]:
    """``found: ...; injected: ... -> MATCHES ...``, and whether the two sets agree."""
    injected = injected_components(truth)
    agree = set(found) == set(injected)
    return (f"found: {', '.join(found) or 'nothing'}; injected: {', '.join(injected) or 'nothing'}"
            " -> " + ("MATCHES the ground truth" if agree else "does NOT match the ground truth"),
            agree)


def verdict_report(verdicts: list, truth: dict) -> tuple[str, bool]:
    """The live node's last verdict per component beside the ground truth; and whether they
    agree."""
    if not verdicts:
        return "no verdict on /diagnostics in the bag", False
    last = verdicts[-1]
    end = next(iter(last.values()))[2].get("window_end_s", "?")
    lines = [f"live diagnostics verdict (window ending at {end} s), against ground_truth/faults:",
             f"  {'component':<26}{'level':<7}{'injected':<10}message"]
    injected = injected_components(truth)
    for component, (level, message, values) in last.items():
        mark = "" if (component in injected) == (level in (1, 2)) \
            else "   <-- differs from the ground truth"
        if values.get("judged") == "False":
            mark = "   <-- neither healthy nor faulty"
        lines.append(f"  {component:<26}{LEVELS.get(level, level):<7}"
                     f"{'yes' if component in injected else 'no':<10}{message}{mark}")
    line, agree = match_line([c for c, (level, _, _) in last.items() if level in (1, 2)], truth)
    lines.append(line)
    return "\n".join(lines), agree


# -- plots --------------------------------------------------------------------------------


def plot_time_signal(recording: Recording, out: Path, truth: dict) -> None:
    """The recorded acceleration: the whole run and a zoom of three fault periods."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    x = recording.signal
    t = recording.metadata["t0_s"] + np.arange(x.shape[0]) / recording.fs
    channels = [c for c in recording.metadata["channels"].split(",") if c != "tacho"]
    injected = [v for level, v in truth.values() if level >= 2]
    period_s = 1.0 / float(injected[0]["characteristic_hz"]) if injected else 0.1
    zoom = t < t[0] + 3 * period_s
    fig, (whole, part) = plt.subplots(2, 1, figsize=(10, 6.5), constrained_layout=True)
    for i, name in enumerate(channels):
        whole.plot(t, x[:, i], lw=0.3, label=name)
        part.plot(t[zoom], x[zoom, i], lw=0.7, label=name)
    whole.set(xlabel="time, s", ylabel="acceleration, m/s²",
              title=f"recorded {recording.metadata['topic']} ({recording.fs:g} Hz)")
    part.set(xlabel="time, s", ylabel="acceleration, m/s²",
             title=f"first {3 * period_s * 1e3:.0f} ms (three periods of the injected fault)"
             if injected else "first 100 ms")
    whole.legend(fontsize=8, loc="upper right")
    fig.savefig(out, dpi=110)
    plt.close(fig)


def write_plots(bag: Path, recording: Recording, analysis: Analysis, config: DiagnosisConfig,
                truth: dict, campbell_steps: int) -> list[Path]:
    """Time signal, spectrum + envelope spectrum of the recording's analysis, Campbell
    diagram, beside the bag."""
    import numpy as np

    from rotor_sim.commands.analyze import plot as plot_spectra
    from rotor_sim.commands.campbell import plot_campbell
    from rotor_sim.model.assembly import assemble
    from rotor_sim.model.config import load_transmission
    from rotor_sim.model.modal import campbell, critical_speeds
    from rotor_sim.paths import default_config

    stem = bag.parent / bag.name
    paths = [Path(f"{stem}_time.png"), Path(f"{stem}_spectra.png"),
             Path(f"{stem}_campbell.png")]
    plot_time_signal(recording, paths[0], truth)
    plot_spectra(analysis, config, str(paths[1]), recording.unit)
    model = assemble(load_transmission(default_config()))
    speeds = np.linspace(0.0, 6000 * 2 * math.pi / 60, campbell_steps)
    diagram = campbell(model, speeds, n_modes=16)
    pinion_rpm = analysis.shaft_hz * 60 / abs(model.speed_ratio[model.transmission.gear_meshes[
        next(iter(model.transmission.gear_meshes))].gear.shaft])
    plot_campbell(model, diagram, critical_speeds(model, diagram), paths[2], pinion_rpm)
    return paths


# -- the command --------------------------------------------------------------------------


def run(args: argparse.Namespace) -> int:
    """Record, judge and plot; 0 when the whole recording's verdict matches the ground truth
    and the live node gave verdicts, 1 otherwise."""
    # Before numpy loads: with other processes busy on these 2 cores, multithreaded OpenBLAS
    # makes the Campbell diagram's eigenproblems 20-50x slower (measured: 5 speeds 33 s
    # instead of 1.8 s); the node processes inherit it and need no BLAS threads either.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from rotor_sim.bag.errors import BagError
    from rotor_sim.dsp.errors import SignalError

    if not (math.isfinite(args.duration) and 1.5 <= args.duration <= 600):
        print(f"rotor-sim demo: --duration {args.duration:g}: allowed 1.5 to 600 s",
              file=sys.stderr)
        return 2
    if not (math.isfinite(args.speedup) and args.speedup >= 0):
        print(f"rotor-sim demo: --speedup: allowed 0 (as fast as possible) or more, "
              f"got {args.speedup:g}", file=sys.stderr)
        return 2
    from rotor_sim.commands.common import check_scenario

    try:
        check_scenario(args.fault)
    except Exception as error:  # ConfigError, SimulationError: one line, not a traceback
        print(f"rotor-sim demo: --fault {args.fault}: {error}", file=sys.stderr)
        return 2
    name = Path(args.fault).stem
    bag = args.out / f"demo_{name}_{datetime.now().strftime('%Y_%m_%d-%H_%M_%S')}"
    log_path = Path(f"{bag}.log")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        log_file = log_path.open("w")
    except OSError as error:  # a file there, a folder that cannot be made or written
        reason = "a file, not a directory" if args.out.exists() and not args.out.is_dir() \
            else error.strerror
        print(f"rotor-sim demo: --out {args.out}: cannot write the bag there ({reason})",
              file=sys.stderr)
        return 2
    print(f"rotor-sim demo: {name}, {args.duration:g} s simulated; simulator, diagnostics and "
          f"recorder as processes (their output: {log_path})", flush=True)
    tails: defaultdict[str, deque[str]] = defaultdict(lambda: deque(maxlen=TAIL_LINES))
    with log_file:
        def log(child: str, line: str) -> None:
            log_file.write(f"[{child}] {line}\n")
            tails[child].append(line)
            if "[ERROR]" in line or "Traceback" in line or child in ("demo", "supervisor"):
                print(f"\n[{child}] {line}", file=sys.stderr, flush=True)

        try:
            _codes, elapsed = record_run(args, bag, log)
        except DemoError as error:
            print(f"rotor-sim demo: {error} (see {log_path})", file=sys.stderr)
            for node in error.nodes:
                print(f"last lines of {node}:", *(f"  {line}" for line in tails[node]),
                      sep="\n", file=sys.stderr)
            return 1
    from rotor_sim.bag.recording import load_bag
    from rotor_sim.commands.analyze import analyse_recording
    from rotor_sim.dsp.findings import verdict

    try:
        verdicts, truth = read_verdicts(bag)
        report, _live_agrees = verdict_report(verdicts, truth)
        print(f"recorded {args.duration:g} s of simulated time in {elapsed:.1f} s "
              f"({args.duration / max(elapsed, 1e-9):.1f}x real time)")
        print(report)
        recording = load_bag(bag)
        for warning in recording.warnings:
            print(f"rotor-sim demo: warning: {warning}", file=sys.stderr)
        analysis, config = analyse_recording(recording)
        line, agree = match_line(verdict(analysis.findings), truth)
        print(f"whole recording, {recording.signal.shape[0] / recording.fs:.1f} s "
              f"(rotor-sim analyze {bag}): {line}")
        print(f"bag: {bag}")
        paths = write_plots(bag, recording, analysis, config, truth, args.campbell_steps)
    except (BagError, SignalError) as error:
        print(f"rotor-sim demo: {bag}: {error}", file=sys.stderr)
        return 1
    print("plots: " + ", ".join(str(p) for p in paths))
    return 0 if agree and verdicts else 1  # a live node that gave no verdict failed too
