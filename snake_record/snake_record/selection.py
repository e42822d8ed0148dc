"""Which topics the recorder takes, by the rules of `ros2 bag record`.

A topic is recorded when it is named in the list, or fully matches the regex, or `all` is set;
then it is dropped when it is in the exclude list or fully matches the exclude regex. Hidden
topics (a name part starting with '_', e.g. action internals) are only taken when named or when
include_hidden is set.

With no selection at all (no topics, no regex, all false) the recorder takes the stack's topic
table of docs/design.md (STACK_TOPICS), in its namespace: `recorder &` beside a hand-started
graph records what snake-experiment's bags hold. rosbag2 refuses an empty selection; a
recorder of this stack has an obvious default, and a refusal behind `&` is easily missed
while the robot is driven with no bag (docs/recorder.md).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from snake_record.errors import BagConfigError

# docs/design.md's topic table; relative names are resolved in the recorder's namespace.
STACK_TOPICS = (
    "joint_commands",
    "joint_states",
    "module_states",
    "head_range",
    "gait_state",
    "body_state",
    "markers",
    "/diagnostics",
    "/clock",
)


def named_topics(params: Mapping) -> list[str]:
    """recorder.topics, or STACK_TOPICS when recorder.topics, .regex and .all select nothing."""
    topics = list(params["recorder.topics"])
    if topics or params["recorder.regex"] or params["recorder.all"]:
        return topics
    return list(STACK_TOPICS)


def is_hidden(topic: str) -> bool:
    """Whether a topic is hidden (a name part starting with '_')."""
    return any(part.startswith("_") for part in topic.split("/"))


@dataclass(frozen=True)
class TopicSelection:
    """Which topics to record or play: names, a regex or all, less exclusions."""

    topics: tuple[str, ...] = ()
    regex: str = ""
    all: bool = False
    exclude: tuple[str, ...] = ()
    exclude_regex: str = ""
    include_hidden: bool = False
    _compiled: tuple = field(default=(), compare=False, repr=False)

    def __post_init__(self):
        if not (self.topics or self.regex or self.all):
            raise BagConfigError("nothing to record: give topics, a regex or all=true")
        for name in self.topics + self.exclude:
            if not name.startswith("/"):
                raise BagConfigError(f"topic {name!r} is not an absolute name")
        compiled = []
        for label, pattern in (("regex", self.regex), ("exclude_regex", self.exclude_regex)):
            try:
                compiled.append(re.compile(pattern) if pattern else None)
            except re.error as exc:
                raise BagConfigError(
                    f"{label} {pattern!r} is not a regular expression: {exc}"
                ) from None
        object.__setattr__(self, "_compiled", tuple(compiled))

    def wants(self, topic: str) -> bool:
        """Whether a topic is selected."""
        include, exclude = self._compiled
        if topic in self.exclude or (exclude is not None and exclude.fullmatch(topic)):
            return False
        if topic in self.topics:
            return True
        if is_hidden(topic) and not self.include_hidden:
            return False
        return self.all or (include is not None and include.fullmatch(topic) is not None)
