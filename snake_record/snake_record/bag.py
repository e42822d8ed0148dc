"""Reading rosbag2 MCAP bags: the file list, messages in order, and a tolerant scan of a file.

Pure (no rclpy): analysis code and tests read bags with read_messages(); the player uses
iter_messages(); `recover` and `info` use scan_file(), which reads a file record by record and
stops cleanly at the first damaged or missing byte (a file cut off by SIGKILL or power loss).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from snake_record.errors import BagReadError
from snake_record.metadata import METADATA_FILE, BagMetadata, read_metadata


class BagMessage(NamedTuple):
    """One serialized message of a bag."""

    topic: str
    type: str
    log_time_ns: int
    data: bytes


def _file_index(path: Path) -> int:
    m = re.search(r"_(\d+)\.mcap$", path.name)
    return int(m.group(1)) if m else -1


def bag_files(bag_dir: str | os.PathLike) -> list[Path]:
    """The bag's MCAP files in recording order (metadata.yaml's list, else by split index)."""
    bag_dir = Path(bag_dir)
    if bag_dir.is_file() and bag_dir.suffix == ".mcap":
        return [bag_dir]
    if not bag_dir.is_dir():
        raise BagReadError(f"no bag at {bag_dir}")
    if (bag_dir / METADATA_FILE).exists():
        return [bag_dir / f.path for f in bag_metadata(bag_dir).files]
    files = sorted(bag_dir.glob("*.mcap"), key=lambda p: (_file_index(p), p.name))
    if not files:
        raise BagReadError(f"no .mcap files in {bag_dir}")
    return files


def iter_messages(
    bag_dir: str | os.PathLike, topics: Iterable[str] | None = None
) -> Iterator[tuple[Schema, Channel, Message]]:
    """(schema, channel, message) of every file in log-time order within each file."""
    wanted = list(topics) if topics is not None else None
    for path in bag_files(bag_dir):
        try:
            with open(path, "rb") as f:
                reader = make_reader(f)
                yield from reader.iter_messages(topics=wanted, log_time_order=True)
        except OSError as exc:
            raise BagReadError(f"cannot read {path}: {exc.strerror}") from exc
        except BagReadError:
            raise
        except Exception as exc:  # the mcap reader's errors have no common base
            raise BagReadError(
                f"{path} is not a complete MCAP file ({exc}); run `snake-bag recover` on the bag"
            ) from exc


def read_messages(
    bag_dir: str | os.PathLike, topics: Iterable[str] | None = None
) -> Iterator[BagMessage]:
    """(topic, type, log_time_ns, raw CDR bytes) of every message, in recording order."""
    for schema, channel, message in iter_messages(bag_dir, topics):
        yield BagMessage(
            channel.topic, schema.name if schema else "", message.log_time, bytes(message.data)
        )


@dataclass
class FileScan:
    """What a sequential read of one MCAP file found before it ended or broke off."""

    path: Path
    profile: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    compression: str = ""
    complete: bool = False  # footer and closing magic read
    error: str = ""  # why reading stopped early


def scan_file(path: str | os.PathLike, keep_messages: bool = True) -> FileScan:
    """Read a file record by record, keeping everything up to the first broken record."""
    scan = FileScan(Path(path))
    try:
        with open(path, "rb") as f:
            reader = StreamReader(f, emit_chunks=True, validate_crcs=True)
            for record in reader.records:
                if isinstance(record, Chunk):
                    scan.compression = scan.compression or record.compression
                    # A chunk is all or nothing: parse it fully before keeping any of it.
                    _keep(scan, breakup_chunk(record, validate_crc=True), keep_messages)
                elif isinstance(record, Footer):
                    scan.complete = True
                else:
                    _keep(scan, [record], keep_messages)
    except OSError as exc:
        raise BagReadError(f"cannot read {path}: {exc.strerror}") from exc
    except Exception as exc:  # a cut-off file fails in the parser in many ways; all mean "end"
        scan.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    return scan


def _keep(scan: FileScan, records, keep_messages: bool) -> None:
    for record in records:
        if isinstance(record, Header):
            scan.profile = record.profile
        elif isinstance(record, Schema):
            scan.schemas[record.id] = record
        elif isinstance(record, Channel):
            scan.channels[record.id] = record
        elif isinstance(record, Message):
            if record.channel_id in scan.channels:
                scan.messages.append(record if keep_messages else _strip(record))
        elif isinstance(record, Metadata):
            scan.metadata.append(record)


def _strip(message: Message) -> Message:
    return Message(
        channel_id=message.channel_id,
        log_time=message.log_time,
        data=b"",
        publish_time=message.publish_time,
        sequence=message.sequence,
    )


def bag_metadata(bag_dir: str | os.PathLike) -> BagMetadata:
    """metadata.yaml of a bag that matches its files, or an error telling to recover it.

    The recorder rewrites metadata.yaml at every split, so after a crash it may exist but
    not list the file that was being written: that file's data would silently be missed.
    """
    bag_dir = Path(bag_dir)
    if not (bag_dir / METADATA_FILE).exists():
        raise BagReadError(
            f"{bag_dir} has no {METADATA_FILE} (recording interrupted?); "
            "run `snake-bag recover` on it"
        )
    meta = read_metadata(bag_dir)
    listed = {f.path for f in meta.files}
    missing = sorted(p for p in listed if not (bag_dir / p).exists())
    if missing:
        raise BagReadError(f"bag {bag_dir} lists missing files: {', '.join(missing)}")
    unlisted = sorted(p.name for p in bag_dir.glob("*.mcap") if p.name not in listed)
    if unlisted:
        raise BagReadError(
            f"{', '.join(unlisted)} in {bag_dir} not in {METADATA_FILE} (recording "
            "interrupted?); run `snake-bag recover` on it"
        )
    return meta
