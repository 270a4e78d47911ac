"""``rotor-sim topic``: list, info, echo, hz and bw against a real publisher node.

The publisher sends DESIGN.md §3's accelerometer table (PointCloud2, 1024 samples, FLOAT32
ax/ay/az/tacho) at 25 Hz, a latched ``accel/info`` and ``/diagnostics``; the expected numbers
follow from the data it sends (ax = 1, ay = ±2 alternating, az = 3, tacho = 0).
"""

import array
import os
import subprocess
import sys
import threading
import time
from contextlib import contextmanager

import numpy as np
import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField

from rotor_sim.cli import main
from rotor_sim.nodes import topic_tools
from rotor_sim.nodes.topic_tools import (
    RateMeter,
    TopicToolError,
    format_message,
    message_class,
    message_to_dict,
)

DOMAIN_ID = "80"
RATE_HZ = 25.0
SAMPLES = 1024
CHANNELS = ("ax", "ay", "az", "tacho")


def accel_message(stamp_sec: int = 0) -> PointCloud2:
    table = np.zeros((SAMPLES, len(CHANNELS)), np.float32)
    table[:, 0] = 1.0
    table[:, 1] = np.where(np.arange(SAMPLES) % 2, 2.0, -2.0)
    table[:, 2] = 3.0
    msg = PointCloud2(height=1, width=SAMPLES, point_step=16, row_step=16 * SAMPLES)
    msg.is_dense = True
    msg.header.frame_id = "axle_box_left"
    msg.header.stamp.sec = stamp_sec
    msg.fields = [
        PointField(name=name, offset=4 * i, datatype=PointField.FLOAT32, count=1)
        for i, name in enumerate(CHANNELS)
    ]
    msg.data = array.array("B")
    msg.data.frombytes(table.tobytes())
    return msg


def diagnostics_message() -> DiagnosticArray:
    status = [
        DiagnosticStatus(level=DiagnosticStatus.OK, name="gear", message="ok"),
        DiagnosticStatus(
            level=DiagnosticStatus.WARN,
            name="bearing outer race",
            message="BPFO 42.76 Hz above threshold",
            values=[KeyValue(key="bpfo_hz", value="42.76")],
        ),
    ]
    return DiagnosticArray(status=status)


@contextmanager
def own_participant(node_name: str, domain_id: str = DOMAIN_ID):
    """A node on its own context, so its own DDS participant, discovered as another process's;
    ``ROS_DOMAIN_ID`` is ``domain_id`` meanwhile (for the commands run in this process)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", domain_id)
        context = Context()
        rclpy.init(context=context)
        node = Node(node_name, context=context)
        try:
            yield node
        finally:
            node.destroy_node()
            context.try_shutdown()


@contextmanager
def publishing(domain_id: str):
    """A node publishing ``accel`` at 25 Hz, a latched ``accel/info`` and ``/diagnostics`` at
    5 Hz on ``domain_id``, spun in a thread; accel's stamp counts the messages (sec = 0, 1, ...).
    """
    with own_participant("accel_test_publisher", domain_id) as node:
        context = node.context
        accel = node.create_publisher(PointCloud2, "accel", 100)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        info = node.create_publisher(DiagnosticStatus, "accel/info", latched)
        info.publish(
            DiagnosticStatus(name="accel", values=[KeyValue(key="sample_rate_hz", value="25600")])
        )
        diagnostics = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        count = iter(range(10**9))
        node.create_timer(1.0 / RATE_HZ, lambda: accel.publish(accel_message(next(count))))
        node.create_timer(0.2, lambda: diagnostics.publish(diagnostics_message()))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        try:
            yield node
        finally:
            executor.shutdown()
            thread.join(timeout=5)  # no callback may run on a destroyed publisher


@pytest.fixture(scope="module")
def publisher():
    with publishing(DOMAIN_ID) as node:
        yield node


def run_cli(capsys, *argv: str) -> tuple[int, str]:
    code = main(["topic", *argv])
    return code, capsys.readouterr().out


def test_list_shows_topics_and_types(publisher, capsys):
    # Discovery by a fresh participant can take seconds on a loaded machine.
    code, out = run_cli(capsys, "list", "--spin-time", "3")
    assert code == 0
    assert {"/accel", "/accel/info"} <= set(out.splitlines())
    code, out = run_cli(capsys, "list", "-t", "--spin-time", "3")
    assert "/accel [sensor_msgs/msg/PointCloud2]" in out.splitlines()
    assert "/accel/info [diagnostic_msgs/msg/DiagnosticStatus]" in out.splitlines()


def test_info_prints_type_and_counts(publisher, capsys):
    code, out = run_cli(capsys, "info", "accel")
    assert code == 0
    lines = out.splitlines()
    assert lines[:2] == ["Type: sensor_msgs/msg/PointCloud2", "Publisher count: 1"]
    assert lines[2].startswith("Subscription count: ")
    code, out = run_cli(capsys, "info", "/accel", "-v")
    assert "Node name: accel_test_publisher" in out
    assert "Reliability: RELIABLE" in out


def test_echo_once_summarises_the_sample_table(publisher, capsys):
    code, out = run_cli(capsys, "echo", "accel", "--once")
    assert code == 0
    assert out.rstrip().endswith("---")
    summary = yaml.safe_load(out.rstrip().removesuffix("---"))
    assert summary["frame_id"] == "axle_box_left"
    assert summary["samples"] == SAMPLES
    assert summary["stamp"] == int(summary["stamp"])  # sec.nanosec, nanosec = 0 here
    ax, ay, az = (summary["channels"][c] for c in ("ax", "ay", "az"))
    assert (ax["mean"], ax["rms"], ax["peak"]) == (1.0, 1.0, 1.0)
    assert (ay["mean"], ay["rms"], ay["peak"]) == (0.0, 2.0, 2.0)
    assert az["rms"] == 3.0
    assert summary["channels"]["tacho"] == {"mean": 0.0, "rms": 0.0, "peak": 0.0}


def test_echo_full_prints_the_message_as_yaml_with_cut_arrays(publisher, capsys):
    code, out = run_cli(capsys, "echo", "accel", "--once", "--full")
    assert code == 0
    msg = yaml.safe_load(out.rstrip().removesuffix("---"))
    assert list(msg) == [
        "header", "height", "width", "fields", "is_bigendian", "point_step", "row_step", "data",
        "is_dense",
    ]  # fmt: skip
    assert msg["header"]["frame_id"] == "axle_box_left"
    assert [f["name"] for f in msg["fields"]] == list(CHANNELS)
    # ros2 topic echo's default --truncate-length is 128; the cut is marked with '...'.
    assert len(msg["data"]) == 129 and msg["data"][-1] == "..."
    assert bytes(msg["data"][:16]) == accel_message().data.tobytes()[:16]


def test_echo_field_selects_part_of_the_message(publisher, capsys):
    code, out = run_cli(capsys, "echo", "accel", "--once", "--field", "header.frame_id")
    assert (code, out) == (0, "axle_box_left\n---\n")
    code, out = run_cli(capsys, "echo", "accel", "--once", "--field", "fields")
    assert [f["name"] for f in yaml.safe_load(out.rstrip().removesuffix("---"))] == list(CHANNELS)
    code = main(["topic", "echo", "accel", "--field", "header.no_such_field"])
    assert code == 1
    assert "PointCloud2 has no field 'header.no_such_field'" in capsys.readouterr().err


def test_echo_receives_a_latched_message(publisher, capsys):
    code, out = run_cli(capsys, "echo", "accel/info", "--once")
    assert code == 0
    msg = yaml.safe_load(out.rstrip().removesuffix("---"))
    assert msg["name"] == "accel"
    assert msg["values"] == [{"key": "sample_rate_hz", "value": "25600"}]


def test_hz_reports_the_published_rate(publisher, capsys):
    code, out = run_cli(capsys, "hz", "accel", "--duration", "3.2")
    assert code == 0
    rates = [float(line.split()[-1]) for line in out.splitlines() if line.startswith("average")]
    assert len(rates) >= 2
    assert rates[-1] == pytest.approx(RATE_HZ, rel=0.1)


def test_bw_reports_serialised_size_and_rate(publisher, capsys):
    code, out = run_cli(capsys, "bw", "accel", "--duration", "2.2")
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == "Subscribed to [/accel]"
    size_kb = len(serialize_message(accel_message())) / 1e3
    assert f"Message size mean: {size_kb:.2f} KB min: {size_kb:.2f} KB" in out
    rate = float(lines[-2].split()[0])
    assert lines[-2].split()[1] == "KB/s"
    assert rate == pytest.approx(size_kb * RATE_HZ, rel=0.2)


def cli_process(*argv: str, **popen_args) -> subprocess.Popen:
    """``rotor-sim topic ARGV`` in its own process on the tests' domain, output as text."""
    return subprocess.Popen(
        [sys.executable, "-m", "rotor_sim.cli", "topic", *argv],
        env=dict(os.environ, ROS_DOMAIN_ID=DOMAIN_ID),
        text=True,
        **popen_args,
    )


def test_echo_waits_for_a_publisher_of_a_topic_first_seen_through_a_subscription():
    # As `echo accel/info` with the diagnostics node discovered before the simulator: echo
    # must not subscribe volatile before it knows the latched publisher, or the message sent
    # before it subscribed never arrives.
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with own_participant("early_subscriber") as subscriber:
        subscriber.create_subscription(DiagnosticStatus, "/late/info", lambda msg: None, latched)
        echo = cli_process(
            "echo", "/late/info", "--once", "--timeout", "30", stdout=subprocess.PIPE
        )
        try:
            while f"_rotor_sim_topic_{echo.pid}" not in subscriber.get_node_names():
                time.sleep(0.05)
            time.sleep(1.0)  # echo has seen the subscription by now
            with own_participant("late_publisher") as late:
                late.create_publisher(DiagnosticStatus, "/late/info", latched).publish(
                    DiagnosticStatus(name="late")
                )
                out, _ = echo.communicate(timeout=30)
        finally:
            echo.kill()
    assert echo.returncode == 0
    assert yaml.safe_load(out.rstrip().removesuffix("---"))["name"] == "late"


def test_echo_of_a_topic_without_publisher_exits_1_with_a_message():
    with own_participant("lone_subscriber") as subscriber:
        subscriber.create_subscription(DiagnosticStatus, "/unpublished", lambda msg: None, 10)
        echo = cli_process("echo", "/unpublished", "--timeout", "4", stderr=subprocess.PIPE)
        try:
            _, err = echo.communicate(timeout=30)
        finally:
            echo.kill()
    assert echo.returncode == 1
    assert "topic /unpublished has 1 subscription(s) but no publisher within 4 s" in err


def test_info_names_the_nodes_of_endpoints_just_discovered(capsys, monkeypatch):
    # A fresh participant learns of an endpoint some 70 ms before the graph message that names
    # its node; without the 0.3 s settle, names must not depend on winning that race.
    monkeypatch.setattr(topic_tools, "wait_for_discovery", lambda spin_time_s: None)
    with own_participant("named_publisher") as publisher:
        publisher.create_publisher(DiagnosticStatus, "/named", 10)
        code, out = run_cli(capsys, "info", "-v", "/named", "--timeout", "30")
    assert code == 0
    assert "Node name: named_publisher" in out
    assert "_NODE_NAME_UNKNOWN_" not in out


@pytest.mark.parametrize("verb", ["echo", "info", "hz"])
def test_unknown_topic_exits_1_with_a_message(publisher, verb):
    env = dict(os.environ, ROS_DOMAIN_ID=DOMAIN_ID)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "rotor_sim.cli",
            "topic",
            verb,
            "/no_such_topic",
            "--timeout",
            "0.5",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=30,
    )
    assert result.returncode == 1
    assert "unknown topic /no_such_topic" in result.stderr
    assert "Traceback" not in result.stderr


def test_invalid_topic_name_exits_1_with_a_message(capsys, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", DOMAIN_ID)
    assert main(["topic", "info", "bad name!"]) == 1
    assert "invalid topic name 'bad name!'" in capsys.readouterr().err


def test_echo_into_a_closed_pipe_exits_quietly(publisher):
    env = dict(os.environ, ROS_DOMAIN_ID=DOMAIN_ID)
    proc = subprocess.Popen(
        [sys.executable, "-m", "rotor_sim.cli", "topic", "echo", "accel"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    assert proc.stdout.readline().startswith(b"stamp: ")  # as `| head -1` reads
    proc.stdout.close()
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0
    assert b"Traceback" not in err


def test_message_class_by_name_and_clear_errors():
    assert message_class("sensor_msgs/msg/PointCloud2") is PointCloud2
    with pytest.raises(TopicToolError, match="package 'no_such_msgs' is not installed"):
        message_class("no_such_msgs/msg/Foo")
    with pytest.raises(TopicToolError, match="has no NoSuchType"):
        message_class("sensor_msgs/msg/NoSuchType")


def test_message_to_dict_keeps_field_order_and_cuts_long_values():
    msg = DiagnosticStatus(name="x" * 5, values=[KeyValue(key="k", value="v")] * 3)
    assert message_to_dict(msg, truncate_length=2) == {
        "level": "\0",  # byte fields print as characters, as rosidl_runtime_py does
        "name": "xx...",
        "message": "",
        "hardware_id": "",
        "values": [{"key": "k", "value": "v"}] * 2 + ["..."],
    }


def test_a_table_whose_sizes_do_not_add_up_is_echoed_whole():
    msg = accel_message()
    msg.width = SAMPLES + 1  # one sample more than the data holds
    assert format_message(msg).startswith("header:\n")
    assert format_message(accel_message()).startswith("stamp: 0.000000000\n")


def test_rate_meter_from_known_times():
    meter = RateMeter(window=10)
    for t in (0.0, 0.1, 0.2, 0.4):
        meter.tick(t)
    stats = meter.stats()
    assert stats["rate_hz"] == pytest.approx(3 / 0.4)
    assert (stats["min_s"], stats["max_s"], stats["window"]) == (pytest.approx(0.1), 0.2, 3)
    assert meter.report().startswith("average rate: 7.500")
    # a publisher that stopped: as ros2 topic hz, not its last rate again (a user review)
    assert meter.report() == "no new messages"
    meter.tick(0.5)
    assert meter.report().startswith("average rate: 8.000")
