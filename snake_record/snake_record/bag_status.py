"""What a bag's own /diagnostics say about the run: the last status of every node.

The recorder writes its final status (messages, losses per topic) into the bag when it
records /diagnostics, and kinematic_sim's status carries its lock counters; `snake-bag info`
and the experiment runner's warnings both read them from here. rclpy only to deserialize.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from snake_record.bag import read_messages

DIAGNOSTICS = "/diagnostics"
RECORDER_SUFFIX = ": bag"  # the recorder's status name is '<node>: bag'
LOST_SUFFIX = " lost"


@dataclass
class RecorderLosses:
    name: str  # the recorder's status name
    total: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)  # only topics that lost some


def last_statuses(bag_dir: str | os.PathLike) -> dict[str, dict[str, str]]:
    """{status name: its key/values} of the last status of each name on /diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    last: dict[str, dict[str, str]] = {}
    for m in read_messages(bag_dir, [DIAGNOSTICS]):
        if m.topic != DIAGNOSTICS:
            continue
        for status in deserialize_message(m.data, DiagnosticArray).status:
            last[status.name] = {kv.key: kv.value for kv in status.values}
    return last


def recorder_losses(statuses: dict[str, dict[str, str]]) -> list[RecorderLosses]:
    """The losses each recorder reported last (from last_statuses)."""
    found = []
    for name, values in sorted(statuses.items()):
        if not name.endswith(RECORDER_SUFFIX) or "lost" not in values:
            continue
        per_topic = {}
        for key, value in values.items():
            if key.endswith(LOST_SUFFIX) and key != "lost" and int(value):
                per_topic[key[: -len(LOST_SUFFIX)]] = int(value)
        found.append(RecorderLosses(name, int(values["lost"]), per_topic))
    return found
