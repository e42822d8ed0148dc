"""The recorder's session: its state, what each topic received and lost, what to write when.

Pure (no rclpy, no clock): recorder_node feeds it every message with its message info and
the node's current time, and writes what `receive` returns. It holds

- the session state machine (recording, paused, stopped, failed; docs/recorder.md),
- one TopicRecord per subscribed topic: its bag metadata, its loss accounting (sequence
  gaps of its publisher, the middleware's lost events, failed writes),
- the messages received before the first /clock under use_sim_time, written once sim
  time is known,
- the step acknowledgement: the sim time up to which every step topic has been taken,
  which the node publishes on step_received so that a fast-mode simulator waits for it.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, NamedTuple

from snake_common.health import Level
from snake_common.stamps import cdr_stamp_ns

from snake_record.loss import SequenceGaps

MAX_BEFORE_CLOCK = 100_000  # messages kept while use_sim_time has no /clock yet


class State(StrEnum):
    """The recording session's state (published in the recorder's status)."""

    RECORDING = "recording"
    PAUSED = "paused"
    STOPPED = "stopped"
    FAILED = "failed"


class Write(NamedTuple):
    """One message to write to the bag."""

    topic: str
    data: bytes
    log_time: int  # ns
    publish_time: int  # ns
    sequence: int


@dataclass
class TopicRecord:
    """One recorded topic: what the bag needs to know of it and what it lost."""

    type_name: str
    definition: Any = None
    offers: list = field(default_factory=list)
    type_hash: str = ""
    request: Any = None
    publishers: int = 0
    step: bool = False  # stamped once per sim step: the step acknowledgement waits for it
    gaps: SequenceGaps = field(default_factory=SequenceGaps)
    lost_events: int = 0  # the middleware's message_lost events
    write_lost: int = 0  # taken, but the bag could not store it
    latest_stamp: int | None = None  # ns, step topics only
    # A message has come, so its publisher has met this subscription. That the
    # subscription has met a publisher (get_publisher_count) is not enough: discovery is
    # not symmetric, each side learns of the other from the other's announcement, and a
    # publisher that has not met the subscription yet sends past it (a CI run's probe
    # missed the first two gait_state that way).
    heard: bool = False

    @property
    def lost(self) -> int:
        """Messages lost on the topic, failed writes included."""
        # Sequence gaps and the middleware's lost events may see the same loss: the larger.
        return max(self.lost_events, self.gaps.lost) + self.write_lost


class RecordingSession:
    """State and per-topic accounting of one recorder (see the module docstring)."""

    def __init__(
        self,
        sim_time: bool,
        step_topics: tuple[str, ...] = (),
        max_before_clock: int = MAX_BEFORE_CLOCK,
        required: tuple[str, ...] = (),
    ):
        self.sim_time = sim_time  # log time is sim time: wait for /clock before writing
        self.step_topics = tuple(step_topics)
        # Topics named explicitly: no step is acknowledged before a message of each has
        # come, so a simulator starts its time only when all of them are recorded.
        self.required = tuple(required)
        self.max_before_clock = max_before_clock
        self.state = State.STOPPED
        self.failure = ""
        self.topics: dict[str, TopicRecord] = {}
        self.not_recorded = 0  # received while paused or stopped: on purpose, not lost
        self.before_clock: list[Write] = []
        self._acked: int | None = None
        self._complete = not self.required  # a message of every required topic has come

    # topics ---------------------------------------------------------------------------
    def add(self, topic: str, record: TopicRecord) -> TopicRecord:
        """Start keeping a topic's record."""
        record.step = topic in self.step_topics
        self.topics[topic] = record
        return record

    def publishers_changed(self, topic: str, count: int) -> bool:
        """Note the topic's publisher count; True (and gap counting restarts) on a change."""
        record = self.topics[topic]
        if count == record.publishers:
            return False
        record.publishers = count
        record.gaps.restart()
        return True

    def lost_event(self, topic: str, count: int) -> None:
        """The middleware says `count` messages of the topic were lost."""
        self.topics[topic].lost_events += count

    def write_failed(self, topic: str) -> None:
        """Count a message of topic that could not be written."""
        self.topics[topic].write_lost += 1

    # messages -------------------------------------------------------------------------
    def receive(self, topic: str, data: bytes, info: dict, now_ns: int) -> list[Write]:
        """Account one message; return what to write now (maybe earlier ones first).

        now_ns is the node's clock: sim time under use_sim_time (0 before the first
        /clock), else the wall time, used when the middleware gives no receive time.
        """
        record = self.topics[topic]
        record.heard = True
        sequence = info.get("publication_sequence_number") or 0
        if record.publishers == 1 and sequence:
            record.gaps.observe(sequence)
        if record.step:
            # A step message with no stamp in it acknowledges nothing; it is still recorded.
            with contextlib.suppress(ValueError):
                record.latest_stamp = cdr_stamp_ns(data)
        if self.state is not State.RECORDING:
            self.not_recorded += 1
            return []
        publish_time = info.get("source_timestamp", 0)
        if not self.sim_time:
            log_time = info.get("received_timestamp") or now_ns
            return [Write(topic, data, log_time, publish_time, sequence)]
        message = Write(topic, data, now_ns, publish_time, sequence)
        if now_ns == 0 and len(self.before_clock) < self.max_before_clock:
            # No /clock yet: keep the message until sim time is known, rather than
            # stamping it 0 (which would stretch the bag back to 1970).
            self.before_clock.append(message)
            return []
        return [*self.release(now_ns), message]

    def release(self, now_ns: int) -> list[Write]:
        """The messages kept from before the first /clock, stamped now_ns, in order."""
        if not self.before_clock:
            return []
        early, self.before_clock = self.before_clock, []
        if self.state is not State.RECORDING:
            return []
        return [m._replace(log_time=now_ns) for m in early]

    def acknowledge(self) -> int | None:
        """A new step acknowledgement (ns) when it advanced since the last call, else None.

        It is the oldest of the step topics' latest stamps: every step up to it has been
        taken on every step topic (each steps' messages come in stamp order).
        """
        if not self.step_topics:
            return None
        if not self._complete:
            if not all(t in self.topics and self.topics[t].heard for t in self.required):
                return None
            # Every named topic is heard now: count only what came from here on, so the
            # first acknowledgement covers messages that every subscription could see.
            self._complete = True
            for topic in self.step_topics:
                if topic in self.topics:
                    self.topics[topic].latest_stamp = None
        stamps = []
        for topic in self.step_topics:
            record = self.topics.get(topic)
            if record is None or record.latest_stamp is None:
                return None
            stamps.append(record.latest_stamp)
        acked = min(stamps)
        if self._acked is not None and acked <= self._acked:
            return None
        self._acked = acked
        return acked

    def lagging(self) -> bool:
        """Whether a step topic has been taken up to a later step than another one: the
        other's message of that step is still on its way (a polling recorder looks again
        soon rather than at its next wake-up)."""
        if not self.step_topics or not self._complete:
            return False
        stamps = [
            self.topics[t].latest_stamp if t in self.topics else None for t in self.step_topics
        ]
        known = [s for s in stamps if s is not None]
        return bool(known) and (len(known) < len(stamps) or min(known) < max(known))

    def new_bag(self) -> None:
        """A new bag begins: its losses and unrecorded count start from zero.

        Sequence numbers keep being observed while stopped, so no gap spans two bags.
        """
        self.not_recorded = 0
        for record in self.topics.values():
            record.gaps.lost = 0
            record.lost_events = record.write_lost = 0

    # state machine ------------------------------------------------------------------
    def started(self, paused: bool = False) -> None:
        """The bag is open: recording, or paused if asked."""
        self.state = State.PAUSED if paused else State.RECORDING

    def fail(self, reason: str) -> bool:
        """Recording failed for good; True the first time."""
        first = self.state is not State.FAILED
        self.state, self.failure = State.FAILED, reason
        return first

    def can_start(self) -> str | None:
        """None when a new bag may start, else why not."""
        if self.state in (State.RECORDING, State.PAUSED):
            return f"already {self.state.value}"
        if self.state is State.FAILED:
            return f"recording failed: {self.failure}"
        return None

    def stopped(self) -> None:
        """The recording ended (a failure stays a failure)."""
        if self.state is not State.FAILED:
            self.state = State.STOPPED

    def pause(self) -> str | None:
        """Pause; None on success, else why not."""
        if self.state is not State.RECORDING:
            return f"cannot pause: {self.state.value}"
        self.state = State.PAUSED
        return None

    def resume(self) -> str | None:
        """Recording again after a pause; why not, or None."""
        if self.state is not State.PAUSED:
            return f"cannot resume: {self.state.value}"
        self.state = State.RECORDING
        return None

    # status -------------------------------------------------------------------------
    def lost(self) -> dict[str, int]:
        """Messages lost per topic."""
        return {topic: r.lost for topic, r in sorted(self.topics.items())}

    def status(self, stats: dict, bag: str = "", file: str = "") -> tuple[Level, str, dict]:
        """(level, message, values) of the /diagnostics status; stats: the writer's per topic."""
        values: dict[str, Any] = {"state": self.state.value, "bag": bag}
        if file:
            values["file"] = file
        values["messages"] = sum(s.messages for s in stats.values())
        values["bytes"] = sum(s.bytes for s in stats.values())
        lost = self.lost()
        values["lost"] = sum(lost.values())
        values["not recorded (paused or stopped)"] = self.not_recorded
        for topic, count in lost.items():
            s = stats.get(topic)
            values[f"{topic} messages"] = s.messages if s else 0
            values[f"{topic} bytes"] = s.bytes if s else 0
            values[f"{topic} lost"] = count
        level, message = Level.OK, self.state.value
        if self.state is State.FAILED:
            level, message = Level.ERROR, f"failed: {self.failure}"
        elif values["lost"]:
            level, message = Level.WARN, f"{self.state.value}, {values['lost']} message(s) lost"
        return level, message, values
