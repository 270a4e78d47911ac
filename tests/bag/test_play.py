"""``rotor-sim play`` into real subscriber nodes: pacing, rate, loop, /clock, control, errors."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, PointCloud2
from std_srvs.srv import Trigger

from rotor_sim.bag.qos import default_qos
from rotor_sim.bag.reader import scan_mcap
from rotor_sim.bag.writer import BagWriter

from .helpers import (
    accel_message,
    faults_message,
    joint_state_message,
    ros_env,
    rotor_sim,
    run_rotor_sim,
    stop,
)

T0 = 1_000_000_000_000_000_000  # bag start (receive time), ns
PERIOD = 40_000_000  # 25 Hz
N = 500  # 20 s of bag time
SAMPLES = 64  # small tables: this is about timing, not volume
ACCEL, JOINTS, FAULTS = "/accel", "/joint_states", "/ground_truth/faults"
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """20 s: accel and joint_states at 25 Hz, ground_truth/faults latched at the start."""
    path = tmp_path_factory.mktemp("play") / "twenty"
    with BagWriter(path) as writer:
        writer.add_topic(ACCEL, "sensor_msgs/msg/PointCloud2", offered_qos_profiles=[default_qos()])
        writer.add_topic(JOINTS, "sensor_msgs/msg/JointState", offered_qos_profiles=[default_qos()])
        writer.add_topic(FAULTS, "diagnostic_msgs/msg/DiagnosticArray",
                         offered_qos_profiles=[default_qos(latched=True)])
        writer.write(FAULTS, serialize_message(faults_message()), T0)
        for i in range(N):
            writer.write(ACCEL, serialize_message(accel_message(i, SAMPLES)), T0 + i * PERIOD)
            writer.write(JOINTS, serialize_message(joint_state_message(i)), T0 + i * PERIOD + 1)
    return path


def batch_index(msg: PointCloud2) -> int:
    return int(np.frombuffer(msg.data, np.float32)[0]) // SAMPLES


def test_rate_5_plays_20_s_in_4_s_without_loss_and_faults_stay_latched(bag, ros_session):
    session = ros_session(43, "play_test_subscriber")
    arrivals, joints, faults = [], [], []
    session.node.create_subscription(
        PointCloud2, ACCEL, lambda m: arrivals.append((time.monotonic(), batch_index(m))), 100)
    session.node.create_subscription(JointState, JOINTS, joints.append, 100)
    # 3 s for discovery: at 1.5 s, in the full suite, the first 168 tables were gone
    player = rotor_sim(["play", str(bag), "--rate", "5", "--delay", "3.0"], 43)
    try:
        session.spin_until(lambda: len(arrivals) > N // 2, 20)
        # joining late, half-way through: the latched topic is still offered
        session.node.create_subscription(DiagnosticArray, FAULTS, faults.append, LATCHED)
        session.spin_until(lambda: len(arrivals) == N and len(joints) == N and faults, 20)
    finally:
        out, err = stop(player)
    assert [i for _, i in arrivals] == list(range(N))
    assert len(joints) == N
    assert faults == [faults_message()]
    span = arrivals[-1][0] - arrivals[0][0]
    assert 3.6 < span < 4.6, span  # (N - 1) * 40 ms / 5 = 3.99 s
    assert f"Played {2 * N + 1} messages" in out, err


def test_loop_repeats_the_selected_window(bag, ros_session):
    session = ros_session(44, "play_test_subscriber")
    seen, joints = [], []
    session.node.create_subscription(PointCloud2, ACCEL, lambda m: seen.append(batch_index(m)),
                                     100)
    session.node.create_subscription(JointState, JOINTS, joints.append, 100)
    player = rotor_sim(["play", str(bag), "--loop", "--rate", "2", "--start-offset", "2",
                        "--playback-duration", "1", "--topics", ACCEL, "--delay", "1.5"], 44)
    try:
        # bag seconds 2..3 hold batches 50..74; each pass takes 0.5 s. Discovery may still
        # be under way when the first pass starts (it missed 12 tables on a slow machine):
        # that pass may be cut at its start, the next two are whole.
        assert session.spin_until(
            lambda: 50 in seen[1:] and len(seen) - seen.index(50, 1) >= 50, 20), seen
    finally:
        stop(player)
    second = seen.index(50, 1)
    assert 0 < second <= 25 and seen[:second] == list(range(75 - second, 75))
    assert seen[second:second + 50] == list(range(50, 75)) * 2
    assert joints == []


def test_clock_drives_a_use_sim_time_node_and_remap_renames(bag, ros_session):
    session = ros_session(45, "sim_time_subscriber",
                          parameter_overrides=[Parameter("use_sim_time", value=True)])
    renamed, original = [], []
    session.node.create_subscription(PointCloud2, "/replayed/accel", renamed.append, 100)
    session.node.create_subscription(PointCloud2, ACCEL, original.append, 100)
    # The whole replay lasts 1.5 s: it must not start before discovery is done (in the full
    # suite on a 2-core machine no /clock reached the node within --delay 1.0 + 1.5 s).
    player = rotor_sim(["play", str(bag / "twenty_0.mcap"), "--clock", "50", "--rate", "2",
                        "--playback-duration", "3", "--remap", f"{ACCEL}:=/replayed/accel",
                        "--delay", "3.0"], 45)
    sim_times = []
    deadline = time.monotonic() + 30.0  # the player's start-up is slow on a loaded machine
    try:
        while len(renamed) < 75 and time.monotonic() < deadline:
            session.spin_for(0.2)
            sim_times.append(session.node.get_clock().now().nanoseconds)
    finally:
        stop(player)
    played = [t - T0 for t in sim_times if t >= T0]
    assert len(played) >= 3, sim_times  # the node's clock follows /clock, not the wall clock
    assert all(0 <= t <= 3.1e9 for t in played) and played == sorted(played)
    assert len(renamed) == 75 and original == []


def test_an_offset_replays_the_latched_state_and_clock_replaces_the_recorded_one(
        tmp_path, ros_session):
    # A review: from --start-offset the latched topics (accel/info, ground truth) never came,
    # so a diagnostics node fed by the replay had no sample rate; and with --clock the bag's
    # own /clock was played beside the generated one, time jumping back and forth.
    path = tmp_path / "clocked"
    with BagWriter(path) as writer:
        writer.add_topic(ACCEL, "sensor_msgs/msg/PointCloud2", offered_qos_profiles=[default_qos()])
        writer.add_topic(FAULTS, "diagnostic_msgs/msg/DiagnosticArray",
                         offered_qos_profiles=[default_qos(latched=True)])
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", offered_qos_profiles=[default_qos()])
        writer.write(FAULTS, serialize_message(faults_message()), T0)
        for i in range(100):  # 4 s; the recorded clock from 1000 s, the bag's time at T0
            writer.write("/clock", serialize_message(Clock(clock=Time(sec=1000 + i))),
                         T0 + i * PERIOD)
            writer.write(ACCEL, serialize_message(accel_message(i, SAMPLES)), T0 + i * PERIOD)
    session = ros_session(54, "play_test_subscriber")
    seen, faults, clock = [], [], []
    session.node.create_subscription(PointCloud2, ACCEL, lambda m: seen.append(batch_index(m)),
                                     100)
    session.node.create_subscription(DiagnosticArray, FAULTS, faults.append, LATCHED)
    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    session.node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec),
                                     best_effort)
    player = rotor_sim(["play", str(path), "--start-offset", "2", "--clock", "20",
                        "--delay", "3.0"], 54)  # every table counts: discovery done first
    try:
        assert session.spin_until(lambda: len(seen) == 50 and faults, 20), (len(seen), faults)
    finally:
        _, err = stop(player)
    assert seen == list(range(50, 100)) and faults == [faults_message()]
    assert "the bag's /clock is not played: --clock publishes one" in err
    assert clock and min(clock) >= T0 // 10**9  # the generated clock (bag time) alone


def _call(session, client, request, timeout=10.0):
    assert client.wait_for_service(timeout_sec=timeout), client.srv_name
    future = client.call_async(request)
    assert session.spin_until(future.done, timeout)
    return future.result()


def test_pause_resume_services_and_rate_parameter(bag, ros_session):
    session = ros_session(46, "play_control_client")
    seen = []
    session.node.create_subscription(PointCloud2, ACCEL, seen.append, 100)
    player = rotor_sim(["play", str(bag), "--start-paused", "--topics", ACCEL], 46)
    resume = session.node.create_client(Trigger, "/rotor_sim_player/resume")
    pause = session.node.create_client(Trigger, "/rotor_sim_player/pause")
    set_parameters = session.node.create_client(SetParameters,
                                                "/rotor_sim_player/set_parameters")
    try:
        assert resume.wait_for_service(timeout_sec=10)
        session.spin_for(1.0)
        assert seen == []  # paused
        assert _call(session, resume, Trigger.Request()).message == "playing"
        assert session.spin_until(lambda: len(seen) >= 10, 10)
        assert _call(session, pause, Trigger.Request()).message == "paused"
        session.spin_for(0.3)  # let messages in flight arrive
        frozen = len(seen)
        session.spin_for(0.8)
        assert len(seen) == frozen

        def rate(value):
            request = SetParameters.Request(parameters=[ParameterMsg(
                name="rate", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                  double_value=value))])
            return _call(session, set_parameters, request).results[0]

        assert rate(-1.0).successful is False
        assert rate(10.0).successful
        _call(session, resume, Trigger.Request())
        started, count = time.monotonic(), len(seen)
        session.spin_until(lambda: len(seen) >= count + 100, 10)
        elapsed = time.monotonic() - started
        assert elapsed < 2.0, elapsed  # 100 batches = 4 s of bag time at rate 10: 0.4 s
    finally:
        stop(player)


def test_bad_input_gives_a_clear_message(bag, tmp_path):
    result = run_rotor_sim(["play", str(bag), "--topics", "/nope"], 47)
    assert result.returncode == 1
    assert "topic(s) not in the bag: /nope" in result.stderr

    result = run_rotor_sim(["play", str(bag), "--start-offset", "100"], 47)
    assert result.returncode == 1  # it played nothing and said nothing
    assert "--start-offset 100 s lies outside the bag (0 to " in result.stderr

    result = run_rotor_sim(["play", str(tmp_path / "missing")], 47)
    assert result.returncode == 1 and "no such bag" in result.stderr

    alien = tmp_path / "alien"
    with BagWriter(alien) as writer:
        writer.add_topic("/thing", "no_such_msgs/msg/Thing", message_definition="int32 x\n",
                         type_description_hash="")
        writer.write("/thing", b"\x00\x01\x00\x00\x07\x00\x00\x00", T0)
    result = run_rotor_sim(["play", str(alien)], 47)
    assert result.returncode == 1
    assert "no_such_msgs/msg/Thing is not installed on this machine" in result.stderr
    result = run_rotor_sim(["play", str(alien), "--exclude", "/thing"], 47)
    assert result.returncode == 0 and "Played 0 messages" in result.stdout


def test_a_truncated_file_plays_what_is_readable_and_warns_once(tmp_path):
    path = tmp_path / "cut"
    with BagWriter(path, chunk_size=20_000) as writer:
        writer.add_topic(ACCEL, "sensor_msgs/msg/PointCloud2", offered_qos_profiles=[default_qos()])
        for i in range(100):
            writer.write(ACCEL, serialize_message(accel_message(i, SAMPLES)), T0 + i * PERIOD)
    mcap_file = path / "cut_0.mcap"
    os.truncate(mcap_file, mcap_file.stat().st_size // 2)  # as test_bag_files cuts one
    readable = scan_mcap(mcap_file).message_count
    assert 0 < readable < 100
    result = run_rotor_sim(["play", str(mcap_file), "--rate", "20"], 47)
    assert result.returncode == 0, result.stderr
    assert f"Played {readable} messages" in result.stdout
    assert result.stderr.count("truncated or corrupt") == 1


def test_space_key_on_a_terminal_pauses_and_resumes(bag, ros_session):
    session = ros_session(48, "play_keyboard_test")
    seen = []
    session.node.create_subscription(PointCloud2, ACCEL, seen.append, 100)
    primary, secondary = pty.openpty()
    player = subprocess.Popen(
        [sys.executable, "-m", "rotor_sim.cli", "play", str(bag), "--start-paused",
         "--topics", ACCEL, "--delay", "1.0"],
        env=ros_env(48), stdin=secondary, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    os.close(secondary)
    try:
        session.spin_for(2.0)
        assert seen == []
        os.write(primary, b" ")  # resume
        assert session.spin_until(lambda: len(seen) >= 5, 10)
        os.write(primary, b" ")  # pause again
        session.spin_for(0.3)
        frozen = len(seen)
        session.spin_for(0.8)
        assert len(seen) == frozen
    finally:
        stop(player)
        os.close(primary)
