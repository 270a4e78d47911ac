"""``rotor-sim``'s argument handling shared by the node commands: ``--ros-args``."""

import array
import math
import subprocess
import sys

import pytest

from rotor_sim.cli import parse
from rotor_sim.commands.simulator import holds_text, ros_parameters


def test_ros_args_end_at_a_double_dash_and_the_options_after_it_still_count():
    # A review: everything after --ros-args went to rclpy, so "-- --fast 2" was dropped.
    args = parse(["simulator", "--ros-args", "-p", "speed_kmh:=120.0", "--", "--fast", "2"])
    assert args.ros_args == ["--ros-args", "-p", "speed_kmh:=120.0"]
    assert args.fast == 2.0


def test_bad_ros_args_are_one_line_and_leave_no_bag(tmp_path):
    # They ended in a traceback and left a 38-byte bag that blocked the next run.
    bag = tmp_path / "never"
    done = subprocess.run([sys.executable, "-m", "rotor_sim.cli", "record", "/x", "-o", str(bag),
                           "--ros-args", "-p", "bad"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.splitlines()[-1].startswith(
        "rotor-sim: error: ROS arguments --ros-args -p bad: failed to initialize rcl")
    assert not bag.exists()


def test_a_ros_args_value_is_compared_as_rcl_reads_it():
    # A review: compared through PyYAML, rcl-read values like 1e1 or y were taken for
    # values the node had not taken, and the command refused them.
    for held, text in ((2.0, "2e0"), (10.0, "1e1"), (True, "y"), ("null", "null"),
                       (array.array("d", [1000.0, 2.0]), "[1e3, 2.0]"), (math.inf, ".inf"),
                       (math.nan, ".nan"), (3.0, "3"), ([1, 2, 3], "[1, 2, 3]")):
        assert holds_text(held, text), (held, text)
    for held, text in ((-1.0, "abc"), (1024, "512.0"), (True, "false"), ("a", "b"),
                       ([1.0, 2.0], "[1.0]")):
        assert not holds_text(held, text), (held, text)


def test_ros_args_parameters_apply_to_the_node_they_name():
    # rcl's node-prefixed form (a review: refused as an unknown parameter).
    args = ["--ros-args", "-p", "/ns/sim:speed_kmh:=120.0", "-p", "hop_s:=1.0",
            "--param", "other_node:seed:=3", "-r", "a:=b"]
    assert ros_parameters(args, ("sim", "/ns/sim")) == {"speed_kmh": "120.0", "hop_s": "1.0"}


@pytest.mark.parametrize(("argv", "message"), [
    # a review: --duration -1 and nan recorded until killed, -b -1 split at every message,
    # a bad regex ended in a traceback after the bag's first file was made
    (["record", "-a", "--duration", "nan"],
     "argument --duration: 'nan': expected a number at least 0 s (0 = until stopped)"),
    (["record", "-a", "-b", "-1"], "argument -b/--max-bag-size: '-1': expected a whole "
     "number at least 0 bytes (0 = one file)"),
    (["record", "-a", "--queue-depth", "0"],
     "argument --queue-depth: '0': expected a whole number at least 1"),
    (["record", "-e", "["], "argument -e/--regex: '[' is not a regular expression: "
     "unterminated character set at position 0"),
    # --rate nan and inf ended in tracebacks (the > 0 check let them through)
    (["play", "bag", "--rate", "nan"], "argument -r/--rate: 'nan': expected a number more "
     "than 0"),
    (["play", "bag", "--clock", "-5"],
     "argument --clock: '-5': expected a number at least 0 Hz (0 = no /clock)"),
    (["play", "bag", "--remap", "/a:=1bad/x!"], "argument --remap/-m: remap '/a:=1bad/x!': "
     "/1bad/x! is not a topic name (topic name must not contain characters other than "
     "alphanumerics, '_', or '/':)"),
])
def test_a_bad_option_value_is_refused_naming_the_option_and_its_range(argv, message, capsys,
                                                                        tmp_path):
    with pytest.raises(SystemExit) as stop:
        parse([*argv, *(["-o", str(tmp_path / "bag")] if argv[0] == "record" else [])])
    assert stop.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1] == f"rotor-sim {argv[0]}: error: {message}"
    assert not (tmp_path / "bag").exists()
