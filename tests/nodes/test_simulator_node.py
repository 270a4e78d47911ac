"""The simulator node, running for real: gapless sample tables at the sample rate, latched info
and ground truth, joint states and pulses, its health report, and validated parameter changes.

Each node spins in its own thread (one executor each), as separate processes would; the
module's run is 2x faster than real time with ``/clock`` (the engine alone makes 4-25x real
time by machine, 4.2x on the 2026-12-17 one, and the probes share its process and its GIL).
Expected numbers: the seed's
operating point (61.7 km/h on 920 mm wheels: axle 5.93 Hz, z1/z2 = 14/63; DESIGN.md §6)
and the batch size (1024 samples at 25.6 kHz = 40 ms).
"""

import dataclasses
import math
import os
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from typing import ClassVar

import numpy as np
import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2, TimeReference

from rotor_sim.model.config import ConfigError
from rotor_sim.model.kinematics import COMPONENTS
from rotor_sim.nodes import sample_table
from rotor_sim.nodes.qos import DATA_QOS, LATCHED_QOS
from rotor_sim.nodes.simulator import SimulatorNode, with_speed
from rotor_sim.paths import config_dir

DOMAIN_ID = 121
REAL_TIME_DOMAIN_ID = 124
COMMAND_DOMAIN_ID = 126
FLUSH_DOMAIN_ID = 129
WAIT_DOMAIN_ID = 131
DROP_DOMAIN_ID = 132
SIM_TIME_DOMAIN_ID = 128
SIM_TIME_SWITCH_DOMAIN_ID = 56
REFUSAL_DOMAIN_ID = 57
NS = "axle_box_left"
FS = 25600.0
N = 1024


class Graph:
    """Nodes on one context and domain, each spun by its own executor thread."""

    def __init__(self, domain_id: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self._spinning = []

    def add(self, node: Node) -> Node:
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(node)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        self._spinning.append((node, executor, thread))
        return node

    def close(self) -> None:
        for _, executor, _ in self._spinning:
            executor.shutdown()
        for node, _, thread in self._spinning:
            thread.join(timeout=5)  # no callback may run on a destroyed node
            node.destroy_node()
        self.context.try_shutdown()


@contextmanager
def graph(domain_id: int):
    g = Graph(domain_id)
    try:
        yield g
    finally:
        g.close()


class Probe(Node):
    """Subscribes to the simulator's topics and keeps what arrives (with wall arrival time)."""

    TOPICS: ClassVar[dict] = {
        "accel": (PointCloud2, DATA_QOS),
        "accel/info": (DiagnosticStatus, LATCHED_QOS),
        "joint_states": (JointState, DATA_QOS),
        "once_per_rev": (TimeReference, DATA_QOS),
        "ground_truth/faults": (DiagnosticArray, LATCHED_QOS),
        "/diagnostics": (DiagnosticArray, DATA_QOS),
        "/clock": (Clock, DATA_QOS),
    }

    def __init__(self, context: Context, name: str = "probe", topics=None) -> None:
        super().__init__(name, namespace=NS, context=context)
        self.received = {t: [] for t in (topics or self.TOPICS)}
        for topic in self.received:
            msg_type, qos = self.TOPICS[topic]
            self.create_subscription(msg_type, topic, self._keep(topic), qos)

    def _keep(self, topic: str):
        box = self.received[topic]
        return lambda msg: box.append((time.monotonic(), msg))

    def messages(self, topic: str) -> list:
        return [m for _, m in list(self.received[topic])]


def wait_for(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.02)


def set_parameter(node: Node, target: str, name: str, value):
    """Set one parameter through the target's real parameter service; returns the result."""
    client = AsyncParameterClient(node, target)
    assert client.wait_for_services(timeout_sec=10.0), f"no parameter services on {target}"
    future = client.set_parameters([Parameter(name, value=value)])
    wait_for(future.done, 10.0, f"set {name}")
    return future.result().results[0]


def statuses(array: DiagnosticArray) -> dict[str, DiagnosticStatus]:
    return {s.name: s for s in array.status}


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def simulator(context: Context, node_name: str = "rotor_sim_simulator",
              **parameters) -> SimulatorNode:
    defaults = {"real_time": False, "max_speedup": 2.0, "settle_s": 0.5}
    overrides = [Parameter(k, value=v) for k, v in {**defaults, **parameters}.items()]
    return SimulatorNode(node_name, namespace=NS, context=context, parameter_overrides=overrides)


def test_dropped_blocks_count_a_gap_in_the_published_sample_times():
    # The counter is measured, not set: a block the engine ran but the node never published
    # (here stepped behind the node's back) shows as one dropped block.
    with graph(DROP_DOMAIN_ID) as g:
        node = simulator(g.context, settle_s=0.0)
        node._publish_block()
        node.sim.step(node.samples_per_msg)
        node._publish_block()
        assert (node.blocks, node.dropped_blocks) == (2, 1)
        node.destroy_node()


def test_a_float_read_at_start_takes_an_integer_and_a_wrong_type_is_refused_naming_the_key():
    # `-p settle_s:=2` got rclpy's "Trying to set parameter 'settle_s' to '2' of type
    # 'INTEGER', expecting type 'DOUBLE'", as the diagnostics node's floats had.
    with graph(DROP_DOMAIN_ID) as g:
        node = simulator(g.context, settle_s=0, max_speedup=3, max_lag_s=1)
        assert node.speedup == 3.0 and isinstance(node.speedup, float)
        assert node.max_lag_s == 1.0 and isinstance(node.max_lag_s, float)
        # and stored as the float the node uses (`ros2 param get` had said "Integer value")
        assert [node.get_parameter(k).type_ for k in ("settle_s", "max_speedup")] == [
            Parameter.Type.DOUBLE] * 2
        node.destroy_node()
        with pytest.raises(ConfigError, match=r"^settle_s = 'long': expected a number"):
            simulator(g.context, settle_s="long")


def test_waits_for_its_subscribers_and_starts_anyway_after_the_timeout(capfd):
    # wait_for_subscribers = 1: nothing is published until the probe subscribes, then the
    # first table is the first block; asking for 3 that never come starts after the timeout.
    with graph(WAIT_DOMAIN_ID) as g:
        watcher = g.add(Probe(g.context, "watcher", ["/diagnostics"]))
        node = g.add(simulator(g.context, wait_for_subscribers=1, settle_s=0.0,
                               status_period_s=0.2))
        wait_for(lambda: watcher.messages("/diagnostics"), 10.0, "a health report")
        time.sleep(0.5)
        assert node.blocks == 0
        health = watcher.messages("/diagnostics")[-1].status[0]
        assert health.message == "waiting for 1 subscribers per data topic"
        probe = g.add(Probe(g.context, topics=["accel", "joint_states", "once_per_rev"]))
        wait_for(lambda: len(probe.messages("accel")) >= 3, 20.0, "tables after subscribing")
        first = sample_table.stamp_to_seconds(probe.messages("accel")[0].header.stamp)
        assert first == pytest.approx(0.0, abs=1e-9)  # sim-time stamps count from 0
        late = g.add(simulator(g.context, node_name="late", wait_for_subscribers=3,
                               wait_timeout_s=0.5))
        wait_for(lambda: late.blocks > 0, 20.0, "the start after the timeout")
    assert "starting without 3 subscribers after 0.5 s" in capfd.readouterr().err


def test_real_time_pacing_follows_the_wall_clock():
    with graph(REAL_TIME_DOMAIN_ID) as g:
        probe = g.add(Probe(g.context, topics=["accel", "/diagnostics"]))
        node = g.add(simulator(g.context, real_time=True, settle_s=0.0))
        wait_for(lambda: len(probe.messages("accel")) >= 60, 15.0, "60 accel tables")
    received = list(probe.received["accel"])
    wall = received[-1][0] - received[10][0]
    assert (len(received) - 11) * N / FS / wall == pytest.approx(1.0, rel=0.1)
    t0 = [sample_table.stamp_to_seconds(m.header.stamp) for _, m in received]
    assert abs(t0[0] - time.time()) < 60  # stamps are ROS (wall) time, not from 0
    assert node.dropped_blocks == 0


def test_real_time_with_use_sim_time_follows_an_external_clock():
    """A /clock running at 2x the wall clock (as a bag player's would) paces the node."""
    rate = 2.0
    with graph(SIM_TIME_DOMAIN_ID) as g:
        source = g.add(Node("clock_source", context=g.context))
        clock = source.create_publisher(Clock, "/clock", 10)
        start = time.monotonic()
        source.create_timer(0.01, lambda: clock.publish(Clock(
            clock=sample_table.seconds_to_stamp(100.0 + rate * (time.monotonic() - start)))))
        probe = g.add(Probe(g.context, topics=["accel"]))
        time.sleep(0.5)  # the node's time source needs a /clock message first
        g.add(simulator(g.context, real_time=True, settle_s=0.0, use_sim_time=True))
        wait_for(lambda: len(probe.messages("accel")) >= 80, 20.0, "80 accel tables")
    received = list(probe.received["accel"])
    wall = received[-1][0] - received[10][0]
    assert (len(received) - 11) * N / FS / wall == pytest.approx(rate, rel=0.15)
    t0 = sample_table.stamp_to_seconds(received[0][1].header.stamp)
    assert 100.0 < t0 < 200.0  # stamped on the sim clock


def test_use_sim_time_is_refused_while_running_and_the_run_goes_on():
    # A review: use_sim_time = true was accepted at runtime; with no /clock the real-time
    # node froze while its health still said "running".
    with graph(SIM_TIME_SWITCH_DOMAIN_ID) as g:
        probe = g.add(Probe(g.context, topics=["accel"]))
        node = g.add(simulator(g.context, real_time=True, settle_s=0.0))
        wait_for(lambda: len(probe.messages("accel")) >= 5, 15.0, "5 accel tables")
        result = set_parameter(probe, node.get_fully_qualified_name(), "use_sim_time", True)
        assert not result.successful and result.reason.startswith(
            "use_sim_time: set at start only (restart the node with -p use_sim_time:=true")
        assert node.get_parameter("use_sim_time").value is False
        count = len(probe.messages("accel"))
        wait_for(lambda: len(probe.messages("accel")) > count + 10, 10.0, "tables after it")


def run_command(*argv: str, domain_id: int = COMMAND_DOMAIN_ID) -> subprocess.CompletedProcess:
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    return subprocess.run([sys.executable, "-m", "rotor_sim.cli", *argv], env=env,
                          capture_output=True, text=True, timeout=60)


def test_a_run_that_ends_by_itself_delivers_its_last_tables():
    # The command exits after --duration; before it does, every reliable subscriber has
    # acknowledged what was published, so a recorder or pipeline sees the run to its end.
    with graph(FLUSH_DOMAIN_ID) as g:
        probe = g.add(Probe(g.context, topics=["accel"]))
        done = run_command("simulator", "--fast", "8", "--duration", "40.0", "--scenario",
                           "healthy", domain_id=FLUSH_DOMAIN_ID)
        assert done.returncode == 0, done.stderr
        assert "1000 blocks" in done.stdout
        time.sleep(0.5)  # what was acknowledged has been delivered; give the callbacks time
        starts = np.array([sample_table.stamp_to_seconds(m.header.stamp)
                           for m in probe.messages("accel")])
    settle = yaml.safe_load((config_dir() / "simulator.yaml").read_text())["/**"][
        "ros__parameters"]["settle_s"]
    # discovery (up to the 3 s announcement period) may cost the first tables of the 5 s
    # run; from the first one on, all arrive
    assert len(starts) >= 50, (done.stdout, done.stderr)
    assert np.allclose(np.diff(starts), N / FS, rtol=0, atol=1e-6)
    first_t0 = round(settle * FS) / FS  # the settling transient is not published
    assert starts[-1] == pytest.approx(first_t0 + 999 * N / FS, abs=1e-6)


def test_command_runs_the_params_file_and_stops_after_the_duration():
    done = run_command("simulator", "--fast", "0", "--duration", "0.4", "--scenario", "outer_race")
    assert done.returncode == 0, done.stderr
    assert "10 blocks, 0 late, dropped 0" in done.stdout  # 0.4 s = 10 x 1024 samples
    assert "outer_race: 25600 Hz, 1024 samples/msg, unlimited with /clock" in done.stderr


def test_command_refuses_a_report_period_a_lag_and_a_speed_that_cannot_work(tmp_path):
    # A period of 0 flooded /diagnostics at 1.7 kHz; a negative lag made a permanent ERROR;
    # a NaN speed was silently replaced by the scenario's.
    for body, expected in (("status_period_s: 0.0", "status_period_s = 0.0 s must lie in "
                                                   "[0.01, 3600] s"),
                           ("max_lag_s: 0.0", "max_lag_s = 0.0 s must lie in (0, 3600] s")):
        params = tmp_path / "params.yaml"
        params.write_text(f"/**:\n  ros__parameters:\n    {body}\n")
        done = run_command("simulator", "--params-file", str(params), "--duration", "0.1")
        assert done.returncode == 2 and done.stderr.strip() == f"rotor-sim: error: {expected}"
    done = run_command("simulator", "--speed-kmh", "nan", "--duration", "0.1")
    assert done.returncode == 2 and done.stderr.strip() == (
        "rotor-sim: error: speed_kmh = nan: expected a finite number in km/h (-1 = the "
        "scenario's)")


def test_a_params_file_without_namespace_keeps_the_shipped_one(tmp_path):
    # It put every topic at the root (/accel), out of the diagnostics node's reach.
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    speed_kmh: 120.0\n")
    done = run_command("simulator", "--params-file", str(params), "--fast", "0", "--duration",
                       "0.2")
    assert done.returncode == 0, done.stderr
    assert f"[{NS}.rotor_sim_simulator]" in done.stderr


def test_command_reports_a_bad_scenario_in_one_line():
    done = run_command("simulator", "--scenario", "no_such_scenario", "--duration", "0.1")
    assert done.returncode == 2
    assert done.stderr.startswith("rotor-sim: error: ") and "no_such_scenario" in done.stderr
    done = run_command("simulator", "--duration", "-1")
    assert done.returncode == 2
    assert done.stderr.strip().endswith(
        "duration_s = -1.0 s: allowed 0 (run until stopped) or more")


def test_command_says_namespace_is_an_option_not_a_ros_parameter():
    # A review: "-p namespace:=foo" was refused as an unknown parameter while the list of
    # known ones began with namespace.
    done = run_command("simulator", "--duration", "0.1", "--ros-args", "-p", "namespace:=foo",
                       domain_id=REFUSAL_DOMAIN_ID)
    assert done.returncode == 2 and done.stderr.strip().splitlines()[-1] == (  # after its log
        "rotor-sim: error: --ros-args -p namespace: read by the command, not a node "
        "parameter: give --namespace NAME (or 'namespace' in the params file)")
    done = run_command("simulator", "--duration", "0.1", "--ros-args", "-p", "speeed:=1.0",
                       domain_id=REFUSAL_DOMAIN_ID)
    assert done.returncode == 2 and "unknown parameter 'speeed' (known: config, " in done.stderr


def test_command_refuses_a_seed_out_of_range_from_an_option_or_a_file(tmp_path):
    # A review: "seed: -7" ran on the scenario's seed and 99999999999 was taken, while
    # "simulate --seed -5" is refused; -1 alone means the scenario's.
    params = tmp_path / "params.yaml"
    for option, body in ((["--seed", "-3"], ""), ([], "seed: -7"), ([], "seed: 99999999999")):
        params.write_text(f"/**:\n  ros__parameters:\n    {body or 'settle_s: 0.0'}\n")
        done = run_command("simulator", "--params-file", str(params), "--duration", "0.1",
                           *option, domain_id=REFUSAL_DOMAIN_ID)
        value = option[1] if option else body.split()[1]
        assert done.returncode == 2 and done.stderr.strip() == (
            f"rotor-sim: error: seed = {value}: allowed 0 to 2147483647, or -1 for the "
            "scenario's")
    with graph(REFUSAL_DOMAIN_ID) as g:
        node = simulator(g.context, seed=-1, settle_s=0.0)
        assert node.sim.scenario.seed == node.file_scenario.seed  # the scenario's
        node.destroy_node()


def test_a_speed_set_on_a_scenario_in_rpm_replaces_its_rpm():
    # A scenario may give the motor speed in rpm; a speed or profile set while running is
    # in km/h and replaces it (a review: speed_kmh beside the file's speed_rpm was refused
    # as giving both).
    from rotor_sim.model.config import load_transmission
    from rotor_sim.model.scenario import load_scenario
    from rotor_sim.paths import default_config, scenario_file

    transmission = load_transmission(default_config())
    healthy = load_scenario(scenario_file("healthy"), transmission)
    in_rpm = dataclasses.replace(healthy, operation=dataclasses.replace(
        healthy.operation, speed_rpm=1600.0))
    constant = with_speed(in_rpm, 100.0, None, 0.0)
    assert (constant.operation.speed_kmh, constant.operation.speed_rpm) == (100.0, 0.0)
    ramp = with_speed(in_rpm, 100.0, [0.0, 50.0, 10.0, 150.0], 2.0)
    assert ramp.operation.profile_speeds_kmh[:2] == [50.0, 150.0]
    assert ramp.operation.speed_rpm == 0.0


class TestOneRun:
    """One simulator run at 2x real time, judged by several tests and stopped after them:
    left running for the rest of the module (a module fixture), it took the other tests'
    share of these 2 cores (an external clock at 2x was followed at 1.2-1.4x)."""

    @pytest.fixture(scope="class")
    def run(self):
        """The simulator at 2x real time and a probe; about 4 s of wall time recorded."""
        with graph(DOMAIN_ID) as g:
            probe = g.add(Probe(g.context))
            node = g.add(simulator(g.context))
            wait_for(lambda: len(probe.messages("accel")) >= 200, 30.0, "200 accel tables")
            yield g, node, probe

    def test_tables_are_gapless_and_stamped_at_the_first_sample(self, run):
        _, _, probe = run
        tables = probe.messages("accel")
        t0 = np.array([sample_table.stamp_to_seconds(m.header.stamp) for m in tables])
        assert t0[0] == pytest.approx(0.5)  # settle_s simulated before the first table
        assert np.allclose(np.diff(t0), N / FS, atol=1e-9, rtol=0)
        for msg in tables[:5]:
            samples = sample_table.unpack(msg)
            assert samples.shape == (N, 4)
            assert msg.header.frame_id == "axle_box_left_accel"
        # the housing vibrates (m/s²) and the tachometer gives 0/5 V pulses
        assert 0.05 < np.std(samples[:, 2]) < 100
        all_tacho = np.concatenate([sample_table.unpack(m)[:, 3] for m in tables[:50]])
        assert all_tacho.max() == pytest.approx(5.0, abs=0.5)
        assert all_tacho.min() == pytest.approx(0)

    def test_pace_follows_max_speedup_and_clock_leads_the_stamps(self, run):
        _, _, probe = run
        received = list(probe.received["accel"])
        wall = received[-1][0] - received[20][0]
        simulated = (len(received) - 21) * N / FS
        assert simulated / wall == pytest.approx(2.0, rel=0.25)
        starts = [sample_table.stamp_to_seconds(m.header.stamp) for m in probe.messages("accel")]
        clock = [sample_table.stamp_to_seconds(m.clock) for m in probe.messages("/clock")]
        assert np.all(np.diff(clock) > 0)
        # A table is out once its last sample is: each table's end time is a /clock value
        # (published just before the table, on its own topic; the newest may still be on its way).
        ticks = {round(c * FS) for c in clock}
        assert all(round(t0 * FS) + N in ticks for t0 in starts[:-3])

    def test_info_and_ground_truth_are_latched_for_a_late_subscriber(self, run):
        g, _, _ = run
        late = g.add(Probe(g.context, "late_probe", ["accel/info", "ground_truth/faults"]))
        wait_for(lambda: late.messages("accel/info") and late.messages("ground_truth/faults"),
                 10.0, "latched messages")
        info = values(late.messages("accel/info")[0])
        assert info["sample_rate_hz"] == "25600"
        assert info["channels"] == "ax,ay,az,tacho"
        assert info["units"] == "m/s^2,m/s^2,m/s^2,V"
        assert info["samples_per_msg"] == "1024"
        assert info["sensor_housing"] == "axle_box_left"
        assert (info["bearing.rollers"], info["gear.pinion_teeth"], info["gear.gear_teeth"]) == (
            "17", "14", "63")
        truth = statuses(late.messages("ground_truth/faults")[-1])
        assert list(truth) == list(COMPONENTS)
        assert all(s.level == DiagnosticStatus.OK for s in truth.values())

    def test_joint_states_and_pulses_follow_the_axle_speed(self, run):
        _, _, probe = run
        axle_hz = 61.7 / 3.6 / 0.46 / (2 * math.pi)  # 61.7 km/h on a 920 mm wheel
        joints = probe.messages("joint_states")
        assert len(joints) >= 100
        msg = joints[-1]
        assert list(msg.name) == ["pinion", "axle"]
        assert msg.velocity[1] == pytest.approx(2 * math.pi * axle_hz, rel=0.01)
        assert msg.velocity[0] == pytest.approx(msg.velocity[1] * 63 / 14, rel=1e-9)
        assert len(msg.effort) == 2 and msg.effort[0] > 0
        pulses = [sample_table.stamp_to_seconds(m.time_ref) for m in probe.messages("once_per_rev")]
        assert len(pulses) >= 10
        assert np.median(np.diff(pulses)) == pytest.approx(1 / axle_hz, rel=0.01)

    def test_health_report_shows_no_dropped_blocks(self, run):
        _, node, probe = run
        wait_for(lambda: any(node.get_fully_qualified_name() in statuses(m)
                             for m in probe.messages("/diagnostics")), 5.0, "a health report")
        arrays = [m for m in probe.messages("/diagnostics")
                  if node.get_fully_qualified_name() in statuses(m)]
        report = statuses(arrays[-1])[node.get_fully_qualified_name()]
        # stamped on the /clock it publishes, as its tables are, not on the wall clock (a review)
        tables = probe.messages("accel")
        assert abs(sample_table.stamp_to_seconds(arrays[-1].header.stamp)
                   - sample_table.stamp_to_seconds(tables[-1].header.stamp)) < 2.0
        v = values(report)
        assert v["dropped_blocks"] == "0"
        assert float(v["real_time_factor"]) == pytest.approx(2.0, rel=0.3)
        assert float(v["engine_real_time_factor"]) > 2.0  # the engine keeps ahead of the pace

    def test_bad_parameter_changes_are_refused_with_the_reason_and_the_run_goes_on(self, run):
        _, node, probe = run
        target = node.get_fully_qualified_name()
        # named as set (a review: 'faults.wheel_polygon.amplitudes[0]', a key nobody set)
        result = set_parameter(probe, target, "faults.wheel_polygon.amplitude", 0.01)
        assert not result.successful and result.reason.startswith(
            "faults.wheel_polygon.amplitude = 0.01 m must lie in [0, 0.005] m")
        # the whole range, above it and below it alike (a review: "expected 0 or more" for -5)
        for speed in (900.0, -5.0):  # -5 was once applied as the scenario's
            result = set_parameter(probe, target, "speed_kmh", speed)
            assert not result.successful and result.reason.startswith(
                f"speed_kmh = {speed} km/h must lie in [0, 500] km/h (or -1 for the scenario's)")
        result = set_parameter(probe, target, "faults.outer_race.width", 0.2)
        assert not result.successful and result.reason.startswith(
            "faults.outer_race.width = 0.2 m must lie in [1e-06, 0.05] m (or 0 for no fault, -1 "
            "for the scenario's)")
        result = set_parameter(probe, target, "speed_kmh", math.nan)  # was "applied", and ignored
        assert not result.successful
        assert "speed_kmh = nan: expected a finite number" in result.reason
        result = set_parameter(probe, target, "samples_per_msg", 512)
        assert not result.successful and "set at start only" in result.reason
        # read when the node starts (its timers, its lag limit): was "applied", and ignored
        for name, value in (("max_lag_s", 2.0), ("status_period_s", 0.1),
                            ("wait_timeout_s", 1.0)):
            result = set_parameter(probe, target, name, value)
            assert not result.successful and result.reason == \
                f"{name}: set at start only (restart the node)"
        result = set_parameter(probe, target, "speed_profile", [0.0, 60.0, 5.0])
        assert not result.successful and "expected pairs" in result.reason
        result = set_parameter(probe, target, "speed_profile", [5.0, 60.0, 1.0, 80.0])
        assert not result.successful and result.reason.startswith(
            "speed_profile times [5.0, 1.0] s: expected increasing")  # as given, not absolute
        # rclpy's own refusals named neither the key nor the choices (a review)
        result = set_parameter(probe, target, "faults.outer_race.width", "wide")
        assert not result.successful and result.reason.startswith(
            "faults.outer_race.width = 'wide': expected a finite number in m")
        result = set_parameter(probe, target, "faults.bogus.width", 1e-3)
        assert not result.successful and result.reason.startswith(
            "faults.bogus.width: no such parameter (changeable while running: speed_kmh, "
            "speed_profile, faults.outer_race.width")
        result = set_parameter(probe, target, "speed_profile", None)  # ros2 param delete
        assert not result.successful and result.reason.startswith(
            "speed_profile: cannot be deleted")
        result = set_parameter(probe, target, "faults.outer_race.width", 0)  # an integer will do
        assert result.successful, result.reason
        assert node.sim.scenario.faults.outer_race is None
        count = len(probe.messages("accel"))
        wait_for(lambda: len(probe.messages("accel")) > count + 10, 10.0, "tables after refusals")

    def test_fault_severity_set_while_running_updates_the_ground_truth(self, run):
        _, node, probe = run
        result = set_parameter(probe, node.get_fully_qualified_name(), "faults.outer_race.width",
                               1e-3)
        assert result.successful, result.reason

        def truth_with_fault():
            arrays = probe.messages("ground_truth/faults")
            return arrays and statuses(arrays[-1])["bearing_outer_race"].level == \
                DiagnosticStatus.ERROR

        wait_for(truth_with_fault, 5.0, "ground truth with the outer race fault")
        truth = statuses(probe.messages("ground_truth/faults")[-1])
        outer = values(truth["bearing_outer_race"])
        assert outer["location"] == "axle_box_bearing_left"
        assert float(outer["severity_m"]) == pytest.approx(1e-3)
        assert float(outer["frequency_hz"]) == pytest.approx(42.79, abs=0.05)  # BPFO, DESIGN §6
        others = [s for name, s in truth.items() if name != "bearing_outer_race"]
        assert all(s.level == DiagnosticStatus.OK for s in others)
        # Tables stay gapless through the change.
        t0 = [sample_table.stamp_to_seconds(m.header.stamp) for m in probe.messages("accel")]
        assert np.allclose(np.diff(t0), N / FS, atol=1e-9, rtol=0)
        # -1: the scenario's again (healthy: no fault); it used to leave the change in place
        result = set_parameter(probe, node.get_fully_qualified_name(), "faults.outer_race.width",
                               -1.0)
        assert result.successful, result.reason
        wait_for(lambda: not truth_with_fault(), 5.0, "ground truth without the fault again")
        assert node.sim.scenario.faults == node.file_scenario.faults

    def test_speed_profile_set_while_running_is_followed_and_then_held(self, run):
        _, node, probe = run
        result = set_parameter(probe, node.get_fully_qualified_name(), "speed_profile",
                               [0.0, 61.7, 0.2, 80.0])
        assert result.successful, result.reason
        axle_rad_s = 80.0 / 3.6 / 0.46  # 80 km/h on a 920 mm wheel

        def at_new_speed():
            joints = probe.messages("joint_states")
            return joints and joints[-1].velocity[1] == pytest.approx(axle_rad_s, rel=1e-3)

        wait_for(at_new_speed, 10.0, "the axle at 80 km/h")
        count = len(probe.messages("accel"))
        wait_for(lambda: len(probe.messages("accel")) > count + 25, 10.0, "a second past the ramp")
        assert node.error is None
        assert probe.messages("joint_states")[-1].velocity[1] == pytest.approx(axle_rad_s, rel=1e-3)
        result = set_parameter(probe, node.get_fully_qualified_name(), "speed_kmh", -1.0)
        assert result.successful, result.reason  # the scenario's 61.7 km/h again

        def at_scenario_speed():
            joints = probe.messages("joint_states")
            return joints and joints[-1].velocity[1] == pytest.approx(61.7 / 3.6 / 0.46, rel=1e-3)

        wait_for(at_scenario_speed, 10.0, "the axle back at the scenario's 61.7 km/h")
