"""The process supervisor (rotor_sim.supervisor) and ``rotor-sim up``: children start with the
shared environment, their lines come back prefixed, SIGINT stops them all with exit code 0 and
leaves no process behind, and a child that dies on its own is reported and the others stopped.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from rotor_sim.supervisor import Child, Supervisor, child_environment

STOP_DOMAIN_ID = 160
CRASH_DOMAIN_ID = 161
UP_DOMAIN_ID = 162
KILL_DOMAIN_ID = 163
ESCALATE_DOMAIN_ID = 164


def env(domain_id: int) -> dict[str, str]:
    base = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    return child_environment({**base, "ROS_DOMAIN_ID": str(domain_id)})


def running_with(token: str, settle_s: float = 5.0) -> list[int]:
    """Pids of processes whose command line contains ``token`` (orphans, if any), after
    giving exiting processes up to ``settle_s`` to leave /proc (a loaded CI machine)."""
    deadline = time.monotonic() + settle_s
    while True:
        pids = _matching(token)
        if not pids or time.monotonic() > deadline:
            return pids
        time.sleep(0.1)


def _matching(token: str) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            state = next(line for line in (entry / "status").read_text().splitlines()
                         if line.startswith("State:"))
        except (OSError, StopIteration):
            continue
        if token in cmdline and "zombie" not in state:
            pids.append(int(entry.name))
    return pids


def test_environment_defaults_to_loopback_and_keeps_what_the_user_set():
    assert child_environment({"ROS_DOMAIN_ID": "7"})["ROS_AUTOMATIC_DISCOVERY_RANGE"] == \
        "LOCALHOST"
    mine = child_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_DOMAIN_ID": "7"})
    assert mine["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert mine["ROS_DOMAIN_ID"] == "7"


def test_children_run_until_stopped_then_exit_cleanly_with_no_orphans(tmp_path):
    bag = tmp_path / "supervised_bag"
    lines: list[tuple[str, str]] = []
    # ready once its node is made (the SIGINT handler is set by then): the node took 3-5 s
    # to import and start on the 2026-12-17 machine, and a stop before it exits 130
    children = [Child("diagnostics", ["diagnostics"], ready=r"\]: diagnosing /"),
                Child("recorder", ["record", "-o", str(bag), "/diagnostics"],
                      ready=r"^Recording to ")]
    with Supervisor(children, on_line=lambda n, l: lines.append((n, l)),
                    env=env(STOP_DOMAIN_ID), handle_signals=False) as supervisor:
        for process in supervisor.processes.values():
            assert os.getpgid(process.pid) == process.pid  # own session: no terminal Ctrl-C
        deadline = time.monotonic() + 3.0
        assert supervisor.wait(until=lambda: time.monotonic() > deadline) == {}
        assert supervisor.exited() == {}
        pids = [p.pid for p in supervisor.processes.values()]
        codes = supervisor.stop()
    assert codes == {"diagnostics": 0, "recorder": 0}
    assert ("recorder", f"Recording to {bag}") in lines
    assert any(n == "recorder" and l.startswith("Recorded ") for n, l in lines)
    for pid in pids:
        try:
            os.kill(pid, 0)
            raise AssertionError(f"child {pid} still exists")
        except ProcessLookupError:
            pass
    assert running_with(str(bag)) == []
    assert (bag / "metadata.yaml").is_file()  # the recorder closed its bag on SIGINT


def test_a_child_that_dies_is_reported_and_the_others_are_stopped(tmp_path):
    children = [Child("diagnostics", ["diagnostics", "--namespace", "crash_test"]),
                Child("simulator", ["simulator", "--scenario", "no_such_scenario"])]
    lines: list[tuple[str, str]] = []
    with Supervisor(children, on_line=lambda n, l: lines.append((n, l)),
                    env=env(CRASH_DOMAIN_ID), handle_signals=False) as supervisor:
        failed = supervisor.wait()
        codes = supervisor.stop()
    assert failed == {"simulator": 2}
    # Stopped cleanly: 0 once its node spins, 130 when the SIGINT came while it was still
    # importing (rotor_sim.cli.main); a traceback or a signal death would be another code.
    assert codes["diagnostics"] in (0, 130)
    assert any(n == "simulator" and "no_such_scenario" in l for n, l in lines), lines
    assert running_with("crash_test") == []


def test_up_runs_the_nodes_until_ctrl_c_and_records(tmp_path):
    bag = tmp_path / "up_bag"
    process = subprocess.Popen(
        [sys.executable, "-m", "rotor_sim.cli", "up", "--record", str(bag)],
        env=env(UP_DOMAIN_ID), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    output = []
    try:
        for line in process.stdout:
            output.append(line)
            if "Subscribed to topic '/axle_box_left/accel'" in line:
                break
        time.sleep(2.0)
        process.send_signal(signal.SIGINT)
        rest, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    text = "".join(output) + rest
    assert process.returncode == 0, text
    assert "[simulator]" in text and "[recorder]" in text and "[diagnostics]" in text
    assert "stopped (diagnostics 0, recorder 0, simulator 0)" in text, text
    assert running_with(str(bag)) == []
    from rotor_sim.bag import BagReader

    with BagReader(bag) as reader:
        assert reader.topics["/axle_box_left/accel"].message_count > 10
    # The simulator waited for the recorder and the diagnostics: the bag starts with the
    # first table, which the ground truth (published with it) is stamped like.
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2

    with BagReader(bag) as reader:
        first = {}
        for record in reader.messages():
            if record.topic in ("/axle_box_left/accel", "/axle_box_left/ground_truth/faults") \
                    and record.topic not in first:
                kind = PointCloud2 if record.topic.endswith("accel") else DiagnosticArray
                first[record.topic] = deserialize_message(record.data, kind).header.stamp
    assert first["/axle_box_left/accel"] == first["/axle_box_left/ground_truth/faults"]
    assert "starting without" not in text


def children_of(pid: int) -> list[int]:
    """Pids whose parent is ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = next(line for line in (Path("/proc") / str(pid) / "status").read_text()
                     .splitlines() if line.startswith("State:"))
    except (OSError, StopIteration):
        return False
    return "zombie" not in state


def test_children_do_not_outlive_a_killed_supervisor(tmp_path):
    bag = tmp_path / "orphan_bag"
    process = subprocess.Popen(
        [sys.executable, "-m", "rotor_sim.cli", "up", "--record", str(bag)],
        env=env(KILL_DOMAIN_ID), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in process.stdout:
            if "Subscribed to topic '/axle_box_left/accel'" in line:  # all nodes up
                break
        children = children_of(process.pid)
        assert len(children) == 3
        process.kill()  # SIGKILL: the supervisor cannot stop anything itself
        process.wait(timeout=10)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and any(alive(pid) for pid in children):
            time.sleep(0.1)
    finally:
        if process.poll() is None:
            process.kill()
    assert not [pid for pid in children if alive(pid)]


def test_a_child_that_ignores_sigint_and_sigterm_is_killed(tmp_path):
    lines: list[tuple[str, str]] = []
    bag = tmp_path / "stuck_bag"
    # Ready once "Recording to" is printed: its SIGINT/SIGTERM handlers are installed by then
    # (a default-action signal would kill even a stopped process).
    child = Child("recorder", ["record", "-o", str(bag), "/diagnostics"], ready=r"^Recording to ")
    with Supervisor([child], on_line=lambda n, l: lines.append((n, l)),
                    env=env(ESCALATE_DOMAIN_ID), stop_timeout_s=0.5,
                    handle_signals=False) as supervisor:
        process = supervisor.processes["recorder"]
        os.kill(process.pid, signal.SIGSTOP)  # a hung child: SIGINT and SIGTERM stay pending
        codes = supervisor.stop()
    assert codes == {"recorder": -signal.SIGKILL}
    notes = [line for name, line in lines if name == "supervisor"]
    assert len(notes) == 2 and notes[0].endswith("sending SIGTERM") and \
        notes[1].endswith("sending SIGKILL"), notes
    assert running_with(str(bag)) == []


def test_an_interrupt_before_a_command_handles_signals_exits_130(monkeypatch):
    # A supervisor's SIGINT can land while a child is still importing: no traceback then.
    from rotor_sim import cli
    from rotor_sim.commands import modal

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(modal, "run", interrupted)
    assert cli.main(["modal"]) == 130


def test_up_refuses_a_scenario_the_simulator_would_before_any_node_starts(capsys,
                                                                          monkeypatch):
    # A user review: `up --scenario innerrace` printed "diagnostics, simulator running",
    # then the simulator exited 2 and up 1. As demo does, it is refused first, in one line.
    from rotor_sim import cli, supervisor

    def no_nodes(*args, **kwargs):
        raise AssertionError("a node was started")

    monkeypatch.setattr(supervisor, "Supervisor", no_nodes)
    assert cli.main(["up", "--scenario", "innerrace"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scenario innerrace" in err and "inner_race" in err
