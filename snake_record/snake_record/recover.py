"""`recover`: make a bag readable again after the recorder was killed or lost power.

Every MCAP file of the bag is read record by record (bag.scan_file); a file without its footer
is rewritten with every schema, channel and message that was readable (complete chunks, i.e.
everything up to the recorder's last flush), through a temporary file and an atomic rename.
metadata.yaml is then regenerated from what the files really contain.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import Writer

from snake_record.bag import FileScan, _file_index, scan_file
from snake_record.bag_writer import COMPRESSION
from snake_record.errors import BagReadError, BagWriteError
from snake_record.metadata import (
    METADATA_FILE,
    BagMetadata,
    FileInfo,
    TopicInfo,
    read_metadata,
    write_metadata,
)
from snake_record.qos import load_profiles


@dataclass
class FileReport:
    """What recovery found in one MCAP file."""

    path: str
    was_complete: bool
    messages: int
    stopped_at: str = ""  # why the scan of an incomplete file ended


@dataclass
class RecoveryReport:
    """What recovery did to a bag: per file, and the metadata it rewrote."""

    bag_dir: str
    files: list[FileReport] = field(default_factory=list)
    metadata: BagMetadata | None = None

    @property
    def rewritten(self) -> list[str]:
        """The files recovery rewrote (those that were incomplete)."""
        return [f.path for f in self.files if not f.was_complete]


def mcap_files(bag_dir: Path) -> list[Path]:
    """The MCAP files of a bag directory in index order; BagReadError if none."""
    files = sorted(bag_dir.glob("*.mcap"), key=lambda p: (_file_index(p), p.name))
    if not files:
        raise BagReadError(f"no .mcap files in {bag_dir}")
    return files


def metadata_from_scans(scans: list[FileScan], previous: BagMetadata | None) -> BagMetadata:
    """metadata.yaml contents computed from what the files contain."""
    meta = BagMetadata()
    if previous is not None:
        meta.custom_data = dict(previous.custom_data)
    topics: dict[str, TopicInfo] = {}
    for scan in scans:
        info = FileInfo(path=scan.path.name, message_count=len(scan.messages))
        if scan.messages:
            times = [m.log_time for m in scan.messages]
            info.starting_time_ns = min(times)
            info.duration_ns = max(times) - info.starting_time_ns
        meta.files.append(info)
        for channel in scan.channels.values():
            if channel.topic not in topics:
                schema = scan.schemas.get(channel.schema_id)
                topics[channel.topic] = TopicInfo(
                    name=channel.topic,
                    type=schema.name if schema else "",
                    serialization_format=channel.message_encoding,
                    offered_qos_profiles=load_profiles(
                        channel.metadata.get("offered_qos_profiles", "")
                    ),
                    type_description_hash=channel.metadata.get("topic_type_hash", ""),
                )
        for message in scan.messages:
            topics[scan.channels[message.channel_id].topic].message_count += 1
    meta.topics = list(topics.values())
    return meta


def rewrite(scan: FileScan, metadata: BagMetadata) -> None:
    """Write the readable part of a broken file as a complete MCAP file in its place."""
    tmp = scan.path.with_name(scan.path.name + ".recovering")
    compression = {"zstd": "zstd", "lz4": "lz4"}.get(scan.compression, "none")
    try:
        with open(tmp, "wb") as stream:
            writer = Writer(stream, compression=COMPRESSION[compression])
            writer.start(profile=scan.profile or "ros2", library="snake_record recover")
            schema_ids = {
                old: writer.register_schema(s.name, s.encoding, s.data)
                for old, s in sorted(scan.schemas.items())
            }
            channel_ids = {
                old: writer.register_channel(
                    c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata
                )
                for old, c in sorted(scan.channels.items())
            }
            for m in scan.messages:
                writer.add_message(
                    channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence
                )
            writer.add_metadata("rosbag2", {"serialized_metadata": metadata.serialized()})
            writer.finish()
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, scan.path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise BagWriteError(f"cannot rewrite {scan.path}: {exc.strerror or exc}") from exc


def recover(bag_dir: str | os.PathLike) -> RecoveryReport:
    """Repair every incomplete file of a bag and regenerate its metadata.yaml."""
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise BagReadError(f"no bag directory at {bag_dir}")
    for leftover in bag_dir.glob("*.mcap.recovering"):
        leftover.unlink()  # an earlier recover was interrupted before its rename
    previous = None
    if (bag_dir / METADATA_FILE).exists():
        try:
            previous = read_metadata(bag_dir)
        except BagReadError:
            previous = None  # a damaged metadata.yaml is what we are about to replace
    # Data is only kept in memory for the files that need rewriting.
    scans = [scan_file(p, keep_messages=False) for p in mcap_files(bag_dir)]
    scans = [s if s.complete else scan_file(s.path) for s in scans]
    metadata = metadata_from_scans(scans, previous)
    report = RecoveryReport(str(bag_dir), metadata=metadata)
    for scan in scans:
        report.files.append(
            FileReport(str(scan.path), scan.complete, len(scan.messages), scan.error)
        )
        if not scan.complete:
            rewrite(scan, metadata)
    write_metadata(bag_dir, metadata)
    return report
