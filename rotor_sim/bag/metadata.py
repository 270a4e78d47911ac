"""``metadata.yaml`` of a rosbag2 bag, version 9 (ROS 2 Jazzy).

Keys and nesting follow rosbag2's encoder and parser, ``rosbag2_storage/yaml.hpp``
(``convert<BagMetadata>``, ``convert<TopicInformation>``, ``convert<TopicMetadata>``,
``convert<FileInformation>``): the parser reads ``custom_data`` from version 6, ``ros_distro``
from 8, ``files`` from 5, ``compression_format``/``compression_mode`` from 3 and
``type_description_hash`` per topic from 7, and fails when one of them is absent. Version 9
writes ``offered_qos_profiles`` as a YAML list (``rosbag2_storage/qos.cpp``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import BagMetadataError
from .qos import QosDict, load_profiles

METADATA_FILE = "metadata.yaml"
VERSION = 9
ROS_DISTRO = "jazzy"

#: Keys of ``rosbag2_bagfile_information`` that rosbag2 Jazzy's parser requires (version 9).
REQUIRED_KEYS = (
    "version", "storage_identifier", "duration", "starting_time", "message_count",
    "topics_with_message_count", "compression_format", "compression_mode",
    "relative_file_paths", "files", "custom_data", "ros_distro",
)
#: Keys of each ``topic_metadata`` the parser requires (version 9).
REQUIRED_TOPIC_KEYS = (
    "name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash",
)
#: Keys of each entry of ``files``.
REQUIRED_FILE_KEYS = ("path", "starting_time", "duration", "message_count")


@dataclass
class TopicInfo:
    """One topic of a bag: what ``ros2 bag info`` lists and what playback needs."""

    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: list[QosDict] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


@dataclass
class FileInfo:
    """One storage file of a bag (path relative to the bag directory)."""

    path: str
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


@dataclass
class BagMetadata:
    """Contents of ``metadata.yaml``; times in nanoseconds since the epoch (receive time)."""

    topics: list[TopicInfo] = field(default_factory=list)
    files: list[FileInfo] = field(default_factory=list)
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0
    compression_format: str = ""
    compression_mode: str = ""
    storage_identifier: str = "mcap"
    custom_data: dict[str, str] | None = None
    ros_distro: str = ROS_DISTRO
    version: int = VERSION

    @property
    def end_time_ns(self) -> int:
        """Receive time of the last message."""
        return self.starting_time_ns + self.duration_ns

    def to_dict(self) -> dict[str, Any]:
        """The YAML document rosbag2 writes (top key ``rosbag2_bagfile_information``)."""
        return {"rosbag2_bagfile_information": {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": self.duration_ns},
            "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": t.offered_qos_profiles,
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self.topics
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": [f.path for f in self.files],
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.starting_time_ns},
                    "duration": {"nanoseconds": f.duration_ns},
                    "message_count": f.message_count,
                }
                for f in self.files
            ],
            "custom_data": self.custom_data,
            "ros_distro": self.ros_distro,
        }}

    def dump(self) -> str:
        """YAML text of :meth:`to_dict`."""
        return yaml.safe_dump(self.to_dict(), default_flow_style=False, sort_keys=False)

    def write(self, bag_dir: Path) -> Path:
        """Write ``bag_dir/metadata.yaml`` atomically (a crash leaves the old file or the new)."""
        path = Path(bag_dir) / METADATA_FILE
        tmp = path.with_suffix(".yaml.tmp")
        tmp.write_text(self.dump())
        tmp.replace(path)
        return path

    @classmethod
    def read(cls, bag_dir: Path) -> BagMetadata:
        """Parse ``bag_dir/metadata.yaml``.

        Raises:
            BagMetadataError: the file is missing, not YAML, or lacks a required key.
        """
        path = Path(bag_dir) / METADATA_FILE
        if not path.is_file():
            if not any(Path(bag_dir).glob("*.mcap")):
                raise BagMetadataError(f"{bag_dir}: not a bag (no metadata.yaml, no .mcap file)")
            raise BagMetadataError(
                f"{path}: missing; a bag directory needs metadata.yaml "
                f"(rebuild it with `rotor-sim bag reindex {bag_dir}`)"
            )
        try:
            doc = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise BagMetadataError(f"{path}: not valid YAML ({exc})") from None
        return cls.from_dict(doc, source=str(path))

    @classmethod
    def from_dict(cls, doc: Any, source: str = "metadata") -> BagMetadata:
        """Build from a parsed ``metadata.yaml`` document, checking what rosbag2 checks.

        Raises:
            BagMetadataError: a key that rosbag2 Jazzy's parser requires is absent.
        """
        missing = missing_keys(doc)
        if missing:
            raise BagMetadataError(f"{source}: missing required keys: {', '.join(missing)}")
        info = doc["rosbag2_bagfile_information"]
        topics = [
            TopicInfo(
                name=t["topic_metadata"]["name"],
                type=t["topic_metadata"]["type"],
                serialization_format=t["topic_metadata"]["serialization_format"],
                offered_qos_profiles=load_profiles(t["topic_metadata"]["offered_qos_profiles"]),
                type_description_hash=t["topic_metadata"].get("type_description_hash", ""),
                message_count=int(t["message_count"]),
            )
            for t in info["topics_with_message_count"] or []
        ]
        files = [
            FileInfo(
                path=f["path"],
                starting_time_ns=int(f["starting_time"]["nanoseconds_since_epoch"]),
                duration_ns=int(f["duration"]["nanoseconds"]),
                message_count=int(f["message_count"]),
            )
            for f in info.get("files") or []
        ] or [FileInfo(path=p) for p in info["relative_file_paths"]]
        return cls(
            topics=topics,
            files=files,
            starting_time_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
            duration_ns=int(info["duration"]["nanoseconds"]),
            message_count=int(info["message_count"]),
            compression_format=info.get("compression_format") or "",
            compression_mode=info.get("compression_mode") or "",
            storage_identifier=info["storage_identifier"],
            custom_data=info.get("custom_data"),
            ros_distro=info.get("ros_distro") or "",
            version=int(info["version"]),
        )


def missing_keys(doc: object) -> list[str]:
    """Keys rosbag2 Jazzy's metadata parser would fail on, as dotted paths ([] if none).

    The version gates follow ``convert<BagMetadata>::decode`` in ``rosbag2_storage/yaml.hpp``.
    """
    if not isinstance(doc, dict) or not isinstance(doc.get("rosbag2_bagfile_information"), dict):
        return ["rosbag2_bagfile_information"]
    info = doc["rosbag2_bagfile_information"]
    version = info.get("version", VERSION) if isinstance(info.get("version"), int) else VERSION
    gates = {"compression_format": 3, "compression_mode": 3, "files": 5, "custom_data": 6,
             "ros_distro": 8}
    missing = [k for k in REQUIRED_KEYS if k not in info and version >= gates.get(k, 0)]
    for i, topic in enumerate(info.get("topics_with_message_count") or []):
        meta = topic.get("topic_metadata") if isinstance(topic, dict) else None
        if not isinstance(meta, dict):
            missing.append(f"topics_with_message_count[{i}].topic_metadata")
            continue
        topic_gates = {"offered_qos_profiles": 4, "type_description_hash": 7}
        missing += [
            f"topics_with_message_count[{i}].topic_metadata.{k}"
            for k in REQUIRED_TOPIC_KEYS
            if k not in meta and version >= topic_gates.get(k, 0)
        ]
        if "message_count" not in topic:
            missing.append(f"topics_with_message_count[{i}].message_count")
    for i, entry in enumerate(info.get("files") or []):
        missing += [f"files[{i}].{k}" for k in REQUIRED_FILE_KEYS if k not in entry]
    return missing
