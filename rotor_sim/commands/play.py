"""``rotor-sim play BAG``: replay a bag directory or ``.mcap`` file, like ``ros2 bag play``."""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from rotor_sim.commands.common import number, pattern


def _remap(text: str) -> tuple[str, str]:
    """``OLD:=NEW`` of ``--remap``: (old, new) absolute topic names, NEW a valid one."""
    from rclpy.exceptions import NameValidationException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    old, sep, new = text.partition(":=")
    if not sep or not old or not new:
        raise argparse.ArgumentTypeError(f"remap {text!r} is not of the form old:=new")
    new = "/" + new.lstrip("/")
    try:
        validate_full_topic_name(new)
    except NameValidationException as error:
        reason = str(error).splitlines()[0].removeprefix("Invalid topic name: ")
        raise argparse.ArgumentTypeError(f"remap {text!r}: {new} is not a topic name "
                                         f"({reason})") from None
    return ("/" + old.lstrip("/"), new)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``ros2 bag play`` options users rely on."""
    parser.add_argument("bag", help="bag directory or .mcap file")
    parser.add_argument("-r", "--rate", type=number(0.0, low_open=True), default=1.0,
                        help="playback speed factor")
    parser.add_argument("-l", "--loop", action="store_true", help="repeat until Ctrl-C")
    parser.add_argument("--start-offset", type=number(0.0, unit="s"), default=0.0, metavar="S",
                        help="start S seconds into the bag")
    parser.add_argument("--playback-duration", default=0.0, metavar="S",
                        type=number(0.0, unit="s", meaning="0 = the whole bag"),
                        help="play only S seconds of bag time")
    parser.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                        help="play only these topics")
    parser.add_argument("--exclude", "--exclude-topics", nargs="+", default=[], metavar="TOPIC",
                        type=pattern,
                        dest="exclude", help="leave these topics (names or regexes) out")
    parser.add_argument("--remap", "-m", nargs="+", type=_remap, default=[], metavar="OLD:=NEW",
                        help="publish topic OLD as NEW")
    parser.add_argument("--clock", nargs="?", const=40.0, default=0.0, metavar="HZ",
                        type=number(0.0, unit="Hz", meaning="0 = no /clock"),
                        help="publish /clock at HZ (default 40 Hz when given without a value)")
    parser.add_argument("-p", "--start-paused", action="store_true",
                        help="start paused (resume with space or the ~/resume service)")
    parser.add_argument("-d", "--delay", type=number(0.0, unit="s"), default=0.0, metavar="S",
                        help="wait S seconds (for subscribers to connect) before playing")


def run(args: argparse.Namespace) -> int:
    """Play; 0 on success, 1 when the bag or a topic's type is unusable."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from rotor_sim.bag.errors import BagError
    from rotor_sim.bag.reader import BagReader
    from rotor_sim.nodes.player import PlayerNode, PlayOptions, keyboard_control

    options = PlayOptions(
        rate=args.rate, loop=args.loop, start_offset_s=args.start_offset,
        playback_duration_s=args.playback_duration,
        topics=["/" + t.lstrip("/") for t in args.topics] if args.topics else None,
        exclude=args.exclude, remap=dict(args.remap), clock_hz=args.clock,
        start_paused=args.start_paused, delay_s=args.delay,
    )
    try:
        reader = BagReader(args.bag, strict=False)
    except BagError as exc:
        print(f"rotor-sim play: {exc}", file=sys.stderr)
        return 1
    for problem in reader.problems:
        print(f"rotor-sim play: warning: {problem}", file=sys.stderr)
    warned = len(reader.problems)
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = PlayerNode(reader, options)
    except (BagError, ValueError) as exc:
        rclpy.try_shutdown()
        print(f"rotor-sim play: {exc}", file=sys.stderr)
        return 1
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: node.stop())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    if sys.stdin.isatty():
        threading.Thread(target=keyboard_control, args=(node.clock, node.stop_event),
                         daemon=True).start()
    try:
        sent = node.play()
    finally:
        executor.shutdown(timeout_sec=2.0)
        spinner.join(timeout=2.0)
        node.destroy_node()
        rclpy.try_shutdown()
    for problem in reader.problems[warned:]:  # found while playing: chunks skipped
        print(f"rotor-sim play: warning: {problem}", file=sys.stderr)
    print(f"Played {sent} messages from {args.bag}", flush=True)
    return 0
