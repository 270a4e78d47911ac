"""The diagnostics node with real messages: a healthy simulated stream stays OK on every
component, plottable outputs are published, and bad input (wrong field layout, NaN, empty,
wrong rate, no speed) is counted and warned about while the node goes on diagnosing.
"""

import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState, PointCloud2, TimeReference
from std_msgs.msg import Float32MultiArray

from rotor_sim.dsp.findings import OUTER, Finding
from rotor_sim.model.config import ConfigError, node_params
from rotor_sim.model.kinematics import COMPONENTS
from rotor_sim.nodes import DIAGNOSTICS_NODE, SIMULATOR_NODE, sample_table
from rotor_sim.nodes.diagnostics import DiagnosticsNode
from rotor_sim.nodes.qos import DATA_QOS, LATCHED_QOS
from rotor_sim.nodes.simulator import SimulatorNode
from rotor_sim.paths import config_dir
from tests.nodes.test_simulator_node import (
    NS,
    graph,
    run_command,
    simulator,
    statuses,
    values,
    wait_for,
)

HEALTHY_DOMAIN_ID = 122
BAD_INPUT_DOMAIN_ID = 125
RAMP_DOMAIN_ID = 127
CHANNEL_DOMAIN_ID = 130
PARAMS_DOMAIN_ID = 133
SILENT_INPUT_DOMAIN_ID = 134
ROS_ARGS_DOMAIN_ID = 136
AXLE_JOINT_DOMAIN_ID = 137
INPUT_CHECK_DOMAIN_ID = 58
START_CHECK_DOMAIN_ID = 59
FS = 25600.0
N = 1024
AXLE_HZ = 5.93
STALE = DiagnosticStatus(level=DiagnosticStatus.STALE)  # stands for a status not there


class Listener(Node):
    """Keeps /diagnostics verdicts (component statuses) and the plottable outputs."""

    def __init__(self, context) -> None:
        super().__init__("listener", namespace=NS, context=context)
        self.verdicts: list[DiagnosticArray] = []
        self.inputs: list[DiagnosticStatus] = []
        self.spectra: list[Float32MultiArray] = []
        self.rms: list[Vector3Stamped] = []
        self.kurtosis: list[Vector3Stamped] = []
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, DATA_QOS)
        self.create_subscription(Float32MultiArray, "envelope_spectrum", self.spectra.append,
                                 DATA_QOS)
        self.create_subscription(Vector3Stamped, "indicators/rms", self.rms.append, DATA_QOS)
        self.create_subscription(Vector3Stamped, "indicators/kurtosis", self.kurtosis.append,
                                 DATA_QOS)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        by_name = statuses(msg)
        if by_name.get("bearing_outer_race", STALE).level != DiagnosticStatus.STALE:
            self.verdicts.append(msg)
            self.inputs.append(by_name["/" + NS + "/rotor_sim_diagnostics"])


def diagnostics(context, **parameters) -> DiagnosticsNode:
    # No stale reports unless a test asks: pauses under load must not change what it sees.
    parameters.setdefault("stale_after_s", 60.0)
    overrides = [Parameter(k, value=v) for k, v in parameters.items()]
    return DiagnosticsNode(namespace=NS, context=context, parameter_overrides=overrides)


def test_healthy_stream_stays_ok_on_every_component():
    with graph(HEALTHY_DOMAIN_ID) as g:
        listener = g.add(Listener(g.context))
        node = g.add(diagnostics(g.context))
        g.add(simulator(g.context, settle_s=1.0))
        wait_for(lambda: len(listener.verdicts) >= 12, 60.0, "12 verdicts")
        counts = dict(node.counts)
        # the bearings are judged on the channel the simulator announces along their load
        assert node.diagnoser.config.bearing_channels == (2,)
    for array in listener.verdicts:
        by_name = statuses(array)
        assert all(by_name[c].level == DiagnosticStatus.OK for c in COMPONENTS), [
            (c, by_name[c].message) for c in COMPONENTS if by_name[c].level != b"\x00"]
        assert by_name["bearing_outer_race"].hardware_id == "axle_box_left_accel"
        outer = values(by_name["bearing_outer_race"])
        assert float(outer["expected_hz"]) == pytest.approx(42.79, abs=0.05)  # DESIGN.md §6
        assert float(outer["shaft_hz"]) == pytest.approx(AXLE_HZ, abs=0.01)
        # judged on the load channel, named as the sample table's field
        assert (outer["channel"], outer["channel_name"]) == ("2", "az")
        # The cage's 2.5 Hz line needs about 4 s segments: in 1 s windows it is not judged,
        # and says so rather than "OK" on a channel it was never looked at on (a review)
        cage = by_name["bearing_cage"]
        assert cage.message.startswith("not judged (unresolved: needs segments of"), cage.message
        assert [values(cage)[k] for k in ("judged", "channel", "channel_name")] == [
            "False", "", ""]
    assert counts["windows"] >= 12
    assert sum(counts[k] for k in ("rejected_layout", "rejected_empty", "rejected_non_finite",
                                   "rejected_rate", "no_speed", "signal_error")) == 0
    spectrum = listener.spectra[-1]
    assert "frequency_hz = i *" in spectrum.layout.dim[0].label
    assert "squared envelope / its mean" in spectrum.layout.dim[0].label
    assert len(spectrum.data) == spectrum.layout.dim[0].size > 100
    assert 0.05 < listener.rms[-1].vector.z < 100  # m/s², vertical
    assert 2.0 < listener.kurtosis[-1].vector.y < 4.5  # the y channel is sensor noise


def test_speed_ramp_is_order_tracked_and_stays_ok():
    with graph(RAMP_DOMAIN_ID) as g:
        listener = g.add(Listener(g.context))
        g.add(diagnostics(g.context))
        # a gentle ramp: the engine rebuilds its propagator at every 0.5 % of speed change
        g.add(simulator(g.context, settle_s=1.0, speed_profile=[0.0, 60.0, 4.0, 65.0]))
        wait_for(lambda: len(listener.verdicts) >= 5, 60.0, "5 verdicts")
    speeds = [float(values(statuses(a)["bearing_outer_race"])["shaft_hz"])
              for a in listener.verdicts]
    assert np.all(np.diff(speeds) > 0.03)  # 60 -> 65 km/h in 4 s: +0.06 Hz per 0.5 s hop
    for array in listener.verdicts:
        assert all(statuses(array)[c].level == DiagnosticStatus.OK for c in COMPONENTS)


class Feeder(Node):
    """Publishes synthetic tables (white noise, gapless) and whatever bad ones a test asks."""

    def __init__(self, context) -> None:
        super().__init__("feeder", namespace=NS, context=context)
        self.accel = self.create_publisher(PointCloud2, "accel", DATA_QOS)
        self.info = self.create_publisher(DiagnosticStatus, "accel/info", LATCHED_QOS)
        self.joints = self.create_publisher(JointState, "joint_states", DATA_QOS)
        self.pulses = self.create_publisher(TimeReference, "once_per_rev", DATA_QOS)
        self.rng = np.random.default_rng(3)
        self.next_t0 = 0.0
        self.tachometer = False  # a stamped joint state with every table once speed() ran
        self.axle_hz = AXLE_HZ

    def publish_info(self, **extra: str) -> None:
        geometry = {"sample_rate_hz": "25600", "channels": "ax,ay,az,tacho",
                    "bearing.rollers": "17", "bearing.roller_diameter": "0.034",
                    "bearing.pitch_diameter": "0.225", "bearing.contact_angle": "0",
                    "gear.pinion_teeth": "14", "gear.gear_teeth": "63", **extra}
        self.info.publish(DiagnosticStatus(
            name="accel", values=[KeyValue(key=k, value=v) for k, v in geometry.items()]))

    def good(self, count: int, table=None) -> None:
        for _ in range(count):
            samples = self.table() if table is None else table
            self.accel.publish(sample_table.pack(samples, self.next_t0, "bench"))
            if self.tachometer:
                self.speed()
            self.next_t0 += N / FS
            time.sleep(0.002)

    def table(self) -> np.ndarray:
        return self.rng.standard_normal((N, 4)).astype(np.float32)

    def pulse(self, t: float) -> None:
        self.pulses.publish(TimeReference(time_ref=sample_table.seconds_to_stamp(t)))

    def speed(self, axle_hz: float | None = None) -> None:
        """The axle's joint state (at ``axle_hz``, else the last one given), stamped at the
        next table's first sample."""
        self.axle_hz = self.axle_hz if axle_hz is None else axle_hz
        msg = JointState(name=["pinion", "axle"], position=[0.0, 0.0],
                         velocity=[0.0, 2 * math.pi * self.axle_hz], effort=[0.0, 0.0])
        msg.header.stamp = sample_table.seconds_to_stamp(self.next_t0)
        self.joints.publish(msg)
        self.tachometer = True


def wrong_layout(feeder: Feeder) -> PointCloud2:
    return sample_table.pack(feeder.table()[:, :3], feeder.next_t0, "bench",
                             channels=("ax", "ay", "az"))


def with_nan(feeder: Feeder) -> PointCloud2:
    samples = feeder.table()
    samples[100, 2] = np.nan
    return sample_table.pack(samples, feeder.next_t0, "bench")


def longer_than_a_window(feeder: Feeder) -> PointCloud2:
    # A review: one 100 s table made 200 verdicts within 0.12 s, each judged with the speed
    # sent before it.
    samples = feeder.rng.standard_normal((int(1.5 * FS), 4)).astype(np.float32)
    return sample_table.pack(samples, feeder.next_t0, "bench")


def empty(feeder: Feeder) -> PointCloud2:
    msg = sample_table.pack(feeder.table(), feeder.next_t0, "bench")
    msg.width, msg.row_step, msg.data = 0, 0, []
    return msg


def test_an_announced_load_channel_that_is_not_analysed_leaves_every_channel_judged():
    # accel/info names az, the node analyses ax and ay only: bearings on both, no refusal.
    with graph(CHANNEL_DOMAIN_ID) as g:
        node = g.add(diagnostics(g.context, channels=["ax", "ay"]))
        feeder = g.add(Feeder(g.context))
        wait_for(lambda: feeder.info.get_subscription_count() > 0, 10.0, "discovery")
        feeder.publish_info(load_channel="az")
        wait_for(lambda: node.diagnoser is not None, 10.0, "the diagnoser")
        assert node.diagnoser.config.bearing_channels is None


def test_bad_input_is_counted_and_warned_and_the_node_keeps_diagnosing(capfd):
    with graph(BAD_INPUT_DOMAIN_ID) as g:
        listener = g.add(Listener(g.context))
        node = g.add(diagnostics(g.context, warn_period_s=0.0))
        feeder = g.add(Feeder(g.context))
        wait_for(lambda: feeder.accel.get_subscription_count() > 0
                 and feeder.info.get_subscription_count() > 0, 10.0, "discovery")
        feeder.publish_info()
        wait_for(lambda: node.fs_hz == FS and node.diagnoser is not None, 10.0, "accel/info")

        # No joint states, no pulses: a missing tachometer. Windows are skipped, with a warning.
        feeder.good(40)
        wait_for(lambda: node.counts["no_speed"] >= 1, 10.0, "the no-speed warning")
        assert not listener.verdicts

        wait_for(lambda: feeder.joints.get_subscription_count() > 0, 10.0, "joint_states")
        feeder.speed()
        wait_for(lambda: node.shaft_hz() is not None, 5.0, "the speed")
        feeder.good(40)
        wait_for(lambda: len(listener.verdicts) >= 2, 10.0, "verdicts once a speed is known")

        for make, kind in ((wrong_layout, "rejected_layout"), (with_nan, "rejected_non_finite"),
                           (empty, "rejected_empty"), (longer_than_a_window, "rejected_size")):
            feeder.accel.publish(make(feeder))
            wait_for(lambda kind=kind: node.counts[kind] == 1, 5.0, kind)
            feeder.good(3)
        # Wrong rate: tables stamped as if sampled at 12.8 kHz.
        for _ in range(3):
            feeder.accel.publish(sample_table.pack(feeder.table(), feeder.next_t0, "bench"))
            feeder.next_t0 += N / 12800.0
        wait_for(lambda: node.counts["rejected_rate"] >= 2, 5.0, "rate errors")
        bad_speed = JointState(name=["pinion", "axle"], position=[0.0, 0.0],
                               velocity=[0.0, math.nan], effort=[0.0, 0.0])
        feeder.joints.publish(bad_speed)  # was dropped unseen: "no joint_states" followed
        wait_for(lambda: node.counts["rejected_joint_states"] == 1, 5.0, "a NaN joint state")
        feeder.speed()

        before = len(listener.verdicts)
        feeder.good(40)  # the stream goes on: new windows, new verdicts
        wait_for(lambda: len(listener.verdicts) >= before + 2, 10.0, "verdicts after bad input")
        assert node.counts["windows"] >= 4
        last_input = values(listener.inputs[-1])
    err = capfd.readouterr().err
    for words in ("no shaft speed", "fields ax, ay, az: expected ax, ay, az, tacho",
                  "1 NaN or infinite values", "empty table", "another sample rate",
                  "38400 samples, more than the 25600 of a window",
                  "joint_states ignored: the 'axle' velocity is nan"):
        assert words in err
    assert int(last_input["rejected_layout"]) == 1
    assert int(last_input["rejected_non_finite"]) == 1
    assert int(last_input["rejected_empty"]) == 1
    assert int(last_input["rejected_rate"]) >= 2
    assert int(last_input["no_speed"]) >= 1
    # White noise: no component raises an alarm in any verdict.
    for array in listener.verdicts:
        assert all(statuses(array)[c].level == DiagnosticStatus.OK for c in COMPONENTS)


def test_a_joint_state_above_the_highest_believed_axle_speed_is_refused(capfd):
    # A review: 1e12 rad/s was taken, and the node tried to allocate 1.16 TiB for a window.
    with graph(INPUT_CHECK_DOMAIN_ID) as g:
        node = g.add(diagnostics(g.context, warn_period_s=0.0))
        feeder = g.add(Feeder(g.context))
        wait_for(lambda: feeder.joints.get_subscription_count() > 0, 10.0, "discovery")
        feeder.speed(1e12 / (2 * math.pi))
        wait_for(lambda: node.counts["rejected_joint_states"] == 1, 5.0, "the refusal")
        assert node.shaft_hz() is None
        feeder.speed(AXLE_HZ)  # a believable one is taken
        wait_for(lambda: node.shaft_hz() == pytest.approx(AXLE_HZ), 5.0, "the speed")
    assert ("joint_states ignored: the 'axle' velocity is 1e+12 rad/s: allowed finite, up to "
            "1000 Hz (MAX_SHAFT_HZ) = 6283.2 rad/s") in capfd.readouterr().err


class InputWatcher(Node):
    """Keeps the diagnostics node's own status from every /diagnostics array."""

    def __init__(self, context) -> None:
        super().__init__("watcher", namespace=NS, context=context)
        self.inputs: list[DiagnosticStatus] = []
        self.verdicts = 0
        self.stale: list[dict[str, DiagnosticStatus]] = []  # verdicts repeated as STALE
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on, DATA_QOS)

    def _on(self, msg: DiagnosticArray) -> None:
        by_name = statuses(msg)
        if "gear" in by_name and by_name["gear"].level == DiagnosticStatus.STALE:
            self.stale.append(by_name)
        else:
            self.verdicts += "gear" in by_name
        self.inputs += [by_name[n] for n in by_name if n.endswith("rotor_sim_diagnostics")]


def feed_until_verdicts(feeder: Feeder, node: DiagnosticsNode, watcher: InputWatcher,
                        tables: int) -> None:
    """Connect, announce the sensor and a speed, feed ``tables`` and wait for two verdicts."""
    wait_for(lambda: feeder.accel.get_subscription_count() > 0
             and feeder.joints.get_subscription_count() > 0
             and feeder.info.get_subscription_count() > 0, 10.0, "discovery")
    feeder.publish_info()
    wait_for(lambda: node.diagnoser is not None, 10.0, "accel/info")
    feeder.speed()
    feeder.good(tables)
    wait_for(lambda: watcher.verdicts >= 2, 10.0, "verdicts")


def test_a_flat_line_a_lost_tachometer_and_a_bad_rate_warn_on_diagnostics(capfd):
    # Each used to leave /diagnostics silent (or, for the flat line, raise a gear ERROR):
    # now the node's input status goes WARN with the reason, and the node runs on.
    with graph(SILENT_INPUT_DOMAIN_ID) as g:
        watcher = g.add(InputWatcher(g.context))
        node = g.add(diagnostics(g.context, warn_period_s=0.0, hop_s=0.5))
        feeder = g.add(Feeder(g.context))
        feed_until_verdicts(feeder, node, watcher, 60)

        def warned(words: str) -> bool:
            return any(s.level == DiagnosticStatus.WARN and words in s.message
                       for s in watcher.inputs)

        feeder.good(60, table=np.full((N, 4), 3.0, np.float32))  # a dead sensor
        wait_for(lambda: warned("constant at 3: a flat line"), 10.0, "the flat-line WARN")
        feeder.tachometer = False  # the tachometer stops; the tables go on
        feeder.good(120)  # the speed is stale a window + 1 s after its last stamp
        wait_for(lambda: warned("tachometer lost?"), 10.0, "the stale-speed WARN")
        verdicts, stale = watcher.verdicts, node.counts["no_speed"]
        feeder.good(60)  # 2.4 s: four or five more windows
        wait_for(lambda: node.counts["no_speed"] >= stale + 3, 10.0, "more stale windows")
        assert watcher.verdicts == verdicts  # no verdict on a stale speed
        feeder.publish_info(sample_rate_hz="0.4")  # used to make the window 0 samples: a hang
        # counted, not read from last_problem: windows still queued (a slow machine) may
        # overwrite that with their stale speed before this looks
        wait_for(lambda: node.counts["rejected_info"] >= 1, 10.0, "the refusal")
        feeder.speed()
        verdicts = watcher.verdicts
        feeder.good(60)
        wait_for(lambda: watcher.verdicts > verdicts, 10.0, "verdicts again")
    err = capfd.readouterr().err
    assert ("accel/info sample_rate_hz = 0.4 Hz must lie in [1000, 1e+06] Hz" in err), err


def test_joint_states_without_the_axle_joint_warn_naming_it_and_the_joints_they_carry():
    # A review: axle_joint "axel" fell back to once_per_rev silently, the input "ok".
    with graph(AXLE_JOINT_DOMAIN_ID) as g:
        watcher = g.add(InputWatcher(g.context))
        node = g.add(diagnostics(g.context, axle_joint="axel", warn_period_s=0.0))
        feeder = g.add(Feeder(g.context))
        wait_for(lambda: feeder.accel.get_subscription_count() > 0
                 and feeder.pulses.get_subscription_count() > 0
                 and feeder.info.get_subscription_count() > 0, 10.0, "discovery")
        feeder.publish_info()
        wait_for(lambda: node.diagnoser is not None, 10.0, "accel/info")
        mismatch = "joint_states carry no 'axel' joint (axle_joint; they carry pinion, axle)"

        def warned() -> bool:
            return any(s.level == DiagnosticStatus.WARN and mismatch in s.message
                       for s in watcher.inputs)

        feeder.speed()  # from now on a joint state, without 'axel', with every table
        feeder.good(60)  # no pulses: no speed at all
        wait_for(warned, 10.0, "the WARN without a speed")
        watcher.inputs.clear()
        pulse_s = feeder.next_t0
        for _ in range(60):  # with pulses: verdicts on their speed, the input still WARN
            while pulse_s < feeder.next_t0 + N / FS:
                feeder.pulse(pulse_s)
                pulse_s += 1 / AXLE_HZ
            feeder.good(1)
        wait_for(lambda: watcher.verdicts >= 2 and warned(), 10.0, "verdicts with the WARN")
        assert node.shaft_hz() == pytest.approx(AXLE_HZ, rel=1e-3)


def test_an_info_with_impossible_geometry_is_refused_on_diagnostics_and_stops_verdicts(capfd):
    # A review: it was refused in the log only; verdicts went on with the old geometry and
    # the input status said "input ok".
    with graph(INPUT_CHECK_DOMAIN_ID) as g:
        watcher = g.add(InputWatcher(g.context))
        node = g.add(diagnostics(g.context, warn_period_s=0.0))
        feeder = g.add(Feeder(g.context))
        feed_until_verdicts(feeder, node, watcher, 60)
        expected = ("accel/info refused: accel/info bearing.*: roller_diameter = 0.5 m must lie "
                    "in (0, pitch_diameter = 0.225 m)")
        for count, bad, words in ((1, {"bearing.roller_diameter": "0.5"}, expected),
                                  (2, {"bearing.rollers": "abc"}, "accel/info refused: accel/info "
                                   "bearing.rollers = 'abc': not a whole number")):
            feeder.publish_info(**bad)
            wait_for(lambda count=count: node.counts["rejected_info"] == count, 5.0, "refusal")
            # counted where they are published: a verdict published just before the refusal
            # may still be on its way to the watcher (one arrived after, in a full-suite run)
            windows, skipped = node.counts["windows"], node.counts["no_config"]
            feeder.good(60)
            wait_for(lambda words=words, count=count: any(
                s.level == DiagnosticStatus.WARN and s.message.startswith(words)
                and values(s)["rejected_info"] == str(count) for s in watcher.inputs),
                10.0, "the refusal on /diagnostics")
            wait_for(lambda skipped=skipped: node.counts["no_config"] >= skipped + 3, 10.0,
                     "windows skipped")
            assert node.counts["windows"] == windows  # none from the old geometry
        verdicts = watcher.verdicts
        feeder.publish_info()  # a usable one: verdicts again
        wait_for(lambda: node.diagnoser is not None, 5.0, "the diagnoser")
        feeder.good(60)
        wait_for(lambda: watcher.verdicts > verdicts, 10.0, "verdicts again")
    assert expected in capfd.readouterr().err


def test_a_stream_that_stops_is_reported_and_the_last_verdicts_go_stale(capfd):
    # A review: with the simulator stopped (or in another namespace) /diagnostics went
    # silent and the last verdict, an ERROR say, stood for ever.
    with graph(SILENT_INPUT_DOMAIN_ID) as g:
        watcher = g.add(InputWatcher(g.context))
        node = g.add(diagnostics(g.context, stale_after_s=0.6))
        feeder = g.add(Feeder(g.context))

        def said(level: bytes, words: str) -> bool:
            return any(s.level == level and words in s.message for s in watcher.inputs)

        topic = f"no accel tables on /{NS}/accel for"
        wait_for(lambda: said(DiagnosticStatus.WARN, "waiting for the first accel table on "
                              f"/{NS}/accel"), 10.0, "the warning that nothing came yet")
        assert not watcher.stale  # no verdict yet to repeat
        feed_until_verdicts(feeder, node, watcher, 50)
        wait_for(lambda: watcher.stale, 5.0, "the stale report")  # the feeder has stopped
        stale = watcher.stale[0]
        assert said(DiagnosticStatus.STALE, topic)
        assert set(COMPONENTS) <= set(stale)
        # the last verdicts repeated, the cage's "not judged" in 1 s windows among them
        assert all(stale[c].message.startswith(f"STALE: {topic}")
                   and ("; last: OK: " in stale[c].message
                        or "; last: not judged (unresolved" in stale[c].message)
                   and values(stale[c])["window_end_s"] for c in COMPONENTS), [
            stale[c].message for c in COMPONENTS]
        restarts = []
        restart = node.diagnoser.restart
        node.diagnoser.restart = lambda: (restarts.append(True), restart())
        verdicts = watcher.verdicts
        feeder.good(30)  # the same stream after a pause (stamps go on): levels kept
        wait_for(lambda: watcher.verdicts > verdicts, 10.0, "a verdict after the pause")
        assert restarts == []
        session_stale = len(watcher.stale)
        wait_for(lambda: len(watcher.stale) > session_stale, 5.0, "stale again")
        verdicts = watcher.verdicts
        feeder.next_t0 += 100.0  # another stream: a restarted simulator, say
        feeder.speed()
        feeder.good(30)  # verdicts again, from OK levels and without a gap error
        wait_for(lambda: watcher.verdicts > verdicts, 10.0, "a verdict after the gap")
        assert restarts == [True] and node.counts["rejected_rate"] == 0
    assert "accel tables again after" in capfd.readouterr().err


def test_speed_sources_at_rest_slow_pulses_and_a_joint_source_that_stops():
    with graph(SILENT_INPUT_DOMAIN_ID) as g:
        watcher = g.add(InputWatcher(g.context))
        node = g.add(diagnostics(g.context, warn_period_s=0.0))
        feeder = g.add(Feeder(g.context))
        wait_for(lambda: feeder.accel.get_subscription_count() > 0
                 and feeder.joints.get_subscription_count() > 0
                 and feeder.pulses.get_subscription_count() > 0
                 and feeder.info.get_subscription_count() > 0, 10.0, "discovery")
        feeder.publish_info()
        wait_for(lambda: node.diagnoser is not None, 10.0, "accel/info")
        # A standing train: no verdicts, and no WARN either (it is not an input problem).
        feeder.speed(0.0)
        wait_for(lambda: node.shaft_hz() == 0.0, 5.0, "the speed")  # before any table
        feeder.good(60)
        wait_for(lambda: node.counts["at_rest"] >= 2, 10.0, "windows at rest")
        assert all(s.level == DiagnosticStatus.OK for s in watcher.inputs)
        assert "axle at rest (0.00 Hz)" in watcher.inputs[-1].message
        # Pulses only, 0.3 Hz (3.3 s apart, longer than window + 1 s): still a fresh speed.
        feeder.tachometer = False
        node._since_joint = None  # forget the joint source, as a pulse-only setup has none
        for i in range(300):  # 12 s of tables, a pulse every 3.32 s of sample time
            if i % 83 == 0:
                feeder.pulse(feeder.next_t0)
            if i == 84:  # the second pulse has given the speed (before it: none, counted)
                wait_for(lambda: node._pulse_speed_hz is not None, 5.0, "the pulse speed")
                windows, missing = node.counts["windows"], node.counts["no_speed"]
            feeder.good(1)
        wait_for(lambda: node.counts["windows"] >= windows + 12, 20.0, "verdicts from pulses")
        assert node.counts["no_speed"] <= missing + 1  # the window in flight at the 2nd pulse
        # Joint states at 5.93 Hz stop while pulses go on at 12 Hz: the pulses take over.
        feeder.speed(AXLE_HZ)
        feeder.good(5)
        wait_for(lambda: node.shaft_hz() == pytest.approx(AXLE_HZ), 5.0, "joint speed")
        feeder.tachometer = False
        for i in range(100):
            if i % 2 == 0:  # 12 Hz pulses: one every 1/12 s (2 tables of 40 ms)
                feeder.pulse(feeder.next_t0)
            feeder.good(1)
        wait_for(lambda: node.shaft_hz() == pytest.approx(12.0, rel=0.05), 5.0, "pulse speed")


@pytest.mark.parametrize(("key", "value", "expected"), [
    ("window_s", 1e-5, "window_s = 1e-05 s must lie in [0.05, 60] s"),
    ("sample_rate_hz", 0.3, "sample_rate_hz = 0.3 Hz must lie in [1000, 1e+06] Hz"),
    ("bearing.roller_diameter", 34.0, "bearing.roller_diameter = 34.0 m must lie in [0, 1] m"),
    ("bearing.contact_angle", 90.0, "bearing.contact_angle = 90.0 rad must lie in [0, 1.5708) rad"),
    ("gear.pinion_teeth", -14, "gear.pinion_teeth = -14 must lie in [5, 500] (or 0 = from"),
    ("polygon_orders", [0, -1], "polygon_orders = [0, -1]: whole numbers >= 1"),
])
def test_impossible_windows_rates_and_geometry_are_refused_at_start(key, value, expected):
    with graph(PARAMS_DOMAIN_ID) as g, pytest.raises(ConfigError) as info:
        diagnostics(g.context, **{key: value})
    assert expected in str(info.value)


@pytest.mark.parametrize(("body", "expected"), [
    ("raise_after: 2.5", "'raise_after'"),  # a float where the node takes a whole number
    ("window_ss: 1.0", "unknown parameter 'window_ss'"),
    ("- : [", "not valid YAML"),
    ("channels: [ax, 1]", "an array of one type"),  # rcl would refuse it with a traceback
    ("window_s:", "window_s: no value"),
    ("namespace: axle box", "namespace = 'axle box': letters, digits"),
    ("namespace: axle_box/", "namespace = 'axle_box/': letters, digits"),  # rcl: no '/' at end
])
def test_command_refuses_a_bad_params_file_in_one_line(tmp_path, body, expected):
    params, error = refused(tmp_path, body)
    assert error.startswith(f"rotor-sim: error: {params}") and expected in error


def refused(tmp_path, body: str, domain_id: int = PARAMS_DOMAIN_ID) -> tuple[str, str]:
    """Run the diagnostics command on a params file holding ``body`` (lines); its one-line
    error."""
    params = tmp_path / "params.yaml"
    body = "\n    ".join(body.splitlines())
    params.write_text(f"/**:\n  ros__parameters:\n    {body}\n")
    done = run_command("diagnostics", "--params-file", str(params), domain_id=domain_id)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    return str(params), done.stderr.strip()


@pytest.mark.parametrize(("node_class", "node_name", "params_file"), [
    (DiagnosticsNode, DIAGNOSTICS_NODE, "diagnostics.yaml"),
    (SimulatorNode, SIMULATOR_NODE, "simulator.yaml")])
def test_built_in_defaults_are_the_shipped_params_files(node_class, node_name, params_file):
    # A key missing from a user's params file gets the node's built-in default: it must be
    # what config/ documents, not a value of its own.
    _, shipped = node_params(config_dir() / params_file, node_name)
    with graph(PARAMS_DOMAIN_ID) as g:
        node = node_class(node_name, namespace=NS, context=g.context)
        built_in = {k: node.get_parameter(k).value for k in shipped}
        node.destroy_node()
    assert built_in == shipped


@pytest.mark.parametrize(("body", "expected"), [
    ("error_db: 5.0", "error_db = 5.0 dB must lie in [6, 100] dB (ERROR at or above the "
                      "detection margin detect_db)"),
    ("detect_db: -13.0", "detect_db = -13.0 dB must lie in (0, 100] dB"),
    ("detect_db: loud", "detect_db = 'loud': expected a number (like 6.0)"),
    ("search_excess_db: 25.0", "search_excess_db = 25.0 dB must lie in [0, 20] dB"),
    ("raise_after: 0", "raise_after = 0 must lie in [1, 1000]"),
    ("shaft_hz: -5.0", "shaft_hz = -5.0 Hz must lie in [0, 1000] Hz (0 = from the tachometer)"),
])
def test_command_refuses_thresholds_that_cannot_work(tmp_path, body, expected):
    assert refused(tmp_path, body)[1] == f"rotor-sim: error: {expected}"  # names the key


@pytest.mark.parametrize(("body", "expected"), [
    ("bearing_channel: z", "bearing_channel = 'z': allowed '' (accel/info's load_channel) or "
                           "one of the analysed channels ax, ay, az"),
    ("bearing.rollers: 17\nbearing.roller_diameter: 0.034",
     "bearing.pitch_diameter: missing, while bearing.rollers, bearing.roller_diameter are "
     "given (all of them or none, 0 = from accel/info)"),
    ("gear.gear_teeth: 63", "gear.pinion_teeth: missing, while gear.gear_teeth is given (all "
                            "of them or none, 0 = from accel/info)"),
    ("channels: [ax, ax]", "channels = ['ax', 'ax']: distinct fields of the accel tables, at "
                           "least one (e.g. [ax, ay, az])"),
    ("gear.pinion_teeth: 1\ngear.gear_teeth: 63",
     "gear.pinion_teeth = 1 must lie in [5, 500] (or 0 = from accel/info)"),
    ("hop_s: 5.0", "hop_s = 5.0 s must lie in (0, 1] s (at most window_s, or samples between "
                   "windows go unanalysed)"),
    ("slip: 0.15", "slip = 0.15 must lie in (0, 0.1]"),
])
def test_command_refuses_a_configuration_it_could_not_diagnose_with(tmp_path, body, expected):
    # A review: each started and only logged at the first table (a half-given bearing as
    # "'<' not supported between instances of 'float' and 'NoneType'").
    assert refused(tmp_path, body, START_CHECK_DOMAIN_ID)[1] == f"rotor-sim: error: {expected}"


def test_parameters_cannot_change_while_running():
    # Read at start only: a change is refused with the reason instead of seeming to work.
    with graph(PARAMS_DOMAIN_ID) as g:
        node = DiagnosticsNode(namespace=NS, context=g.context)
        result = node.set_parameters([Parameter("detect_db", value=5.0)])[0]
        assert not result.successful
        assert "detect_db: read at start only" in result.reason
        assert node.get_parameter("detect_db").value == 6.0
        node.destroy_node()


def test_a_float_parameter_takes_an_integer_and_a_wrong_type_is_refused_naming_the_key():
    # As the simulator's numbers do: `-p detect_db:=15` got rclpy's "Wrong parameter type,
    # expected 'Type.DOUBLE' got 'Type.INTEGER'", which names no key.
    with graph(PARAMS_DOMAIN_ID) as g:
        node = diagnostics(g.context, detect_db=10, window_s=2)
        assert node.params["detect_db"] == 10.0 and isinstance(node.params["detect_db"], float)
        assert node.params["window_s"] == 2.0 and isinstance(node.params["window_s"], float)
        assert node.get_parameter("detect_db").type_ == Parameter.Type.DOUBLE  # stored so
        result = node.set_parameters([Parameter("error_db", value=30)])[0]
        assert not result.successful
        assert "error_db: read at start only" in result.reason
        node.destroy_node()
        with pytest.raises(ConfigError, match=r"detect_db = 'loud': expected a number"):
            diagnostics(g.context, detect_db="loud")
        with pytest.raises(ConfigError, match=r"slip = True: expected a number"):
            diagnostics(g.context, slip=True)


def test_warnings_are_throttled_per_kind_of_message_not_per_count(capfd):
    # A review: a second, different layout error within warn_period_s went unlogged.
    with graph(PARAMS_DOMAIN_ID) as g:
        node = g.add(diagnostics(g.context, warn_period_s=60.0))
        node._warn("rejected_layout", "accel table rejected: big-endian data")
        node._warn("rejected_layout", "accel table rejected: height = 2, expected 1")
        node._warn("rejected_layout", "accel table rejected: height = 3, expected 1")
    err = capfd.readouterr().err
    assert "big-endian data" in err and "height = 2, expected 1" in err
    assert "height = 3" not in err  # the same warning with another number: throttled


def test_a_double_tachometer_pulse_is_not_taken_for_a_speed():
    # Two pulses 1 ns apart read as a 1e9 Hz axle; the next real pulse gives the speed.
    with graph(PARAMS_DOMAIN_ID) as g:
        node = DiagnosticsNode(namespace=NS, context=g.context)
        for t in (1.0, 1.0 + 1e-9, 1.2):
            node._on_pulse(TimeReference(time_ref=sample_table.seconds_to_stamp(t)))
        speed = node._pulse_speed_hz
        node.destroy_node()
    assert speed == pytest.approx(5.0)


def test_a_status_says_no_peak_where_the_fault_line_has_none():
    # No local maximum in the fault line's window is a margin of -inf: the message said
    # "its own line -inf dB" (a user's review).
    with graph(HEALTHY_DOMAIN_ID) as g:
        node = g.add(diagnostics(g.context))
        finding = Finding(component=OUTER, detected=False, frequency_hz=42.0,
                          expected_hz=42.8, margin_db=0.0, threshold_db=13.0,
                          harmonics_db=(-math.inf, 1.0, 0.5), fundamental_threshold_db=11.2)
        message = node._status(finding, "axle_box_left_accel", 5.9, 1.0).message
    assert "its own line no peak, needs 11.2" in message and "inf" not in message, message


def test_key_value_lists_keep_their_positions_with_nan():
    # A missing harmonic was an empty entry (",3.11,1.06"), which no float parser reads;
    # a missing margin or threshold was '' beside error_threshold_db's 'nan' (a review).
    from rotor_sim.nodes.diagnostics import _text

    assert _text([None, 3.11, 1.06]) == "nan,3.11,1.06"
    assert [float(v) for v in _text([None, 2.0]).split(",")][1] == 2.0
    assert _text(None) == "nan" and math.isnan(float(_text(None)))


def test_the_command_takes_ros_args_remaps_and_parameters():
    # A review: `--ros-args` was refused, so a ROS user could not remap accel or set a
    # parameter without a params file. Here both: the stale report names the remapped topic
    # after the 0.5 s given with -p.
    env = {**os.environ, "ROS_DOMAIN_ID": str(ROS_ARGS_DOMAIN_ID),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    command = subprocess.Popen(
        [sys.executable, "-m", "rotor_sim.cli", "diagnostics", "--ros-args", "-r",
         "accel:=/elsewhere/accel", "-p", "stale_after_s:=0.5"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with graph(ROS_ARGS_DOMAIN_ID) as g:
            watcher = g.add(InputWatcher(g.context))
            wait_for(lambda: any("waiting for the first accel table on /elsewhere/accel ("
                                 in s.message for s in watcher.inputs), 30.0,
                     "the remapped topic's report")
    finally:
        command.terminate()
        command.communicate(timeout=20)
    done = run_command("diagnostics", "--ros-args", "-p", "stale_afterr_s:=1.0",
                       domain_id=ROS_ARGS_DOMAIN_ID)  # a typo is refused, as in a params file
    assert done.returncode == 2 and done.stderr.strip().startswith(
        "rotor-sim: error: --ros-args -p: unknown parameter 'stale_afterr_s' (known: ")
    done = run_command("diagnostics", "--ros-args", "-p", "window_s:=abc",
                       domain_id=ROS_ARGS_DOMAIN_ID)  # rcl kept the file's 1.0, silently
    assert done.returncode == 2 and done.stderr.strip() == (
        "rotor-sim: error: --ros-args -p window_s:=abc: not taken, the node holds 1.0 (float; "
        "give the value as that type)")



def test_the_node_starts_without_the_engine_scipy_signal_or_scipy_stats():
    # Importing them made the node take 3-5 s to start on the 2026-12-17 machine (scipy.stats
    # 1-2 s, scipy.signal 1-2 s, the simulator module for its QoS): 1.5-2 s without.
    code = ("import sys, rotor_sim.nodes.diagnostics, rotor_sim.commands.diagnostics; "
            "print(sorted(m for m in ('numba', 'scipy.signal', 'scipy.stats', "
            "'rotor_sim.model.simulation') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
