"""The ``rotor-sim`` command: one entry point, one module per subcommand.

Each module in ``rotor_sim.commands`` defines ``add_arguments(parser)`` and
``run(args) -> int``; its one-line help is in :data:`SUBCOMMANDS`. Modules are imported only
when their subcommand runs, so ``rotor-sim modal`` never loads rclpy.
"""

import argparse
import importlib
import os
import sys
from types import ModuleType

from rotor_sim.allocator import keep_freed_memory

SUBCOMMANDS: dict[str, str] = {
    "modal": "Natural frequencies, damping and mode classification at one speed.",
    "campbell": "Campbell diagram and critical speeds over a speed range.",
    "simulate": "Run a scenario offline as fast as possible into an .npz.",
    "topic": "Inspect live topics: list, info, echo, hz, bw (like ros2 topic).",
    "bridge": "Foxglove WebSocket server relaying live ROS topics with their ROS 2 schemas.",
    "record": "Record topics into a rosbag2 bag with MCAP storage (like ros2 bag record).",
    "play": "Replay a bag directory or .mcap file (like ros2 bag play).",
    "bag": "Inspect and repair bags: info, reindex (like ros2 bag info / reindex).",
    "analyze": "Diagnose gear, bearing and wheel faults in a recording (bag, .mcap, .npz, .npy,"
    " .csv, .wav).",
    "simulator": "Run the simulator node: accel tables, info, joint states, pulses, ground truth.",
    "diagnostics": "Run the diagnostics node: verdicts per component on /diagnostics.",
    "up": "Start simulator + diagnostics (+ recorder, + Foxglove bridge) live until Ctrl-C.",
    "demo": "Record a faulty run with live diagnostics; print the verdict, plot next to the bag.",
}


def _module(name: str) -> ModuleType:
    return importlib.import_module(f"rotor_sim.commands.{name}")


#: Subcommands that run a node and pass ``--ros-args ...`` (remaps, ``-p`` parameters) to it.
ROS_ARGS_COMMANDS = ("simulator", "diagnostics", "record", "bridge")


def parse(argv: list[str]) -> argparse.Namespace:
    """Parsed arguments; only the chosen subcommand's module is imported. An unknown option
    is reported with that subcommand's usage (argparse would give the top level's).
    Everything from ``--ros-args`` on is kept for rclpy as ``args.ros_args``."""
    ros_args: list[str] = []
    if "--ros-args" in argv:  # up to a "--" (rcl's end of ROS arguments) or the end
        cut = argv.index("--ros-args")
        end = argv.index("--", cut) if "--" in argv[cut:] else len(argv)
        argv, ros_args = argv[:cut] + argv[end + 1:], argv[cut:end]
    parser = argparse.ArgumentParser(prog="rotor-sim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = next((a for a in argv if not a.startswith("-")), None)
    parsers = {}
    for name, help_text in SUBCOMMANDS.items():
        parsers[name] = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            _module(name).add_arguments(parsers[name])
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        parsers[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    if ros_args and args.command not in ROS_ARGS_COMMANDS:
        parsers[args.command].error(f"--ros-args: only {', '.join(ROS_ARGS_COMMANDS)} take them")
    args.ros_args = ros_args
    return args


def main(argv: list[str] | None = None) -> int:
    """Run ``rotor-sim``; returns the process exit code."""
    argv = sys.argv[1:] if argv is None else argv
    keep_freed_memory()
    try:
        args = parse(argv)
        return int(_module(args.command).run(args) or 0)
    except KeyboardInterrupt:  # Ctrl-C (or a supervisor's stop) before a command's own handler
        return 130
    except BrokenPipeError:  # stdout's reader left (`| head`): not worth a traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # Python docs, signal
        return 1


if __name__ == "__main__":
    sys.exit(main())
