"""What a bag's own /diagnostics say about the run: the last status of every node.

The recorder writes its final status (messages, losses per topic) into the bag when it
records /diagnostics, and kinematic_sim's status carries its lock counters; `snake-bag info`
and the experiment runner's warnings both read them from here (the statuses themselves
come from snake_record.conversions.last_statuses, which deserializes them).
"""

from __future__ import annotations

from dataclasses import dataclass, field

DIAGNOSTICS = "/diagnostics"
RECORDER_SUFFIX = ": bag"  # the recorder's status name is '<node>: bag'
LOST_SUFFIX = " lost"


@dataclass
class RecorderLosses:
    """The messages a recorder lost, in total and per topic."""

    name: str  # the recorder's status name
    total: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)  # only topics that lost some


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
