"""Read rosbag2 bags with MCAP storage: a bag directory or a single ``.mcap`` file.

Damaged files (a recorder killed mid-run, a truncated copy, overwritten bytes) are read up to
the first damaged record: :func:`scan_mcap` says what is readable and why the rest is not. A
file whose summary is intact is read chunk by chunk; a chunk whose bytes are damaged (its CRC
or its compression fails) is, when not ``strict``, skipped and named, and the chunks after it
are read.
"""

from __future__ import annotations

import heapq
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader, breakup_chunk
from mcap.records import Channel, Chunk, ChunkIndex, Message, Schema
from mcap.stream_reader import StreamReader

from .errors import BagMetadataError, BagReaderError
from .metadata import METADATA_FILE, BagMetadata, FileInfo, TopicInfo
from .qos import load_profiles

#: Damaged bytes make the parsers raise almost anything (McapError, struct.error, zstd errors,
#: UnicodeDecodeError, KeyError for a dangling id, ...): all of it means "unreadable from here".
_DAMAGE = (McapError, Exception)


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: serialised bytes and the two rosbag2 timestamps (ns)."""

    topic: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int = 0


@dataclass
class McapScan:
    """What one ``.mcap`` file holds, and whether all of it could be read."""

    path: Path
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    definitions: dict[str, tuple[str, str]] = field(default_factory=dict)
    starting_time_ns: int = 0
    end_time_ns: int = 0
    message_count: int = 0
    complete: bool = True
    problem: str | None = None
    compression: str = ""
    raw_schemas: dict[int, Schema] = field(default_factory=dict, repr=False)
    raw_channels: dict[int, Channel] = field(default_factory=dict, repr=False)

    def file_info(self, relative_to: Path | None = None) -> FileInfo:
        """This file as an entry of ``metadata.yaml``'s ``files``."""
        name = self.path.name if relative_to is None else str(self.path.relative_to(relative_to))
        return FileInfo(
            path=name,
            starting_time_ns=self.starting_time_ns,
            duration_ns=max(self.end_time_ns - self.starting_time_ns, 0),
            message_count=self.message_count,
        )


def _topic_from_channel(channel: Channel, schemas: dict[int, Schema]) -> TopicInfo:
    schema = schemas.get(channel.schema_id)
    return TopicInfo(
        name=channel.topic,
        type=schema.name if schema else "",
        serialization_format=channel.message_encoding,
        offered_qos_profiles=load_profiles(channel.metadata.get("offered_qos_profiles", "")),
        type_description_hash=channel.metadata.get("topic_type_hash", ""),
    )


def _describe(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return f"{type(exc).__name__}: {text}" if text != type(exc).__name__ else text


def scan_mcap(path: str | Path) -> McapScan:
    """Summarise one ``.mcap`` file, from its summary section if intact, else by reading it.

    Args:
        path: the file.

    Returns:
        Topics with message counts, definitions by type, time range; ``complete`` is False and
        ``problem`` says why when only a part of the file is readable.

    Raises:
        BagReaderError: the file does not exist or is not an MCAP file at all.
    """
    path = Path(path)
    scan = McapScan(path=path)
    try:
        stream = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise BagReaderError(f"{path}: cannot open ({exc.strerror})") from None
    with stream:
        if stream.read(8) != b"\x89MCAP0\r\n":
            raise BagReaderError(f"{path}: not an MCAP file (bad magic bytes)")
        stream.seek(0)
        try:
            summary = SeekingReader(stream).get_summary()
        except _DAMAGE:
            summary = None
        if summary is not None and summary.statistics is not None:
            for channel in summary.channels.values():
                scan.topics[channel.topic] = _topic_from_channel(channel, summary.schemas)
            for schema in summary.schemas.values():
                scan.definitions[schema.name] = (schema.encoding, schema.data.decode())
            stats = summary.statistics
            for channel_id, count in stats.channel_message_counts.items():
                channel = summary.channels.get(channel_id)
                if channel is not None:
                    scan.topics[channel.topic].message_count = count
            scan.message_count = stats.message_count
            scan.starting_time_ns = stats.message_start_time
            scan.end_time_ns = stats.message_end_time
            scan.compression = next(
                (c.compression for c in summary.chunk_indexes if c.compression), ""
            )
            return scan
        stream.seek(0)
        for _ in _stream_messages(stream, scan):
            pass
    return scan


def _stream_messages(stream: BinaryIO, scan: McapScan) -> Iterator[tuple[str, Message]]:
    """Read records in file order up to the end or the first damage, filling ``scan``."""
    schemas, channels = scan.raw_schemas, scan.raw_channels
    first = True
    footer_seen = False
    try:
        for record in StreamReader(stream, validate_crcs=True).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
                scan.definitions[record.name] = (record.encoding, record.data.decode())
            elif isinstance(record, Channel):
                channels[record.id] = record
                if record.topic not in scan.topics:
                    scan.topics[record.topic] = _topic_from_channel(record, schemas)
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is None:
                    continue
                scan.topics[channel.topic].message_count += 1
                scan.message_count += 1
                if first:
                    scan.starting_time_ns = scan.end_time_ns = record.log_time
                    first = False
                scan.starting_time_ns = min(scan.starting_time_ns, record.log_time)
                scan.end_time_ns = max(scan.end_time_ns, record.log_time)
                yield channel.topic, record
            elif type(record).__name__ == "Footer":
                footer_seen = True
    except _DAMAGE as exc:
        scan.complete = False
        scan.problem = (
            f"{scan.path}: truncated or corrupt after {scan.message_count} readable messages "
            f"({_describe(exc)}; `rotor-sim bag reindex` on its directory keeps those)"
        )
        return
    if not footer_seen:
        scan.complete = False
        scan.problem = f"{scan.path}: no footer (file not closed by its writer)"


def chunk_compression(stream: BinaryIO) -> str:
    """Compression of the first chunk of an MCAP stream ("" for none or no chunk)."""
    try:
        for record in StreamReader(stream, emit_chunks=True).records:
            if isinstance(record, Chunk):
                return record.compression
    except _DAMAGE:
        pass
    return ""


def _file_index(path: Path) -> tuple[int, str]:
    match = re.search(r"_(\d+)\.mcap$", path.name)
    return (int(match.group(1)) if match else -1, path.name)


def mcap_files(bag_dir: Path) -> list[Path]:
    """The ``.mcap`` files of a bag directory in split order (``NAME_0``, ``NAME_1``, ...)."""
    return sorted(Path(bag_dir).glob("*.mcap"), key=_file_index)


def metadata_from_scans(scans: list[McapScan], bag_dir: Path | None = None) -> BagMetadata:
    """``metadata.yaml`` contents rebuilt from the files (what ``reindex`` writes)."""
    topics: dict[str, TopicInfo] = {}
    for scan in scans:
        for name, info in scan.topics.items():
            if name in topics:
                topics[name].message_count += info.message_count
            else:
                topics[name] = TopicInfo(**{**info.__dict__})
    with_messages = [s for s in scans if s.message_count]
    start = min((s.starting_time_ns for s in with_messages), default=0)
    end = max((s.end_time_ns for s in with_messages), default=0)
    return BagMetadata(
        topics=list(topics.values()),
        files=[s.file_info(bag_dir) for s in scans],
        starting_time_ns=start,
        duration_ns=end - start,
        message_count=sum(s.message_count for s in scans),
    )


class BagReader:
    """Reads a bag; use as a context manager.

    Args:
        path: a bag directory (with ``metadata.yaml``) or a single ``.mcap`` file.
        strict: raise :class:`BagReaderError` on damage; when False, read what is readable and
            list what is not in :attr:`problems` (what ``bag info``, ``play`` and ``analyze``
            do).

    Raises:
        BagReaderError: the path does not exist or holds no bag; with ``strict``, a listed file
            is missing or damaged.
        BagMetadataError: ``metadata.yaml`` is missing or invalid (with ``strict``, or with no
            ``.mcap`` file to read instead).
    """

    def __init__(self, path: str | Path, *, strict: bool = True) -> None:
        self.path = Path(path)
        self.strict = strict
        self.problems: list[str] = []
        if self.path.is_file():
            self.files = [self.path]
            self._scans = [self._scan(self.path)]
            self.metadata = metadata_from_scans(self._scans)
        elif self.path.is_dir():
            self._open_directory()
        else:
            raise BagReaderError(f"{self.path}: no such bag (neither a directory nor a .mcap file)")
        self.topics: dict[str, TopicInfo] = {t.name: t for t in self.metadata.topics}

    def _scan(self, path: Path) -> McapScan:
        scan = scan_mcap(path)
        if scan.problem:
            if self.strict:
                raise BagReaderError(scan.problem)
            self.problems.append(scan.problem)
        return scan

    def _open_directory(self) -> None:
        try:
            self.metadata = BagMetadata.read(self.path)
        except BagMetadataError as exc:
            self.files = mcap_files(self.path)
            if self.strict or not self.files:
                raise  # with no file to read instead, the metadata's error says what is wrong
            self.problems.append(str(exc))
            self._scans = [self._scan(p) for p in self.files]
            self.metadata = metadata_from_scans(self._scans, self.path)
            return
        if self.metadata.storage_identifier != "mcap":
            raise BagReaderError(
                f"{self.path / METADATA_FILE}: storage {self.metadata.storage_identifier!r} "
                "is not supported (only mcap)"
            )
        self.files = []
        for entry in self.metadata.files:
            file_path = self.path / entry.path
            if not file_path.is_file():
                problem = f"{file_path}: listed in metadata.yaml but missing"
                if self.strict:
                    raise BagReaderError(problem)
                self.problems.append(problem)
                continue
            self.files.append(file_path)
        self._scans = [self._scan(p) for p in self.files]
        if len(self.files) < len(self.metadata.files):  # counts of what is there to read
            self.metadata = replace(
                metadata_from_scans(self._scans, self.path),
                ros_distro=self.metadata.ros_distro, custom_data=self.metadata.custom_data,
                compression_format=self.metadata.compression_format,
                compression_mode=self.metadata.compression_mode)

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        """Nothing stays open between calls; kept for the context-manager protocol."""

    @property
    def complete(self) -> bool:
        """True when every file was readable to its end."""
        return all(s.complete for s in self._scans)

    def message_definition(self, type_name: str) -> tuple[str, str]:
        """``(encoding, text)`` of the schema stored for ``type_name``.

        Raises:
            BagReaderError: no file holds a schema of that name.
        """
        for scan in self._scans:
            if type_name in scan.definitions:
                return scan.definitions[type_name]
        raise BagReaderError(f"{self.path}: no schema for type {type_name!r}")

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_time_ns: int | None = None,
        end_time_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages in receive-time order (file after file), optionally filtered.

        Args:
            topics: topic names to keep (None: all).
            start_time_ns: first receive time to include.
            end_time_ns: receive times at or after this are excluded.

        Raises:
            BagReaderError: with ``strict``, at the first damaged record (after yielding what
                came before it).
        """
        wanted = set(topics) if topics is not None else None
        for scan in self._scans:
            yield from self._file_messages(scan, wanted, start_time_ns, end_time_ns)

    def _chunk_messages(
        self, stream: BinaryIO, path: Path, summary: object, wanted: set[str] | None,
        start: int | None, end: int | None, keep: Callable[[str, int], bool],
    ) -> Iterator[BagMessage]:
        """A file's messages chunk by chunk in log-time order (chunks may overlap in time),
        only chunks with a wanted topic in [start, end) read, a damaged chunk skipped and
        named unless ``strict``."""
        chunks: list[ChunkIndex] = sorted(
            summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset))
        pending: list[tuple[int, int, int, BagMessage]] = []  # log time, chunk, index, message
        for number, index in enumerate(chunks, 1):
            while pending and pending[0][0] < index.message_start_time:
                yield heapq.heappop(pending)[3]
            topics = {summary.channels[c].topic for c in index.message_index_offsets
                      if c in summary.channels}
            if ((wanted is not None and index.message_index_offsets and not topics & wanted)
                    or (start is not None and index.message_end_time < start)
                    or (end is not None and index.message_start_time >= end)):
                continue
            try:
                stream.seek(index.chunk_start_offset + 1 + 8)  # past the opcode and length
                records = list(breakup_chunk(Chunk.read(ReadDataStream(stream)),
                                             validate_crc=True))
            except _DAMAGE as exc:
                origin = chunks[0].message_start_time
                problem = (f"{path}: chunk {number} of {len(chunks)} (log times "
                           f"{(index.message_start_time - origin) / 1e9:.3f}-"
                           f"{(index.message_end_time - origin) / 1e9:.3f} s into the file) "
                           f"corrupt ({_describe(exc)})")
                if self.strict:
                    raise BagReaderError(problem) from None
                self.problems.append(problem + ": skipped")
                continue
            for order, record in enumerate(records):
                if isinstance(record, Message) and record.channel_id in summary.channels:
                    topic = summary.channels[record.channel_id].topic
                    if keep(topic, record.log_time):
                        heapq.heappush(pending, (record.log_time, number, order, BagMessage(
                            topic, record.data, record.log_time, record.publish_time,
                            record.sequence)))
        while pending:
            yield heapq.heappop(pending)[3]

    def _file_messages(
        self, scan: McapScan, wanted: set[str] | None, start: int | None, end: int | None
    ) -> Iterator[BagMessage]:
        def keep(topic: str, log_time: int) -> bool:
            return (
                (wanted is None or topic in wanted)
                and (start is None or log_time >= start)
                and (end is None or log_time < end)
            )

        with open(scan.path, "rb") as stream:
            if scan.complete:
                try:
                    summary = SeekingReader(stream).get_summary()
                except _DAMAGE:
                    summary = None
                if summary is not None and summary.chunk_indexes:
                    yield from self._chunk_messages(stream, scan.path, summary, wanted,
                                                    start, end, keep)
                    return
                try:  # no chunk index: the mcap reader walks the records
                    reader = SeekingReader(stream, validate_crcs=True)
                    for _, channel, msg in reader.iter_messages(
                        topics=sorted(wanted) if wanted is not None else None,
                        start_time=start, end_time=end, log_time_order=True,
                    ):
                        yield BagMessage(channel.topic, msg.data, msg.log_time,
                                         msg.publish_time, msg.sequence)
                    return
                except _DAMAGE as exc:
                    problem = f"{scan.path}: corrupt ({_describe(exc)})"
                if self.strict:
                    raise BagReaderError(problem) from None
                self.problems.append(problem)
                return
            partial = McapScan(path=scan.path)
            for topic, msg in _stream_messages(stream, partial):
                if keep(topic, msg.log_time):
                    yield BagMessage(topic, msg.data, msg.log_time, msg.publish_time,
                                     msg.sequence)
            if partial.problem and self.strict:
                raise BagReaderError(partial.problem)
