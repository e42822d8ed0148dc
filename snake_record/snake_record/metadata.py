"""rosbag2 bag metadata (version 9): `<bag>/metadata.yaml` and the MCAP `rosbag2` record.

Field layout as in rosbag2_storage's yaml.hpp / metadata_io.cpp for Jazzy: durations as
{nanoseconds}, start as {nanoseconds_since_epoch}, per-topic QoS as a list of policy names, the
type hash as "RIHS01_<hex>", per-file statistics in `files`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from snake_record.errors import BagReadError
from snake_record.qos import Qos, load_profiles

VERSION = 9
METADATA_FILE = "metadata.yaml"
# libyaml's parser where PyYAML was built with it (its wheels are): the same safe
# subset, about ten times faster than the pure-Python one; an analysis reads every
# bag's metadata several times (topics, parameters, condition, warnings).
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
ROS_DISTRO = os.environ.get("ROS_DISTRO", "jazzy") or "jazzy"


@dataclass
class TopicInfo:
    """A topic of a bag's metadata.yaml: name, type, QoS offers and count."""

    name: str
    type: str
    offered_qos_profiles: list[Qos] = field(default_factory=list)
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0


@dataclass
class FileInfo:
    """A file of a bag's metadata.yaml: its path, time span and count."""

    path: str  # relative to the bag directory
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


@dataclass
class BagMetadata:
    """A bag's metadata.yaml (rosbag2 version 9)."""

    topics: list[TopicInfo] = field(default_factory=list)
    files: list[FileInfo] = field(default_factory=list)
    compression_format: str = ""  # chunk compression lives inside MCAP: rosbag2 leaves it ""
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ROS_DISTRO
    storage_identifier: str = "mcap"
    version: int = VERSION

    @property
    def message_count(self) -> int:
        """Messages over every file."""
        return sum(f.message_count for f in self.files)

    @property
    def starting_time_ns(self) -> int:
        """The earliest file start, ns since the epoch (0 if empty)."""
        starts = [f.starting_time_ns for f in self.files if f.message_count]
        return min(starts) if starts else 0

    @property
    def duration_ns(self) -> int:
        """From the first message of any file to the last, ns."""
        ends = [f.starting_time_ns + f.duration_ns for f in self.files if f.message_count]
        return max(ends) - self.starting_time_ns if ends else 0

    def topic(self, name: str) -> TopicInfo:
        """The topic named name; KeyError if there is none."""
        for t in self.topics:
            if t.name == name:
                return t
        raise KeyError(name)

    def to_dict(self) -> dict:
        """The body of `rosbag2_bagfile_information` (also the MCAP record's YAML)."""
        return {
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
                        "offered_qos_profiles": [q.to_dict() for q in t.offered_qos_profiles],
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self.topics
            ],
            "compression_format": self.compression_format,
            "compression_mode": "",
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
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": self.ros_distro,
        }

    def serialized(self) -> str:
        """YAML of to_dict(), the `serialized_metadata` value of the MCAP `rosbag2` record."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

    @classmethod
    def from_dict(cls, info: dict) -> BagMetadata:
        """Parse rosbag2_bagfile_information; BagReadError if malformed."""
        try:
            topics = [
                TopicInfo(
                    name=t["topic_metadata"]["name"],
                    type=t["topic_metadata"]["type"],
                    serialization_format=t["topic_metadata"].get("serialization_format", "cdr"),
                    offered_qos_profiles=load_profiles(
                        t["topic_metadata"].get("offered_qos_profiles")
                    ),
                    type_description_hash=t["topic_metadata"].get("type_description_hash", ""),
                    message_count=int(t["message_count"]),
                )
                for t in info.get("topics_with_message_count") or []
            ]
            files = [
                FileInfo(
                    path=f["path"],
                    starting_time_ns=int(f["starting_time"]["nanoseconds_since_epoch"]),
                    duration_ns=int(f["duration"]["nanoseconds"]),
                    message_count=int(f["message_count"]),
                )
                for f in info.get("files") or []
            ]
            if not files:  # version < 5: only the paths
                files = [FileInfo(path=p) for p in info["relative_file_paths"]]
            return cls(
                topics=topics,
                files=files,
                compression_format=info.get("compression_format", "") or "",
                custom_data=dict(info.get("custom_data") or {}),
                ros_distro=info.get("ros_distro", "") or "",
                storage_identifier=info["storage_identifier"],
                version=int(info["version"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise BagReadError(f"invalid bag metadata: {exc!r}") from exc


def write_metadata(bag_dir: str | os.PathLike, metadata: BagMetadata) -> Path:
    """Write `<bag>/metadata.yaml` atomically (a crash leaves the old or the new file)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(METADATA_FILE + ".tmp")
    text = yaml.safe_dump(
        {"rosbag2_bagfile_information": metadata.to_dict()}, sort_keys=False, indent=2
    )
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def read_metadata(bag_dir: str | os.PathLike) -> BagMetadata:
    """The metadata.yaml of a bag directory; BagReadError if it cannot be read."""
    path = Path(bag_dir) / METADATA_FILE
    try:
        doc = yaml.load(path.read_text(encoding="utf-8"), Loader=_LOADER)
    except OSError as exc:
        raise BagReadError(f"cannot read {path}: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise BagReadError(f"{path} is not YAML: {exc}") from exc
    if not isinstance(doc, dict) or "rosbag2_bagfile_information" not in doc:
        raise BagReadError(f"{path} has no rosbag2_bagfile_information")
    return BagMetadata.from_dict(doc["rosbag2_bagfile_information"])
