"""``rotor-sim analyze BAG_DIR``: a recorded bag read with its rate, speed and geometry.

The bag is written as ``rotor-sim record`` writes one (rotor_sim.bag.BagWriter, messages
serialised by rclpy) on the topics of DESIGN.md §3: accel sample tables of 1024 samples at
25.6 kHz, the latched accel/info, joint_states and once_per_rev.
"""

import json
import math
import os

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState, TimeReference

from rotor_sim.bag import BagWriter
from rotor_sim.bag.reader import scan_mcap
from rotor_sim.bag.recording import _gapless, _pair_rate
from rotor_sim.cli import main
from rotor_sim.dsp.io import load_recording
from rotor_sim.model.kinematics import bearing_frequencies
from rotor_sim.nodes import sample_table

from .conftest import impacts

FS = 25_600.0
BATCH = 1024
AXLE_HZ = 20.0
T0_S = 100.0
NS = "/axle_box_left/"


def write_bag(path, signal, geometry, info=True, joints=True, load_channel=None, lost=(),
              twice=()):
    """Tables of ``signal`` (samples, 3) plus a tachometer column of zeros, and the speed;
    the tables numbered in ``lost`` left out, those in ``twice`` written twice."""
    table = np.column_stack([signal, np.zeros(len(signal))]).astype(np.float32)
    with BagWriter(path) as writer:
        writer.add_topic(NS + "accel", "sensor_msgs/msg/PointCloud2")
        if info:
            writer.add_topic(NS + "accel/info", "diagnostic_msgs/msg/DiagnosticStatus")
            values = {
                "sample_rate_hz": f"{FS:g}",
                "channels": "ax,ay,az,tacho",
                "bearing.rollers": str(geometry.rollers),
                "bearing.roller_diameter": str(geometry.roller_diameter),
                "bearing.pitch_diameter": str(geometry.pitch_diameter),
                "bearing.contact_angle": "0",
                "gear.pinion_teeth": "14",
                "gear.gear_teeth": "63",
                **({"load_channel": load_channel} if load_channel else {}),
            }
            status = DiagnosticStatus(
                name="accel", values=[KeyValue(key=k, value=v) for k, v in values.items()]
            )
            writer.write(NS + "accel/info", serialize_message(status), int(T0_S * 1e9))
        writer.add_topic(
            NS + ("joint_states" if joints else "once_per_rev"),
            "sensor_msgs/msg/JointState" if joints else "sensor_msgs/msg/TimeReference",
        )
        for start in range(0, len(table), BATCH):
            t0 = T0_S + start / FS
            log_ns = int((t0 + BATCH / FS) * 1e9)
            msg = sample_table.pack(table[start : start + BATCH], t0, "axle_box_left_accel")
            for _ in range((start // BATCH not in lost) + (start // BATCH in twice)):
                writer.write(NS + "accel", serialize_message(msg), log_ns)
            if joints:
                state = JointState(
                    name=["pinion", "axle"],
                    position=[0.0, 0.0],
                    velocity=[2 * math.pi * AXLE_HZ * 4.5, 2 * math.pi * AXLE_HZ],
                    effort=[0.0, 0.0],
                )
                state.header.stamp = sample_table.seconds_to_stamp(t0)
                writer.write(NS + "joint_states", serialize_message(state), log_ns)
        if not joints:
            for k in range(int(len(table) / FS * AXLE_HZ) + 1):
                pulse = TimeReference(source="axle")
                pulse.time_ref = sample_table.seconds_to_stamp(T0_S + k / AXLE_HZ)
                writer.write(NS + "once_per_rev", serialize_message(pulse), int(T0_S * 1e9) + k)


def test_bearings_are_judged_on_the_load_channel_the_bag_names(tmp_path, capsys, rng, nj2232):
    # Impacts on ax only: a bag announcing load_channel az is judged on az (nothing found),
    # one announcing ax finds the outer race, and --bearing-channel overrides the bag.
    n = int(3 * FS)
    hits = impacts(n, FS, bearing_frequencies(nj2232, AXLE_HZ).bpfo, 4000.0, 3.0, rng)
    signal = rng.standard_normal((n, 3)) + np.outer(hits, [1.0, 0.0, 0.0])
    verdicts = {}
    for name, options in (("az", []), ("ax", []), ("az", ["--bearing-channel", "ax"]),
                          ("az", ["--bearing-channel", "0"])):
        bag = tmp_path / f"{name}{'_'.join(options)}"
        write_bag(bag, signal, nj2232, load_channel=name)
        assert main(["analyze", str(bag), "--json", *options]) == 0
        out = json.loads(capsys.readouterr().out)
        verdicts[(name, *options[1:])] = out["verdict"]
        # the channel judged, by its name as the node's KeyValues give it (it was missing)
        outer = next(f for f in out["findings"] if f["component"] == "bearing_outer_race")
        assert outer["channel_name"] == ("ax" if options or name == "ax" else "az")
    assert verdicts == {("az",): [], ("ax",): ["bearing_outer_race"],
                        ("az", "ax"): ["bearing_outer_race"], ("az", "0"): ["bearing_outer_race"]}


@pytest.fixture
def outer_race_signal(rng, nj2232):
    """3 s, 3 channels: noise plus a 4 kHz resonance struck at BPFO (conftest.impacts)."""
    n = int(3 * FS)
    bpfo = bearing_frequencies(nj2232, AXLE_HZ).bpfo
    hits = impacts(n, FS, bpfo, 4000.0, 3.0, rng)
    return rng.standard_normal((n, 3)) + np.outer(hits, [1.0, 0.3, 0.6])


def test_analyze_reads_rate_speed_and_geometry_from_the_bag(
    tmp_path, capsys, outer_race_signal, nj2232
):
    bag = tmp_path / "run"
    write_bag(bag, outer_race_signal, nj2232)
    assert main(["analyze", str(bag), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fs_hz"] == FS
    assert out["shaft_hz"] == pytest.approx(AXLE_HZ)
    assert out["verdict"] == ["bearing_outer_race"]
    outer = next(f for f in out["findings"] if f["component"] == "bearing_outer_race")
    assert outer["expected_hz"] == pytest.approx(bearing_frequencies(nj2232, AXLE_HZ).bpfo, 1e-3)
    assert {f["component"] for f in out["findings"]} >= {"gear", "bearing_cage"}


def test_without_info_fs_comes_from_the_stamps_and_speed_from_the_pulses(tmp_path, rng):
    bag = tmp_path / "bare"
    signal = rng.standard_normal((20 * BATCH, 3))
    write_bag(bag, signal, None, info=False, joints=False)
    rec = load_recording(bag)
    assert rec.fs == pytest.approx(FS)
    assert rec.shaft_hz == pytest.approx(AXLE_HZ)
    assert rec.signal.shape == (20 * BATCH, 3)
    assert rec.signal == pytest.approx(signal.astype(np.float32))
    assert rec.bearing is None and rec.gear is None
    assert rec.metadata["topic"] == NS + "accel"


def test_the_bag_of_a_killed_recorder_is_analysed_as_far_as_readable_with_a_warning(
    tmp_path, capsys, outer_race_signal, nj2232
):
    # What kill -9 of the recorder leaves (tests/bag/test_record.py): no metadata.yaml and the
    # file cut short; here inside its second chunk (of 1 MB, some 2.4 s of tables).
    bag = tmp_path / "killed"
    write_bag(bag, outer_race_signal, nj2232)
    (bag / "metadata.yaml").unlink()
    mcap_file = bag / "killed_0.mcap"
    os.truncate(mcap_file, mcap_file.stat().st_size - 100_000)
    readable = scan_mcap(mcap_file).topics[NS + "accel"].message_count
    assert 0 < readable < len(outer_race_signal) // BATCH

    assert main(["analyze", str(bag), "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["fs_hz"] == FS
    truncated = [line for line in captured.err.splitlines() if "truncated or corrupt" in line]
    assert len(truncated) == 1
    assert truncated[0].startswith(f"rotor-sim analyze: warning: {mcap_file}: ")
    assert "`rotor-sim bag reindex`" in truncated[0]
    assert load_recording(bag).signal.shape[0] == readable * BATCH


def test_a_gap_in_the_tables_is_not_joined_over_the_longest_gapless_stretch_is_analysed(
    tmp_path, capsys, rng, nj2232
):
    # Tables 8 and 9 of 30 lost (a damaged chunk skipped, or a recorder that fell behind),
    # table 20 recorded twice: joined, the samples after the gap sat 2 tables early against
    # the speed and the pulses, and without accel/info the rate from the stamps' span came
    # out 2/29 low.
    signal = rng.standard_normal((30 * BATCH, 3))
    for info in (True, False):
        bag = tmp_path / f"gap_{info}"
        write_bag(bag, signal, nj2232, info=info, joints=info, lost=(8, 9), twice=(20,))
        rec = load_recording(bag)
        assert rec.fs == pytest.approx(FS, rel=1e-9)
        assert rec.signal == pytest.approx(signal[10 * BATCH :].astype(np.float32))
        assert rec.shaft_hz == pytest.approx(AXLE_HZ)
        assert rec.warnings == (
            "1 accel table(s) with the stamp of an earlier one dropped",
            "1 break(s) in the accel tables' stamps (the first +0.080 s at 0.400 s into the "
            "recording: tables lost or a damaged chunk skipped); analysed the longest "
            "gapless stretch, 0.400 to 1.200 s (0.800 of 1.120 s of samples)")
    assert main(["analyze", str(bag), "--bearing", "rollers=17,roller_diameter=0.034,"
                 "pitch_diameter=0.225", "--json"]) == 0
    captured = capsys.readouterr()
    assert "warning: 1 break(s) in the accel tables' stamps" in captured.err
    out = json.loads(captured.out)  # a script reading the JSON sees what was left out
    assert out["warnings"] == list(rec.warnings) and out["seconds"] == pytest.approx(0.8)


def test_the_rate_without_info_comes_from_the_gapless_pairs_of_tables():
    # A review: with 3 tables, the last 4 tables late, the median of the pairs' rates
    # averaged a gapless pair with the gapped one (16 000 Hz for 25 600), every pair then
    # looked gapped, and the recording came out without a rate.
    table = np.zeros((BATCH, 3), dtype=np.float32)
    period = BATCH / FS
    for stamps, breaks in (([0, 1, 5], 1), ([0, 1, 4, 5, 9], 2)):  # in tables' periods
        tables = [(T0_S + s * period, table, ("ax", "ay", "az")) for s in stamps]
        assert _pair_rate(tables) == pytest.approx(FS, rel=1e-9)
        kept, warning = _gapless(tables, FS)
        assert kept == tables[:2] and warning.startswith(
            f"{breaks} break(s) in the accel tables' stamps (the first +")
    # a second run stamped from a clock set back: the longest run of the two is kept
    runs = [(T0_S + k * period, table, ("ax",)) for k in (*range(5), *range(-20, -10))]
    kept, warning = _gapless(runs, FS)
    assert kept == runs[5:] and "a step back in time: another run" in warning


def test_a_bag_whose_data_file_is_missing_says_so(tmp_path, capsys, rng, nj2232):
    # It said only "no messages on /axle_box_left/accel".
    bag = tmp_path / "gone"
    write_bag(bag, rng.standard_normal((4 * BATCH, 3)), nj2232)
    (bag / "gone_0.mcap").unlink()
    assert main(["analyze", str(bag)]) == 1
    assert capsys.readouterr().err.strip().endswith(
        f"no accelerometer topic (sensor_msgs/msg/PointCloud2); topics: none; "
        f"{bag / 'gone_0.mcap'}: listed in metadata.yaml but missing")
