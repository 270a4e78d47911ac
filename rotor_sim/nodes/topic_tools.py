"""Live topic inspection, the parts of ``ros2 topic`` this package needs (ros2cli is no wheel).

Message classes are looked up by name with importlib, messages are turned into plain dicts with
``get_fields_and_field_types()`` (rosidl_runtime_py is no wheel either) and printed as the YAML
``ros2 topic echo`` prints. Rate and bandwidth use raw subscriptions: the serialised bytes are
all they need. The accelerometer's sample table (DESIGN.md §3) is summarised per channel.
"""

from __future__ import annotations

import array
import importlib
import math
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

import numpy as np
import rclpy
import yaml
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.topic_endpoint_info import TopicEndpointInfo

from rotor_sim.msgdefs import MessageDefinitionError, split_type_name
from rotor_sim.nodes import recorder

if TYPE_CHECKING:
    from sensor_msgs.msg import PointCloud2

TRUNCATE_LENGTH = 128
_FLOAT32 = 7  # sensor_msgs/PointField.FLOAT32


class TopicToolError(RuntimeError):
    """A topic or type the user named cannot be inspected; the message says why."""


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/Type``, imported from ``pkg.msg``.

    Raises:
        TopicToolError: the name is malformed or the package or type is not installed.
    """
    try:
        package, name = split_type_name(type_name)
    except MessageDefinitionError as err:
        raise TopicToolError(str(err)) from None
    try:
        module = importlib.import_module(f"{package}.msg")
    except ImportError:
        raise TopicToolError(
            f"message type {type_name!r} is not available: package {package!r} is not installed"
        ) from None
    cls = getattr(module, name, None)
    if cls is None or not hasattr(cls, "get_fields_and_field_types"):
        raise TopicToolError(
            f"message type {type_name!r} is not available: {package}.msg has no {name}"
        )
    return cls


def _convert(
    value: object, truncate_length: int | None, no_arr: bool, field_type: str = ""
) -> object:
    if hasattr(value, "get_fields_and_field_types"):
        return message_to_dict(value, truncate_length, no_arr)
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        if no_arr:
            return f"<{field_type or 'sequence'}, length: {len(value)}>"
        cut = truncate_length is not None and len(value) > truncate_length
        head = value[:truncate_length] if cut else value
        if isinstance(head, (array.array, np.ndarray)):
            items = head.tolist()  # numbers only: no per-element conversion needed
        else:
            items = [_convert(v, truncate_length, no_arr) for v in head]
        return [*items, "..."] if cut else items
    if isinstance(value, bytes):
        text = "".join(chr(c) for c in value)
        return _cut_text(text, truncate_length)
    if isinstance(value, str):
        return _cut_text(value, truncate_length)
    if isinstance(value, np.generic):
        return value.item()
    return value


def _cut_text(text: str, truncate_length: int | None) -> str:
    if truncate_length is not None and len(text) > truncate_length:
        return text[:truncate_length] + "..."
    return text


def message_to_dict(msg: object, truncate_length: int | None = None, no_arr: bool = False) -> dict:
    """A ROS message as a dict of plain Python values, in field order.

    Args:
        msg: any generated ROS 2 message.
        truncate_length: cut arrays and strings longer than this, marking the cut with
            ``'...'`` as ``ros2 topic echo`` does; None keeps everything.
        no_arr: replace arrays by their length.
    """
    return {
        name: _convert(getattr(msg, name), truncate_length, no_arr, field_type)
        for name, field_type in msg.get_fields_and_field_types().items()
    }


class Seconds(str):
    """A time in seconds, kept exact as text (``sec.nanosec``) and printed unquoted."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(
    Seconds, lambda dumper, value: dumper.represent_scalar("tag:yaml.org,2002:float", value)
)


def to_yaml(data: dict) -> str:
    """Block-style YAML in field order, as ``ros2 topic echo`` prints a message."""
    return yaml.dump(
        data,
        Dumper=_Dumper,
        sort_keys=False,
        default_flow_style=False,
        width=math.inf,
        allow_unicode=True,
    )


def is_sample_table(msg: object) -> bool:
    """True for a PointCloud2 laid out as DESIGN.md §3's sample table (one row, FLOAT32 fields).

    A table whose sizes do not add up is not one: it is echoed whole, for the user to see why.
    """
    return (
        type(msg).__name__ == "PointCloud2"
        and msg.height == 1
        and len(msg.fields) > 0
        and all(f.datatype == _FLOAT32 and f.count == 1 for f in msg.fields)
        and all(f.offset + 4 <= msg.point_step for f in msg.fields)
        and len(msg.data) >= msg.width * msg.point_step
    )


def sample_table(msg: PointCloud2) -> dict[str, np.ndarray]:
    """The channels of a sample table as float32 arrays (views of ``msg.data``), by field name."""
    order = ">" if msg.is_bigendian else "<"
    dtype = np.dtype(
        {
            "names": [f.name for f in msg.fields],
            "formats": [order + "f4"] * len(msg.fields),
            "offsets": [f.offset for f in msg.fields],
            "itemsize": msg.point_step,
        }
    )
    rows = np.frombuffer(memoryview(msg.data), dtype=dtype, count=msg.width)
    return {name: rows[name] for name in dtype.names}


def sample_table_summary(msg: PointCloud2) -> dict:
    """Stamp, frame, sample count and per-channel mean / RMS / peak (|x| max) of a sample table.

    Values are in the channels' units (m/s² for the accelerometer).
    """
    channels = {}
    for name, values in sample_table(msg).items():
        x = values.astype(np.float64)
        channels[name] = {
            "mean": float(x.mean()) if x.size else math.nan,
            "rms": float(np.sqrt(np.mean(x * x))) if x.size else math.nan,
            "peak": float(np.abs(x).max()) if x.size else math.nan,
        }
    stamp = msg.header.stamp
    return {
        "stamp": Seconds(f"{stamp.sec}.{stamp.nanosec:09d}"),
        "frame_id": msg.header.frame_id,
        "samples": int(msg.width),
        "channels": channels,
    }


def select_field(msg: object, path: str) -> object:
    """The value at the dotted ``path`` of a message, e.g. ``header.stamp``.

    Raises:
        TopicToolError: the message has no such field.
    """
    value = msg
    for name in path.split("."):
        if not hasattr(value, "get_fields_and_field_types") or (
            name not in value.get_fields_and_field_types()
        ):
            raise TopicToolError(
                f"{type(msg).__name__} has no field {path!r} "
                f"(its fields: {', '.join(msg.get_fields_and_field_types())})"
            )
        value = getattr(value, name)
    return value


def format_message(
    msg: object,
    full: bool = False,
    truncate_length: int | None = TRUNCATE_LENGTH,
    no_arr: bool = False,
    field: str | None = None,
) -> str:
    """One echoed message (or its ``field``), ending with the ``---`` separator line.

    Sample tables are summarised unless ``full`` or a ``field`` is asked for; every other
    message is printed whole.
    """
    if field:
        data = _convert(select_field(msg, field), truncate_length, no_arr)
        if not isinstance(data, (dict, list)):
            return f"{data}\n---"
    elif not full and is_sample_table(msg):
        data = sample_table_summary(msg)
    else:
        data = message_to_dict(msg, truncate_length, no_arr)
    return to_yaml(data) + "---"


class RateMeter:
    """Message rate from receive times over a sliding window, as ``ros2 topic hz`` reports it."""

    def __init__(self, window: int = 10000) -> None:
        self.times: deque[float] = deque(maxlen=window + 1)
        self.count = 0  # messages received
        self._reported = 0  # ... when the last report was made

    def tick(self, t_s: float | None = None) -> None:
        """Record one message received at ``t_s`` (monotonic seconds; now if None)."""
        self.times.append(time.monotonic() if t_s is None else t_s)
        self.count += 1

    def stats(self) -> dict | None:
        """Average rate (Hz) and min / max / std dev of the periods (s); None below two messages."""
        if len(self.times) < 2:
            return None
        periods = np.diff(np.asarray(self.times))
        mean = float(periods.mean())
        return {
            "rate_hz": 1.0 / mean if mean > 0 else math.inf,
            "min_s": float(periods.min()),
            "max_s": float(periods.max()),
            "std_s": float(periods.std()),
            "window": len(periods),
        }

    def report(self) -> str | None:
        """The two lines ``ros2 topic hz`` prints, ``no new messages`` as it does when none
        came since the last report (the last rate was repeated for ever after a publisher
        stopped), or None before two messages."""
        s = self.stats()
        if s is None:
            return None
        if self.count == self._reported:
            return "no new messages"
        self._reported = self.count
        return (
            f"average rate: {s['rate_hz']:.3f}\n"
            f"\tmin: {s['min_s']:.3f}s max: {s['max_s']:.3f}s std dev: {s['std_s']:.5f}s "
            f"window: {s['window']}"
        )


def _size(n_bytes: float, suffix: str = "") -> str:
    for unit, scale in (("MB", 1e6), ("KB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.2f} {unit}{suffix}"
    return f"{n_bytes:.2f} B{suffix}"


class BandwidthMeter:
    """Bandwidth of serialised messages over a sliding window, as ``ros2 topic bw`` reports it."""

    def __init__(self, window: int = 100) -> None:
        self.samples: deque[tuple[float, int]] = deque(maxlen=window)

    def add(self, n_bytes: int, t_s: float | None = None) -> None:
        """Record one message of ``n_bytes`` serialised bytes received at ``t_s`` (monotonic s)."""
        self.samples.append((time.monotonic() if t_s is None else t_s, n_bytes))

    def stats(self, now_s: float | None = None) -> dict | None:
        """Bytes/s since the window's first message and message sizes (bytes); None if empty."""
        if not self.samples:
            return None
        now_s = time.monotonic() if now_s is None else now_s
        sizes = [size for _, size in self.samples]
        elapsed = now_s - self.samples[0][0]
        return {
            "bytes_per_s": sum(sizes) / elapsed if elapsed > 0 else math.nan,
            "messages": len(sizes),
            "mean_bytes": sum(sizes) / len(sizes),
            "min_bytes": min(sizes),
            "max_bytes": max(sizes),
        }

    def report(self, now_s: float | None = None) -> str | None:
        """The two lines ``ros2 topic bw`` prints, or None before the first message."""
        s = self.stats(now_s)
        if s is None:
            return None
        return (
            f"{_size(s['bytes_per_s'], '/s')} from {s['messages']} messages\n"
            f"\tMessage size mean: {_size(s['mean_bytes'])} min: {_size(s['min_bytes'])} "
            f"max: {_size(s['max_bytes'])}"
        )


def subscription_qos(node: Node, topic: str, depth: int = 10) -> QoSProfile:
    """A QoS that matches every publisher of ``topic``, chosen as ros2cli and rosbag2 do.

    Reliable only if all publishers are, transient local (latched) only if all publishers are.
    """
    offered = [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]
    return recorder.subscription_qos(offered, depth)


def topic_types(node: Node) -> dict[str, list[str]]:
    """Discovered topics and their types, by fully qualified name."""
    return dict(node.get_topic_names_and_types())


def wait_for_topic(node: Node, topic: str, timeout_s: float) -> str:
    """Wait up to ``timeout_s`` for ``topic`` to be discovered and return its one type.

    Raises:
        TopicToolError: the topic did not appear, or it has more than one type.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        types = topic_types(node).get(topic)
        if types:
            if len(types) > 1:
                raise TopicToolError(f"topic {topic} has more than one type: {', '.join(types)}")
            return types[0]
        if time.monotonic() >= deadline:
            raise TopicToolError(
                f"unknown topic {topic}: not published or subscribed within {timeout_s:g} s "
                "(check the name, ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE)"
            )
        time.sleep(0.05)


#: The node name rmw gives an endpoint until its participant's graph message names the node.
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"


def named_endpoints(
    node: Node, topic: str, timeout_s: float
) -> tuple[list[TopicEndpointInfo], list[TopicEndpointInfo]]:
    """The publishers and subscriptions of ``topic``, once their nodes are named.

    DDS discovers an endpoint a moment before the graph message of its participant says which
    node it belongs to; after ``timeout_s`` the endpoints are returned as they are.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        publishers = node.get_publishers_info_by_topic(topic)
        subscriptions = node.get_subscriptions_info_by_topic(topic)
        named = all(e.node_name != UNKNOWN_NODE_NAME for e in publishers + subscriptions)
        if named or time.monotonic() >= deadline:
            return publishers, subscriptions
        time.sleep(0.05)


def wait_for_publisher(node: Node, topic: str, timeout_s: float) -> str:
    """Wait up to ``timeout_s`` for ``topic`` and a publisher of it; return the topic's one type.

    A topic can be discovered through a subscription before its publisher is (another
    participant's): the QoS to match, latched or not, is unknown until then, so this waits as the
    recorder's ``discover`` does.

    Raises:
        TopicToolError: the topic did not appear, has more than one type, or has no publisher.
    """
    deadline = time.monotonic() + timeout_s
    topic_type = wait_for_topic(node, topic, timeout_s)
    while not node.count_publishers(topic):
        if time.monotonic() >= deadline:
            raise TopicToolError(
                f"topic {topic} has {node.count_subscribers(topic)} subscription(s) but no "
                f"publisher within {timeout_s:g} s"
            )
        time.sleep(0.05)
    return topic_type


def wait_for_discovery(spin_time_s: float) -> None:
    """Give discovery ``spin_time_s`` to find the graph (ros2cli's ``--spin-time`` without daemon).

    The graph cache fills from the middleware's own threads, so no spinning is needed.
    """
    time.sleep(spin_time_s)


@contextmanager
def ros_session(node_name: str) -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    """A node on its own rclpy context with an executor, shut down on exit.

    Its own context keeps a command usable inside a process that already runs rclpy (tests).
    """
    context = Context()
    rclpy.init(context=context)
    node = Node(node_name, context=context, start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
