"""Bags written by :class:`BagWriter`: rosbag2 layout, independent readers, damage handling.

Expected layout and keys: DESIGN.md §4, checked against rosbag2 Jazzy's sources
(``rosbag2_storage/include/rosbag2_storage/yaml.hpp`` for metadata.yaml,
``rosbag2_storage_mcap/src/mcap_storage.cpp`` for the MCAP records).
"""

from __future__ import annotations

import os
import re

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import PointCloud2

from rotor_sim.bag.errors import BagMetadataError, BagReaderError, BagWriterError, TypeNotFoundError
from rotor_sim.bag.metadata import missing_keys
from rotor_sim.bag.qos import default_qos
from rotor_sim.bag.reader import BagReader, scan_mcap
from rotor_sim.bag.reindex import reindex
from rotor_sim.bag.writer import BagWriter

from .helpers import accel_message, faults_message, joint_state_message, run_rotor_sim

T0 = 1_700_000_000_000_000_000  # receive time of the first message, ns
PERIOD = 40_000_000  # 40 ms: one 1024-sample batch at 25.6 kHz (DESIGN.md §3)
N = 60


def write_sample_bag(path, n=N, repeat_faults=0, **writer_options):
    """accel, joint_states (n each, 40 ms apart) and a latched ground_truth/faults (repeated
    at the start of each split file ``repeat_faults`` times)."""
    sent = {"/accel": [], "/joint_states": [], "/ground_truth/faults": []}
    with BagWriter(path, **writer_options) as writer:
        writer.add_topic("/accel", "sensor_msgs/msg/PointCloud2",
                         offered_qos_profiles=[default_qos()])
        writer.add_topic("/joint_states", "sensor_msgs/msg/JointState",
                         offered_qos_profiles=[default_qos()])
        writer.add_topic("/ground_truth/faults", "diagnostic_msgs/msg/DiagnosticArray",
                         offered_qos_profiles=[default_qos(latched=True)],
                         repeat_on_split=repeat_faults)
        data = serialize_message(faults_message())
        writer.write("/ground_truth/faults", data, T0 - 1, T0 - 2)
        sent["/ground_truth/faults"].append(data)
        for i in range(n):
            for topic, msg in (("/accel", accel_message(i)),
                               ("/joint_states", joint_state_message(i))):
                data = serialize_message(msg)
                writer.write(topic, data, T0 + i * PERIOD, T0 + i * PERIOD - 1000)
                sent[topic].append(data)
    return sent


@pytest.fixture(scope="module")
def sample_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "sample"
    return path, write_sample_bag(path, compression="zstd")


def test_bag_reader_returns_the_written_bytes_and_times(sample_bag):
    path, sent = sample_bag
    with BagReader(path) as reader:
        got = {}
        for msg in reader.messages():
            got.setdefault(msg.topic, []).append(msg)
        assert reader.complete and not reader.problems
    assert {t: [m.data for m in msgs] for t, msgs in got.items()} == sent
    assert [m.log_time_ns for m in got["/accel"]] == [T0 + i * PERIOD for i in range(N)]
    assert [m.publish_time_ns for m in got["/accel"]] == [T0 + i * PERIOD - 1000
                                                          for i in range(N)]


def test_rosbags_and_mcap_readers_decode_identical_payloads(sample_bag):
    path, sent = sample_bag
    store = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(path) as reader:
        assert reader.message_count == 2 * N + 1
        by_rosbags = {}
        for connection, log_time, raw in reader.messages():
            by_rosbags.setdefault(connection.topic, []).append(
                (log_time, store.deserialize_cdr(raw, connection.msgtype)))
    by_mcap = {}
    for mcap_file in sorted(path.glob("*.mcap")):
        with open(mcap_file, "rb") as stream:
            for _, channel, message, decoded in make_reader(
                    stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                by_mcap.setdefault(channel.topic, []).append((message.log_time, decoded))
    assert {t: len(v) for t, v in by_rosbags.items()} == {t: len(v) for t, v in sent.items()}
    for (t_a, a), (t_b, b) in zip(by_rosbags["/accel"], by_mcap["/accel"], strict=True):
        assert t_a == t_b
        assert bytes(a.data) == bytes(b.data)
        assert (a.width, a.header.frame_id, [f.name for f in a.fields]) == \
            (b.width, b.header.frame_id, [f.name for f in b.fields])
    for (_, a), (_, b) in zip(by_rosbags["/joint_states"], by_mcap["/joint_states"],
                              strict=True):
        assert list(a.effort) == list(b.effort) == [0.0, 0.0]
        assert list(a.position) == list(b.position)
    (_, a), = by_rosbags["/ground_truth/faults"]
    (_, b), = by_mcap["/ground_truth/faults"]
    assert [(s.name, s.level, [(v.key, v.value) for v in s.values]) for s in a.status] == \
        [(s.name, s.level, [(v.key, v.value) for v in s.values]) for s in b.status]


def test_metadata_yaml_has_every_key_rosbag2_jazzy_requires(sample_bag):
    # rosbag2_storage/yaml.hpp, convert<BagMetadata>::decode at version 9: these are read with
    # node[key].as<T>() and throw when absent; convert<TopicMetadata>::decode likewise.
    path, _ = sample_bag
    doc = yaml.safe_load((path / "metadata.yaml").read_text())
    info = doc["rosbag2_bagfile_information"]
    for key in ("version", "storage_identifier", "duration", "starting_time", "message_count",
                "topics_with_message_count", "compression_format", "compression_mode",
                "relative_file_paths", "files", "custom_data", "ros_distro"):
        assert key in info, key
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["duration"] == {"nanoseconds": (N - 1) * PERIOD + 1}
    assert info["starting_time"] == {"nanoseconds_since_epoch": T0 - 1}
    assert info["relative_file_paths"] == ["sample_0.mcap"]
    assert set(info["files"][0]) == {"path", "starting_time", "duration", "message_count"}
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert set(meta) == {"name", "type", "serialization_format", "offered_qos_profiles",
                             "type_description_hash"}
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"].startswith("RIHS01_")
        assert isinstance(meta["offered_qos_profiles"], list)  # a YAML list in version 9
        assert meta["offered_qos_profiles"][0]["history"] == "keep_last"  # rmw string names
    faults = next(e for e in info["topics_with_message_count"]
                  if e["topic_metadata"]["name"] == "/ground_truth/faults")
    assert faults["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert missing_keys(doc) == []
    del info["custom_data"], info["topics_with_message_count"][0]["topic_metadata"][
        "type_description_hash"]
    assert missing_keys(doc) == ["custom_data",
                                 "topics_with_message_count[0].topic_metadata."
                                 "type_description_hash"]


def test_mcap_records_are_laid_out_like_rosbag2(sample_bag):
    path, _ = sample_bag
    with open(path / "sample_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert set(schemas) == {"sensor_msgs/msg/PointCloud2", "sensor_msgs/msg/JointState",
                                "diagnostic_msgs/msg/DiagnosticArray"}
        cloud = schemas["sensor_msgs/msg/PointCloud2"]
        assert cloud.encoding == "ros2msg"
        text = cloud.data.decode()
        assert text.startswith("# This message holds a collection of N-dimensional points")
        assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in text
        assert "\n" + "=" * 80 + "\nMSG: sensor_msgs/PointField\n" in text
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert yaml.safe_load(channel.metadata["offered_qos_profiles"])[0]["reliability"] \
                == "reliable"
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        (record,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        embedded = yaml.safe_load(record.metadata["serialized_metadata"])
        assert embedded["message_count"] == 2 * N + 1


def test_split_by_duration_and_by_size(tmp_path):
    write_sample_bag(tmp_path / "by_time", max_bag_duration_s=1.0)
    with BagReader(tmp_path / "by_time") as reader:
        # 60 batches 40 ms apart span 2.36 s; the first file also holds the latched message
        assert [f.name for f in reader.files] == [f"by_time_{i}.mcap" for i in range(3)]
        assert sum(1 for _ in reader.messages()) == 2 * N + 1
        assert sum(f.message_count for f in reader.metadata.files) == 2 * N + 1
    write_sample_bag(tmp_path / "by_size", max_bag_size_bytes=100_000, chunk_size=50_000)
    with BagReader(tmp_path / "by_size") as reader:
        assert len(reader.files) >= 3
        assert sum(1 for _ in reader.messages()) == 2 * N + 1
    with RosbagsReader(tmp_path / "by_size") as reader:
        assert sum(1 for _ in reader.messages()) == 2 * N + 1


def test_a_missing_file_of_a_split_bag_is_named_and_the_counts_are_of_the_rest(tmp_path):
    # A review: `bag info` printed metadata.yaml's counts under "(counts above are what is
    # readable)" with a file gone, 683 messages where none could be read.
    path = tmp_path / "split"
    write_sample_bag(path, max_bag_duration_s=1.0)
    (path / "split_1.mcap").unlink()
    with BagReader(path, strict=False) as reader:
        assert reader.problems == [f"{path / 'split_1.mcap'}: listed in metadata.yaml but "
                                   "missing"]
        readable = sum(1 for _ in reader.messages())
        assert 0 < readable < 2 * N + 1
        assert reader.metadata.message_count == readable
        assert sum(t.message_count for t in reader.metadata.topics) == readable
    with pytest.raises(BagReaderError, match=r"split_1\.mcap: listed in metadata\.yaml but"):
        BagReader(path)


def test_repeated_latched_topic_starts_every_split_file_at_the_split_time(tmp_path):
    # rosbag2 0.33's --repeat-transient-local (its design doc, "Split mode workflow"): the
    # kept message is written again first in each new file, stamped T_last of the file before.
    sent = write_sample_bag(tmp_path / "split", repeat_faults=1, max_bag_duration_s=1.0)
    files = sorted((tmp_path / "split").glob("*.mcap"))
    assert len(files) == 3  # as in test_split_by_duration_and_by_size
    previous_last = None
    for path in files:  # each file alone, by the independent mcap reader
        with open(path, "rb") as stream:
            messages = [(c.topic, m.log_time, m.publish_time, bytes(m.data))
                        for _, c, m in make_reader(stream).iter_messages(log_time_order=True)]
        faults = [m for m in messages if m[0] == "/ground_truth/faults"]
        assert len(faults) == 1 and faults[0][3] == sent["/ground_truth/faults"][0]
        if previous_last is None:
            assert faults[0][1:3] == (T0 - 1, T0 - 2)  # as received
        else:
            assert faults[0][1] == faults[0][2] == previous_last
            assert messages[0][0] == "/ground_truth/faults"
        previous_last = max(m[1] for m in messages)
    with RosbagsReader(tmp_path / "split") as reader:
        assert reader.message_count == 2 * N + 3
    with BagReader(tmp_path / "split") as reader:
        assert reader.topics["/ground_truth/faults"].message_count == 3
        assert sum(f.message_count for f in reader.metadata.files) == 2 * N + 3
    with BagWriter(tmp_path / "bad") as bad, \
            pytest.raises(BagWriterError, match="repeat_on_split=-1 must be >= 0"):
        bad.add_topic("/x", "sensor_msgs/msg/JointState", repeat_on_split=-1)


def test_truncated_file_reads_back_to_the_last_whole_chunk_and_reindex_repairs_it(tmp_path):
    path = tmp_path / "cut"
    write_sample_bag(path, chunk_size=40_000)  # each chunk: about 2 accel batches
    mcap_file = path / "cut_0.mcap"
    os.truncate(mcap_file, mcap_file.stat().st_size // 2)
    (path / "metadata.yaml").unlink()

    with pytest.raises(BagMetadataError, match=r"metadata\.yaml: missing.*reindex"):
        BagReader(path)
    with pytest.raises(BagReaderError, match=r"cut_0\.mcap: truncated or corrupt"):
        BagReader(mcap_file)
    scan = scan_mcap(mcap_file)
    assert not scan.complete and 10 < scan.message_count < 2 * N + 1

    result = run_rotor_sim(["bag", "info", str(path)])
    assert result.returncode == 1
    assert f"Messages:          {scan.message_count}" in result.stdout
    assert "truncated or corrupt" in result.stdout and "metadata.yaml: missing" in result.stdout

    result = run_rotor_sim(["bag", "reindex", str(path)])
    assert result.returncode == 0, result.stderr
    assert f"{scan.message_count} messages" in result.stdout
    with BagReader(path) as reader:
        assert reader.complete
        accel = [deserialize_message(m.data, PointCloud2) for m in reader.messages(["/accel"])]
    # a prefix of what was written, with no gap (compared decoded: rclpy leaves CDR padding
    # bytes uninitialised, so two serialisations of one message may differ)
    assert accel == [accel_message(i) for i in range(len(accel))]
    with RosbagsReader(path) as reader:
        assert reader.message_count == scan.message_count


def test_corrupt_bytes_give_an_error_naming_the_file(tmp_path):
    path = tmp_path / "bad"
    write_sample_bag(path, chunk_size=40_000)
    mcap_file = path / "bad_0.mcap"
    data = bytearray(mcap_file.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 64] = b"\xff" * 64
    mcap_file.write_bytes(bytes(data))
    damaged = (r"bad_0\.mcap: chunk \d+ of \d+ \(log times [\d.]+-[\d.]+ s into the file\) "
               r"corrupt")
    with BagReader(path) as reader, pytest.raises(BagReaderError, match=damaged):
        for _ in reader.messages():
            pass
    with BagReader(path, strict=False) as reader:
        read = list(reader.messages())
        (problem,) = reader.problems
    # only the damaged chunk (about 2 accel batches and their joint states) is lost: the
    # chunks after it are read, in order, up to the last message written
    assert re.search(damaged + r" \(CRCValidationError: .*\): skipped$", problem), problem
    assert 2 * N + 1 - 8 <= len(read) < 2 * N + 1
    assert read[-1].log_time_ns == T0 + (N - 1) * PERIOD
    assert [m.log_time_ns for m in read] == sorted(m.log_time_ns for m in read)


def test_bad_paths_and_types_give_clear_errors(tmp_path):
    with pytest.raises(BagReaderError, match="no such bag"):
        BagReader(tmp_path / "nothing")
    (tmp_path / "fake.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagReaderError, match=r"fake\.mcap: not an MCAP file"):
        BagReader(tmp_path / "fake.mcap")
    with BagWriter(tmp_path / "types") as writer, \
            pytest.raises(TypeNotFoundError, match="no_such_msgs"):
        writer.add_topic("/x", "no_such_msgs/msg/Thing")
    with pytest.raises(BagWriterError, match="not an empty directory"):
        BagWriter(tmp_path / "types")
    with pytest.raises(BagWriterError, match=r"fake\.mcap/sub: cannot create \(Not a directory"):
        BagWriter(tmp_path / "fake.mcap" / "sub")  # a file on the way (was a traceback)
    with BagWriter(tmp_path / "unknown") as writer, \
            pytest.raises(BagWriterError, match="'/never' was not added"):
        writer.write("/never", b"", 0)


def test_reindex_of_an_intact_bag_reproduces_its_metadata(sample_bag, tmp_path):
    path, _ = sample_bag
    copy = tmp_path / "sample"
    copy.mkdir()
    (copy / "sample_0.mcap").write_bytes((path / "sample_0.mcap").read_bytes())
    result = reindex(copy)
    assert result.recovered == []
    original = yaml.safe_load((path / "metadata.yaml").read_text())
    rebuilt = yaml.safe_load((copy / "metadata.yaml").read_text())
    assert rebuilt == original
