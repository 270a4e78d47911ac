"""``rotor-sim demo`` end to end with a short run: the real simulator, diagnostics and recorder
processes; the bag opens in the independent ``rosbags`` reader with every accelerometer table
of the run (3 s at 25.6 kHz in tables of 1024 samples: 75, gapless), logged on the demo's
simulated clock; the verdict names bearing_outer_race and matches the ground truth, and the
plots are written beside the bag.
"""

import os
import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from rotor_sim.cli import main
from rotor_sim.commands import demo
from rotor_sim.supervisor import child_environment

DOMAIN_ID = 170
REFUSED_DOMAIN_ID = 65  # the tests of refused options: nodes started by mistake stay apart
DURATION_S = 3.0
FS_HZ, SAMPLES = 25600.0, 1024  # config/simulator.yaml


def test_demo_records_judges_and_plots_an_outer_race_spall(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "rotor_sim.cli", "demo", "--duration", str(DURATION_S),
         "--out", str(tmp_path), "--campbell-steps", "5"],
        # an empty compile cache: the engine compiles as on a fresh clone's first run
        env=child_environment({**os.environ, "ROS_DOMAIN_ID": str(DOMAIN_ID),
                               "NUMBA_CACHE_DIR": str(tmp_path / "numba_cache")}),
        capture_output=True, text=True, timeout=150)
    print(result.stdout, result.stderr)
    assert result.returncode == 0, result.stderr
    verdict = next(line for line in result.stdout.splitlines()
                   if line.strip().startswith("bearing_outer_race"))
    assert verdict.split()[1] in ("WARN", "ERROR") and verdict.split()[2] == "yes"
    cage = next(line for line in result.stdout.splitlines()
                if line.strip().startswith("bearing_cage"))  # 1 s windows cannot judge it
    assert "not judged" in cage and "neither healthy nor faulty" in cage, cage
    assert "found: bearing_outer_race; injected: bearing_outer_race -> MATCHES" in result.stdout
    whole = next(line for line in result.stdout.splitlines()
                 if line.startswith("whole recording"))
    assert whole.endswith("found: bearing_outer_race; injected: bearing_outer_race -> "
                          "MATCHES the ground truth"), whole
    bags = [p for p in tmp_path.iterdir() if p.is_dir() and p.name != "numba_cache"]
    assert len(bags) == 1
    bag = bags[0]
    assert f"bag: {bag}" in result.stdout
    for suffix in ("_time.png", "_spectra.png", "_campbell.png"):
        plot = tmp_path / f"{bag.name}{suffix}"
        assert plot.stat().st_size > 10_000, plot

    with AnyReader([bag]) as reader:
        accel = [c for c in reader.connections if c.topic == "/axle_box_left/accel"]
        stamps, log_times, widths = [], [], []
        for connection, log_time_ns, raw in reader.messages(connections=accel):
            msg = reader.deserialize(raw, connection.msgtype)
            stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
            log_times.append(log_time_ns * 1e-9)
            widths.append(msg.width)
        topics = {c.topic for c in reader.connections}
        first_log_s = min(t for _, t, _ in reader.messages()) * 1e-9
    assert len(stamps) == round(DURATION_S * FS_HZ / SAMPLES)
    # The clock waits for the simulator's engine (its accel/info): a fresh clone's first
    # run, compiling it, had put 4.6-16.5 s of /clock before the first table (a review)
    assert log_times[0] - first_log_s < 0.5, (first_log_s, log_times[0])
    assert set(widths) == {SAMPLES}
    np.testing.assert_allclose(np.diff(stamps), SAMPLES / FS_HZ, atol=1e-6)
    # logged on the demo's /clock, not wall time: a table goes out once the clock passed its
    # end, and the clock runs at most 4.5 tables ahead of the simulator (demo.LEAD_TABLES) and
    # 2 s ahead of the verdicts (demo.MAX_LEAD_S)
    lag = np.array(log_times) - np.array(stamps)
    assert lag.min() > 0 and lag.max() < 2.0 + 4.5 * SAMPLES / FS_HZ, (lag.min(), lag.max())
    assert {"/diagnostics", "/axle_box_left/ground_truth/faults", "/axle_box_left/accel/info",
            "/axle_box_left/joint_states"} <= topics


@pytest.fixture
def refused(tmp_path, capsys, monkeypatch):
    """``rotor-sim demo`` with extra options into ``tmp_path``, which must exit 2 with one
    line before anything starts; returns that line."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(REFUSED_DOMAIN_ID))

    def run(*extra: str) -> str:
        before = set(tmp_path.iterdir())
        assert main(["demo", "--out", str(tmp_path), *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert set(tmp_path.iterdir()) == before  # no log, no bag
        return err

    return run


@pytest.mark.parametrize("speedup", ["-1", "nan", "inf"])
def test_a_negative_or_non_finite_speedup_is_refused(refused, speedup):
    assert f"--speedup: allowed 0 (as fast as possible) or more, got {speedup}" in \
        refused("--speedup", speedup)


def test_an_out_that_cannot_hold_the_bag_is_refused(refused, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("")
    assert f"--out {afile}: cannot write the bag there (a file, not a directory)" in \
        refused("--out", str(afile))
    assert f"--out {afile / 'sub'}: cannot write the bag there (Not a directory)" in \
        refused("--out", str(afile / "sub"))
    assert "--out /proc/xx: cannot write the bag there (No such file or directory)" in \
        refused("--out", "/proc/xx")


def test_a_scenario_the_simulator_refuses_is_refused_before_the_nodes_start(refused, tmp_path):
    scenario = tmp_path / "s.yaml"  # valid fields, but too slow a contact for the engine
    scenario.write_text("/**:\n  ros__parameters:\n    scenario:\n      name: s\n"
                        "      engine: {dynamic_cutoff_hz: 150.0}\n")
    err = refused("--fault", str(scenario))
    assert f"rotor-sim demo: --fault {scenario}: engine: internal rate 51200 Hz" in err


def test_a_node_that_stops_on_its_own_shows_its_last_lines(tmp_path, capsys, monkeypatch):
    def fail(args, bag, log):
        for i in range(demo.TAIL_LINES + 2):
            log("simulator", f"line {i}")
        log("recorder", "Recording to somewhere")
        raise demo.DemoError("node(s) stopped on their own: simulator (exit code 2)",
                             ("simulator",))

    monkeypatch.setattr(demo, "record_run", fail)
    assert main(["demo", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    shown = [f"  line {i}" for i in range(2, demo.TAIL_LINES + 2)]
    assert err.splitlines()[-demo.TAIL_LINES - 1:] == ["last lines of simulator:", *shown]
    assert "line 1\n" not in err and "Recording to" not in err


def test_the_whole_recording_finds_an_inner_race_spall(tmp_path):
    # The seed's 1 mm inner race spall at the default 61.7 km/h (README's `--fault
    # inner_race`), read whole as `rotor-sim analyze` reads the demo's bag: that decides the
    # demo's exit code. (The live node's single 1 s windows at 13 dB, until 2026-12-17,
    # never raised it: a review's runs ended "does NOT match".)
    from rotor_sim.commands.analyze import analyse_recording
    from rotor_sim.dsp.findings import INNER, verdict
    from rotor_sim.dsp.io import load_recording

    path = tmp_path / "inner.npz"
    assert main(["simulate", "--scenario", "inner_race", "--duration", "20", "--out",
                 str(path), "--quiet"]) == 0
    analysis, config = analyse_recording(load_recording(path))
    assert config.bearing_channels == (2,)  # the load channel, az, as analyze judges it
    found = verdict(analysis.findings)
    truth = {INNER: (2, {}), "bearing_outer_race": (0, {})}
    assert demo.match_line(found, truth) == (
        "found: bearing_inner_race; injected: bearing_inner_race -> MATCHES the ground truth",
        True)


def test_a_demo_whose_live_node_gave_no_verdict_fails(tmp_path, monkeypatch, capsys):
    # The whole recording's verdict may match while the diagnostics node published nothing:
    # that is no working demo (exit 1), as before the recording was judged too.
    import rotor_sim.bag.recording
    from rotor_sim.dsp.io import load_recording

    path = tmp_path / "outer.npz"
    assert main(["simulate", "--scenario", "outer_race", "--duration", "3", "--out",
                 str(path), "--quiet"]) == 0
    truth = {"bearing_outer_race": (2, {})}
    monkeypatch.setattr(demo, "record_run", lambda args, bag, log: ({}, 1.0))
    monkeypatch.setattr(demo, "read_verdicts", lambda bag: ([], truth))
    monkeypatch.setattr(rotor_sim.bag.recording, "load_bag", lambda bag: load_recording(path))
    monkeypatch.setattr(demo, "write_plots", lambda *args: [])
    assert main(["demo", "--out", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "no verdict on /diagnostics in the bag" in out
    assert "injected: bearing_outer_race -> MATCHES" in out  # the recording's, alone
