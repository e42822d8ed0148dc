"""Writes a rosbag2 bag: MCAP files (profile ros2) plus metadata.yaml, split and flushed.

Crash safety comes from flush(): it closes the MCAP chunk in progress, writes it and fsyncs the
file, so after a SIGKILL or a power cut everything up to the last flush is on disk as complete
chunks, which `recover` can read back. Closed files are never touched again, so a write error
(disk full, file size limit) loses nothing that was already split off.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, Writer

from snake_record.errors import BagConfigError, BagWriteError
from snake_record.metadata import BagMetadata, FileInfo, TopicInfo, write_metadata
from snake_record.qos import Qos, dump_profiles
from snake_record.schema import MessageDefinition

COMPRESSION = {
    "none": CompressionType.NONE,
    "lz4": CompressionType.LZ4,
    "zstd": CompressionType.ZSTD,
}
MIN_SPLIT_SIZE = 1024  # rosbag2_storage_mcap's get_minimum_split_file_size()
# Bytes a message record adds to its payload inside a chunk (opcode, length, header, index).
_RECORD_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8 + 16
_BAG_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclass
class TopicStats:
    """Messages and bytes written on a topic."""

    messages: int = 0
    bytes: int = 0


def mcap_file_name(bag_name: str, index: int) -> str:
    """The name of a bag's index-th MCAP file, as rosbag2 names it."""
    return f"{bag_name}_{index}.mcap"


class BagWriter:
    """Start with open(), add topics, write messages, finish with close() (safe twice)."""

    def __init__(
        self,
        bag_dir: str | os.PathLike,
        compression: str = "zstd",
        max_bag_size: int = 0,
        max_bag_duration_ns: int = 0,
        chunk_size: int = 1024 * 1024,
        custom_data: dict[str, str] | None = None,
        on_split: Callable[[str], None] | None = None,
    ):
        self.bag_dir = Path(bag_dir)
        if compression not in COMPRESSION:
            raise BagConfigError(
                f"compression {compression!r} is not one of {', '.join(COMPRESSION)}"
            )
        if max_bag_size < 0 or 0 < max_bag_size < MIN_SPLIT_SIZE:
            raise BagConfigError(f"max_bag_size must be 0 (no split) or >= {MIN_SPLIT_SIZE} B")
        if max_bag_duration_ns < 0:
            raise BagConfigError("max_bag_duration must be >= 0 (0 = no split)")
        if chunk_size <= 0:
            raise BagConfigError("chunk_size must be > 0")
        if not _BAG_NAME.match(self.bag_dir.name or ""):
            raise BagConfigError(
                f"bag directory name {self.bag_dir.name!r} must be letters, digits, _ . -"
            )
        self.compression = compression
        self.max_bag_size = max_bag_size
        self.max_bag_duration_ns = max_bag_duration_ns
        self.chunk_size = chunk_size
        self.metadata = BagMetadata(custom_data=dict(custom_data or {}))
        self.stats: dict[str, TopicStats] = {}
        self._on_split = on_split
        self._topics: dict[str, tuple[TopicInfo, MessageDefinition]] = {}
        self._stream = None
        self._writer: Writer | None = None
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._pending = 0  # bytes in the chunk being built, not yet in the file
        self._file: FileInfo | None = None
        self._file_end_ns = 0
        self._failed: BagWriteError | None = None
        self._closed = False

    # -- lifecycle ---------------------------------------------------------------------------
    def open(self) -> None:
        """Create the bag directory and its first file; BagConfigError if not empty."""
        if self.bag_dir.exists() and (not self.bag_dir.is_dir() or any(self.bag_dir.iterdir())):
            raise BagConfigError(f"output {self.bag_dir} already exists and is not empty")
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagWriteError(f"cannot create bag directory {self.bag_dir}: {exc}") from exc
        self._open_file()

    @property
    def is_open(self) -> bool:
        """Whether a file is open for writing."""
        return self._writer is not None

    @property
    def current_file(self) -> Path | None:
        """The path of the file being written, if any."""
        return self.bag_dir / self._file.path if self._file else None

    def close(self) -> BagMetadata:
        """Finish the current file and write metadata.yaml; safe to call twice."""
        if self._closed:
            return self.metadata
        self._closed = True
        if self._failed is None and self._writer is not None:
            self._guard(self._finish_file)
        self._writer = None
        self._guard(lambda: write_metadata(self.bag_dir, self.metadata))
        return self.metadata

    # -- topics and messages -----------------------------------------------------------------
    def add_topic(
        self,
        name: str,
        type_name: str,
        definition: MessageDefinition,
        offered_qos_profiles: list[Qos] | None = None,
        type_hash: str = "",
    ) -> None:
        """Register a topic (schema and channel) before its first message."""
        if name in self._topics:
            return
        info = TopicInfo(name, type_name, list(offered_qos_profiles or []), type_hash)
        self._topics[name] = (info, definition)
        self.metadata.topics.append(info)
        self.stats[name] = TopicStats()
        if self._writer is not None:
            self._guard(lambda: self._register(name))

    def has_topic(self, name: str) -> bool:
        """Whether a topic is registered."""
        return name in self._topics

    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int = 0, sequence=0
    ) -> None:
        """Append one serialized message; splits first when the file is full or old enough."""
        # The hot path of the recorder: checks and bookkeeping kept to plain attribute access.
        writer = self._writer
        if writer is None or self._failed is not None:
            self._check_writable()
        channel = self._channels.get(topic)
        if channel is None:
            raise BagConfigError(f"topic {topic!r} was not added to the bag")
        f = self._file
        splits = self.max_bag_size or self.max_bag_duration_ns
        if splits and f.message_count and self._should_split(log_time_ns):
            self.split()
            writer, channel, f = self._writer, self._channels[topic], self._file
        try:
            writer.add_message(channel, log_time_ns, data, publish_time_ns or log_time_ns, sequence)
        except OSError as exc:
            raise self._io_error(exc) from exc
        size = len(data)
        self._pending += size + _RECORD_OVERHEAD
        if self._pending > self.chunk_size:
            self._pending = 0  # the mcap Writer has just written the chunk
        self._topics[topic][0].message_count += 1
        stats = self.stats[topic]
        stats.messages += 1
        stats.bytes += size
        if f.message_count == 0:
            f.starting_time_ns = self._file_end_ns = log_time_ns
        elif log_time_ns > self._file_end_ns:
            self._file_end_ns = log_time_ns
        elif log_time_ns < f.starting_time_ns:
            f.starting_time_ns = log_time_ns
        f.duration_ns = self._file_end_ns - f.starting_time_ns
        f.message_count += 1

    def flush(self) -> None:
        """Write the chunk in progress and fsync: everything so far survives a crash."""
        self._check_writable()

        def do():
            self._writer.flush()
            os.fsync(self._stream.fileno())

        self._guard(do)
        self._pending = 0

    def split(self) -> None:
        """Close the current file (complete, with summary) and continue in a new one."""
        self._check_writable()
        closed = self.current_file
        self._guard(self._finish_file)
        self._guard(lambda: write_metadata(self.bag_dir, self.metadata))
        self._open_file()
        if self._on_split:
            self._on_split(str(closed))

    def bytes_in_file(self) -> int:
        """Bytes of the current file, buffered ones included."""
        return (self._stream.tell() if self._stream else 0) + self._pending

    # -- internals ---------------------------------------------------------------------------
    def _should_split(self, log_time_ns: int) -> bool:
        if self._file.message_count == 0:
            return False
        if self.max_bag_size and self.bytes_in_file() >= self.max_bag_size:
            return True
        return bool(
            self.max_bag_duration_ns
            and log_time_ns - self._file.starting_time_ns > self.max_bag_duration_ns
        )

    def _open_file(self) -> None:
        index = len(self.metadata.files)
        name = mcap_file_name(self.bag_dir.name, index)
        path = self.bag_dir / name

        def do():
            self._stream = open(path, "xb")  # noqa: SIM115 - closed in _finish_file
            self._writer = Writer(
                self._stream, chunk_size=self.chunk_size, compression=COMPRESSION[self.compression]
            )
            self._writer.start(profile="ros2", library="snake_record")

        self._guard(do)
        self._file = FileInfo(path=name)
        self.metadata.files.append(self._file)
        self._channels.clear()
        self._schemas.clear()
        self._pending = 0
        for topic in self._topics:
            self._guard(lambda topic=topic: self._register(topic))
        self._guard(lambda: os.fsync(self._stream.fileno()))

    def _register(self, topic: str) -> None:
        info, definition = self._topics[topic]
        schema_id = self._schemas.get(info.type)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                info.type, definition.encoding, definition.text.encode()
            )
            self._schemas[info.type] = schema_id
        self._channels[topic] = self._writer.register_channel(
            topic,
            "cdr",
            schema_id,
            {
                "offered_qos_profiles": dump_profiles(info.offered_qos_profiles),
                "topic_type_hash": info.type_description_hash,
            },
        )

    def _finish_file(self) -> None:
        self._writer.add_metadata("rosbag2", {"serialized_metadata": self.metadata.serialized()})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self._stream = None
        self._writer = None

    def _check_writable(self) -> None:
        if self._failed is not None:
            raise BagWriteError(f"bag {self.bag_dir} is no longer writable: {self._failed}")
        if self._writer is None:
            raise BagWriteError(f"bag {self.bag_dir} is not open")

    def _guard(self, action):
        """Run a file operation; turn OSError into a BagWriteError and stop writing."""
        try:
            return action()
        except OSError as exc:
            raise self._io_error(exc) from exc

    def _io_error(self, exc: OSError) -> BagWriteError:
        """The error to raise for a failed file operation; the bag stops taking writes."""
        err = BagWriteError(
            f"writing {self.current_file or self.bag_dir} failed: "
            f"{exc.strerror or exc} (errno {exc.errno})"
        )
        if self._failed is None:
            self._failed = err
            self._abandon()
        return err

    def _abandon(self) -> None:
        """After a write error: drop the broken file handle, keep what is on disk."""
        stream, self._stream, self._writer = self._stream, None, None
        if stream is not None:
            # The data that could not be written is gone either way.
            with contextlib.suppress(OSError):
                stream.close()
