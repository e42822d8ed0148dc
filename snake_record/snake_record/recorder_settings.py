"""The recorder's parameters (docs/recorder.md) and the small pure helpers they need."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from datetime import datetime
from pathlib import Path

from snake_common.params import ParamSpec

from snake_record.bag_writer import COMPRESSION
from snake_record.errors import BagConfigError

SPECS = [
    ParamSpec("recorder.output", "", "bag directory to create; '' = rosbag2_<date>-<time>"),
    ParamSpec("recorder.regex", "", "record topics that fully match this regular expression"),
    ParamSpec("recorder.exclude_regex", "", "do not record topics fully matching this regex"),
    ParamSpec("recorder.all", False, "record every topic (hidden ones only with include_hidden)"),
    ParamSpec("recorder.include_hidden", False, "also record hidden topics (a part starts with _)"),
    ParamSpec("recorder.compression", "zstd", "MCAP chunk compression", choices=tuple(COMPRESSION)),
    ParamSpec(
        "recorder.max_bag_size",
        0,
        "split when a file reaches this size; 0 = never",
        unit="B",
        min=0,
        max=2**62,
        integer=True,
    ),
    ParamSpec(
        "recorder.max_bag_duration",
        0.0,
        "split when a file spans this long; 0 = never",
        unit="s",
        min=0.0,
        max=1e9,
    ),
    ParamSpec(
        "recorder.flush_interval_s",
        1.0,
        "write and fsync at least this often: the most a crash can lose",
        unit="s",
        min=0.01,
        max=3600.0,
    ),
    ParamSpec(
        "recorder.chunk_size",
        1024 * 1024,
        "MCAP chunk size",
        unit="B",
        min=1024,
        max=2**31,
        integer=True,
    ),
    ParamSpec(
        "recorder.queue_depth",
        1000,
        "history depth of each subscription",
        min=1,
        max=1_000_000,
        integer=True,
    ),
    ParamSpec(
        "recorder.discovery_interval_s",
        0.1,
        "how often the graph is polled for new topics",
        unit="s",
        min=0.01,
        max=60.0,
    ),
    ParamSpec(
        "recorder.diagnostics_period_s",
        1.0,
        "period of the /diagnostics status",
        unit="s",
        min=0.05,
        max=60.0,
    ),
    ParamSpec("recorder.start_paused", False, "open the bag but write nothing until resume"),
]
ARRAYS = {
    "recorder.topics": "topics to record (absolute names, or relative to the namespace)",
    "recorder.exclude": "topics never to record",
    "recorder.custom_data": "key=value pairs for metadata.yaml's custom_data",
    "recorder.step_topics": "topics stamped once per sim step; when set, the recorder "
    "publishes step_received and a fast-mode kinematic_sim waits for it",
}


def parse_custom_data(items: list[str]) -> dict[str, str]:
    """['operator=ana', 'pipe=PVC 120'] -> {'operator': 'ana', 'pipe': 'PVC 120'}."""
    data = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise BagConfigError(f"recorder.custom_data entry {item!r} is not key=value")
        data[key.strip()] = value
    return data


def default_bag_name() -> str:
    """A bag name from the local time, as ros2 bag record names it."""
    return datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def next_bag_dir(output: Path, bags: Sequence[Path], exists: Callable[[Path], bool]) -> Path:
    """Where the next bag goes: recorder.output, then <output>_2, _3, ... after a stop.

    bags are the bags started so far; an output not among them (recorder.output set
    since the last bag) is taken as it is (the writer refuses it when it exists and is
    not empty). A numbered name that exists is skipped: never write into a directory
    someone else made meanwhile.
    """
    if output not in bags:
        return output
    k = len(bags) + 1
    while exists(candidate := output.with_name(f"{output.name}_{k}")):
        k += 1
    return candidate
