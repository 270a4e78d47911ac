"""``rotor-sim record``: record topics into a rosbag2 bag (MCAP), like ``ros2 bag record``."""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime

from rotor_sim.commands.common import number, pattern, ros_session, spin_until_stopped

#: Least time ``--duration`` waits for a selected topic to appear, s.
DISCOVERY_WAIT_S = 10.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ros2 bag record`` that apply here."""
    parser.add_argument("topics_positional", nargs="*", metavar="TOPIC", help="topics to record")
    parser.add_argument("--topics", nargs="+", default=[], metavar="TOPIC",
                        help="topics to record (same as the positional list)")
    parser.add_argument("-a", "--all", action="store_true", help="record every topic")
    parser.add_argument("-e", "--regex", type=pattern,
                        help="record topics whose full name matches")
    parser.add_argument("-x", "--exclude", type=pattern,
                        help="never record topics whose full name matches")
    parser.add_argument("-o", "--output", help="bag directory (default rosbag2_<date>-<time>)")
    parser.add_argument("--compression", choices=["none", "zstd"], default="none",
                        help="MCAP chunk compression")
    parser.add_argument("-d", "--max-duration", "--max-bag-duration", default=0.0,
                        type=number(0.0, unit="s", meaning="0 = one file"),
                        dest="max_duration", metavar="S",
                        help="start a new .mcap file every S seconds of recording")
    parser.add_argument("-b", "--max-bag-size", default=0, metavar="BYTES",
                        type=number(0, kind=int, unit="bytes", meaning="0 = one file"),
                        help="start a new .mcap file beyond this size")
    parser.add_argument("--duration", default=0.0, metavar="S",
                        type=number(0.0, unit="s", meaning="0 = until stopped"),
                        help="stop recording S seconds after the first topic is subscribed, "
                        f"or after S (at least {DISCOVERY_WAIT_S:g}) seconds if none appears "
                        "(default: until Ctrl-C / SIGTERM)")
    parser.add_argument("--chunk-size", default=1 << 20, metavar="BYTES",
                        type=number(1, kind=int, unit="bytes"),
                        help="MCAP chunk size")
    parser.add_argument("--flush-interval", default=1.0, metavar="S",
                        type=number(0.0, unit="s", meaning="0 = after every message"),
                        help="longest time a message waits in memory before reaching the file")
    parser.add_argument("--queue-depth", default=1000, type=number(1, kind=int),
                        help="subscription history depth")
    parser.add_argument("--repeat-transient-local", nargs="+", default=[],
                        metavar="TOPIC[=N]", type=repeat_entry,
                        help="start each new file of a split bag with the topic's last N "
                             "messages (default 1), as rosbag2 0.33 does")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="log time from /clock (messages before the first /clock are "
                             "written at its time)")


def repeat_entry(text: str) -> tuple[str, int]:
    """``TOPIC`` or ``TOPIC=N`` of ``--repeat-transient-local``: (absolute topic name, N)."""
    name, _, depth = text.partition("=")
    if not name:
        raise argparse.ArgumentTypeError(f"{text!r}: no topic name")
    if not depth:
        count = 1
    elif depth.isdigit() and int(depth) > 0:
        count = int(depth)
    else:
        raise argparse.ArgumentTypeError(
            f"{text!r}: N must be a whole number of messages >= 1, got {depth!r}")
    return (name if name.startswith("/") else "/" + name), count


def run(args: argparse.Namespace) -> int:
    """Record until SIGINT/SIGTERM (or ``--duration``); returns the exit code."""
    from rotor_sim.bag.errors import BagError
    from rotor_sim.bag.writer import BagWriter
    from rotor_sim.nodes.recorder import RecorderNode, TopicSelection

    topics = [*args.topics_positional, *args.topics]
    if not (topics or args.all or args.regex):
        print("rotor-sim record: give topics, --regex R or --all", file=sys.stderr)
        return 2
    output = args.output or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    started = time.monotonic()
    with ros_session(args.ros_args) as (executor, stop):  # bad ROS arguments: no bag made
        try:
            writer = BagWriter(
                output,
                compression=None if args.compression == "none" else args.compression,
                chunk_size=args.chunk_size,
                flush_interval_s=args.flush_interval,
                max_bag_size_bytes=args.max_bag_size,
                max_bag_duration_s=args.max_duration,
            )
            selection = TopicSelection(topics, args.regex, args.all, args.exclude)
        except (BagError, ValueError) as exc:
            print(f"rotor-sim record: {exc}", file=sys.stderr)
            return 1
        repeated = dict(args.repeat_transient_local)
        unselected = [name for name in repeated if not selection(name)]
        if unselected:
            print("rotor-sim record: warning: --repeat-transient-local names topics not "
                  "recorded: " + ", ".join(unselected), file=sys.stderr)
        node = None
        print(f"Recording to {writer.path}", flush=True)
        try:
            node = RecorderNode(writer, selection, queue_depth=args.queue_depth,
                                use_sim_time=args.use_sim_time,
                                repeat_on_split=repeated)
            executor.add_node(node)
            # --duration counts from the first topic subscribed (discovery can take seconds
            # under load); with none by DISCOVERY_WAIT_S (or the duration) it stops
            spin_until_stopped(executor, stop, lambda: args.duration > 0 and time.monotonic()
                               >= (node.subscribed_at + args.duration
                                   if node.subscribed_at is not None
                                   else started + max(args.duration, DISCOVERY_WAIT_S)))
        finally:
            unclocked = node.release_held() if node else 0
            metadata = writer.close()
            received = dict(node.received) if node else {}
            lost = sum(node.lost.values()) if node else 0
            if node:
                node.destroy_node()
    for name, count in received.items():
        print(f"  {name}: {count} messages")
    if unclocked:
        print(f"rotor-sim record: warning: no /clock received: {unclocked} messages written at "
              "their receive time", file=sys.stderr)
    never = sorted((selection.topics | (set(repeated) - set(unselected))) - set(received))
    if never:
        print("rotor-sim record: warning: no publisher ever appeared on "
              + ", ".join(never) + " (not recorded)", file=sys.stderr)
    print(f"Recorded {metadata.message_count} messages to {writer.path}"
          + (f" ({lost} reported lost by the middleware)" if lost else ""), flush=True)
    return 0
