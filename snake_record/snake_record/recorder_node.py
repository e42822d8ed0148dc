"""recorder: records topics of the graph into a rosbag2-compatible MCAP bag.

Serialized (raw) subscriptions, QoS adapted to the publishers the way rosbag2 does, new topics
found by polling the graph, a flush + fsync every recorder.flush_interval_s so that a crash
loses at most that much, services to start/stop/pause/resume/split, status on /diagnostics.
Everything runs in the executor's one thread, so the bag writer needs no locking.
"""

from __future__ import annotations

import functools
import time
from datetime import datetime
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from snake_common.params import ParamSpec
from snake_common.ros_params import declare
from std_srvs.srv import Trigger

from snake_record.bag_writer import COMPRESSION, BagWriter
from snake_record.conversions import (
    declare_string_arrays,
    diagnostic_array,
    message_class,
    qos_from_rclpy,
    qos_to_rclpy,
    type_hash_string,
)
from snake_record.errors import BagConfigError, BagError, BagWriteError
from snake_record.loss import SequenceGaps
from snake_record.node_support import logger, run_node
from snake_record.qos import adapt_request_to_offers
from snake_record.schema import DefinitionSource
from snake_record.selection import TopicSelection, named_topics

NAME = "recorder"
DEFAULT_NAMESPACE = "/snake"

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
}
MAX_BEFORE_CLOCK = 100_000  # messages kept while use_sim_time has no /clock yet
RECORDING, PAUSED, STOPPED, FAILED = "recording", "paused", "stopped", "failed"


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
    return datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


class RecorderNode(Node):
    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NAME, **kwargs)
        read_only = [s.name for s in SPECS]  # a recording's setup is fixed once it runs
        self.params = declare(self, SPECS, read_only=read_only)
        self.params.update(declare_string_arrays(self, ARRAYS))
        self.selection = TopicSelection(
            topics=tuple(self.resolve_topic_name(t) for t in named_topics(self.params)),
            regex=self.params["recorder.regex"],
            all=self.params["recorder.all"],
            exclude=tuple(self.resolve_topic_name(t) for t in self.params["recorder.exclude"]),
            exclude_regex=self.params["recorder.exclude_regex"],
            include_hidden=self.params["recorder.include_hidden"],
        )
        self.custom_data = parse_custom_data(self.params["recorder.custom_data"])
        self.definitions = DefinitionSource()
        # Receive time is the middleware's stamp, unless the graph runs on /clock.
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self.output = Path(self.params["recorder.output"] or default_bag_name()).absolute()
        self.bags: list[Path] = []
        self.writer: BagWriter | None = None
        self.state = STOPPED
        self.failure = ""
        self._subs: dict[str, object] = {}
        self._topic_meta: dict[str, tuple] = {}
        self._lost: dict[str, int] = {}
        self._skipped: set[str] = set()
        self._not_recorded = 0
        self._before_clock: list[tuple] = []
        self._gaps: dict[str, SequenceGaps] = {}
        self._write_lost: dict[str, int] = {}
        self._publisher_counts: dict[str, int] = {}
        self._requests: dict[str, object] = {}

        self._diagnostics = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        for action in ("start", "stop", "pause", "resume", "split"):
            self.create_service(Trigger, f"~/{action}", getattr(self, f"_srv_{action}"))
        self._start_bag(paused=self.params["recorder.start_paused"])
        self._discover()
        # Wall-clock timers even with use_sim_time: a paused or fast simulation must not change
        # how much a crash can lose, nor stop topic discovery before /clock runs.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(
            self.params["recorder.discovery_interval_s"], self._discover, clock=steady
        )
        self.create_timer(self.params["recorder.flush_interval_s"], self._flush, clock=steady)
        self.create_timer(
            self.params["recorder.diagnostics_period_s"], self._publish_status, clock=steady
        )

    def log(self):
        return logger(self)

    # -- bag lifecycle -----------------------------------------------------------------------
    def _next_bag_dir(self) -> Path:
        """recorder.output, then <output>_2, _3, ... for bags started after a stop."""
        if not self.bags:
            return self.output
        k = len(self.bags) + 1
        while (candidate := self.output.with_name(f"{self.output.name}_{k}")).exists():
            k += 1  # never write into a directory someone else made meanwhile
        return candidate

    def _start_bag(self, paused: bool = False) -> None:
        bag_dir = self._next_bag_dir()
        writer = BagWriter(
            bag_dir,
            compression=self.params["recorder.compression"],
            max_bag_size=self.params["recorder.max_bag_size"],
            max_bag_duration_ns=int(self.params["recorder.max_bag_duration"] * 1e9),
            chunk_size=self.params["recorder.chunk_size"],
            custom_data=self.custom_data,
            on_split=lambda path: self.log().info(f"split: closed {path}"),
        )
        writer.open()
        self.writer = writer
        self.bags.append(bag_dir)
        for topic in self._subs:
            self._add_to_bag(topic)
        self.state = PAUSED if paused else RECORDING
        self.log().info(f"recording to {bag_dir} ({self.state}, compression {writer.compression})")

    def _close_bag(self) -> None:
        if self._before_clock and self.writer is not None:
            # Stopped before any /clock arrived: these messages can only be stamped 0.
            self._write_before_clock(0)
        writer, self.writer = self.writer, None
        if writer is None:
            return
        try:
            meta = writer.close()
            self.log().info(
                f"bag {writer.bag_dir} closed: {meta.message_count} messages in "
                f"{len(meta.files)} file(s)"
            )
        except BagWriteError as exc:
            self._fail(exc)

    def _fail(self, exc: BagError) -> None:
        if self.state != FAILED:
            self.log().error(f"recording stopped: {exc}; files closed earlier are intact")
        self.state = FAILED
        self.failure = str(exc)

    def finish(self) -> int:
        """Close the bag; 1 when recording had failed, else 0."""
        self._close_bag()
        return 1 if self.state == FAILED else 0

    # -- topics ------------------------------------------------------------------------------
    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs:
                self._check_publishers(topic)
                continue
            if topic in self._skipped or not self.selection.wants(topic):
                continue
            if len(types) != 1:
                self.log().warning(f"not recording {topic}: several types {types}")
                self._skipped.add(topic)
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # only subscribers so far: nothing to adapt the QoS to
            self._subscribe(topic, types[0], publishers)

    def _subscribe(self, topic: str, type_name: str, publishers) -> None:
        try:
            msg_type = message_class(type_name)
            definition = self.definitions.get(type_name)
        except BagError as exc:
            self.log().warning(f"not recording {topic}: {exc}")
            self._skipped.add(topic)
            return
        offers = [qos_from_rclpy(p.qos_profile) for p in publishers]
        request = adapt_request_to_offers(offers)
        hashes = {type_hash_string(p.topic_type_hash) for p in publishers} - {""}
        self._topic_meta[topic] = (type_name, definition, offers, min(hashes, default=""))
        self._lost[topic] = 0
        self._gaps[topic] = SequenceGaps()
        self._write_lost[topic] = 0
        self._publisher_counts[topic] = len(publishers)
        self._requests[topic] = request
        events = SubscriptionEventCallbacks(
            message_lost=functools.partial(self._on_lost, topic),
        )
        self._subs[topic] = self.create_subscription(
            msg_type,
            topic,
            functools.partial(self._on_message, topic),
            qos_to_rclpy(request, depth=self.params["recorder.queue_depth"]),
            event_callbacks=events,
            raw=True,
        )
        self._add_to_bag(topic)
        self.log().info(
            f"subscribed to {topic} [{type_name}] {request.reliability}/{request.durability}"
        )

    def _check_publishers(self, topic: str) -> None:
        """On a change of publishers: restart gap counting, warn about incompatible QoS."""
        count = self.count_publishers(topic)
        if count == self._publisher_counts[topic]:
            return
        self._publisher_counts[topic] = count
        self._gaps[topic].restart()
        request = self._requests[topic]
        for info in self.get_publishers_info_by_topic(topic):
            offer = qos_from_rclpy(info.qos_profile)
            if (request.reliability == "reliable" and offer.reliability == "best_effort") or (
                request.durability == "transient_local" and offer.durability == "volatile"
            ):
                self.log().warning(
                    f"publisher {info.node_namespace}/{info.node_name} on {topic} offers "
                    f"{offer.reliability}/{offer.durability}, incompatible with the recording "
                    f"subscription ({request.reliability}/{request.durability}): "
                    "its messages are not recorded"
                )

    def _add_to_bag(self, topic: str) -> None:
        if self.writer is None:
            return
        type_name, definition, offers, type_hash = self._topic_meta[topic]
        try:
            self.writer.add_topic(topic, type_name, definition, offers, type_hash)
        except BagWriteError as exc:
            self._fail(exc)

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        sequence = info.get("publication_sequence_number") or 0
        if self._publisher_counts[topic] == 1 and sequence:
            self._gaps[topic].observe(sequence)
        if self.state != RECORDING:
            self._not_recorded += 1  # paused or stopped: received on purpose, not lost
            return
        publish_time = info.get("source_timestamp", 0)
        if self._sim_time:
            log_time = self.get_clock().now().nanoseconds
            if log_time == 0 and len(self._before_clock) < MAX_BEFORE_CLOCK:
                # No /clock yet: keep the message until sim time is known, rather than
                # stamping it 0 (which would stretch the bag back to 1970).
                self._before_clock.append((topic, data, publish_time, sequence))
                return
            if self._before_clock:
                self._write_before_clock(log_time)
        else:
            log_time = info.get("received_timestamp") or time.time_ns()
        self._write(topic, data, log_time, publish_time, sequence)

    def _write(self, topic, data, log_time, publish_time, sequence) -> None:
        try:
            self.writer.write(topic, data, log_time, publish_time, sequence & 0xFFFFFFFF)
        except BagWriteError as exc:
            self._write_lost[topic] += 1
            self._fail(exc)

    def _write_before_clock(self, log_time: int) -> None:
        """Messages received before the first /clock, stamped with its time, in order."""
        early, self._before_clock = self._before_clock, []
        for topic, data, publish_time, sequence in early:
            if self.state == RECORDING:
                self._write(topic, data, log_time, publish_time, sequence)

    def _on_lost(self, topic: str, event) -> None:
        self._lost[topic] += int(event.total_count_change)
        self.log().warning(f"{event.total_count_change} message(s) lost on {topic}")

    def _topic_lost(self, topic: str) -> int:
        # Sequence gaps and the middleware's lost events may see the same loss: take the larger.
        return max(self._lost[topic], self._gaps[topic].lost) + self._write_lost[topic]

    # -- timers ------------------------------------------------------------------------------
    def _flush(self) -> None:
        if self._before_clock and self.writer is not None:
            now = self.get_clock().now().nanoseconds
            if now:
                self._write_before_clock(now)
        if self.writer is not None and self.state in (RECORDING, PAUSED):
            try:
                self.writer.flush()
            except BagWriteError as exc:
                self._fail(exc)

    def _publish_status(self) -> None:
        writer = self.writer
        values = {"state": self.state, "bag": str(self.bags[-1]) if self.bags else ""}
        if writer is not None and writer.current_file is not None:
            values["file"] = str(writer.current_file)
        stats = writer.stats if writer is not None else {}
        values["messages"] = sum(s.messages for s in stats.values())
        values["bytes"] = sum(s.bytes for s in stats.values())
        lost = {t: self._topic_lost(t) for t in self._subs}
        values["lost"] = sum(lost.values())
        values["not recorded (paused or stopped)"] = self._not_recorded
        for topic in sorted(self._subs):
            s = stats.get(topic)
            values[f"{topic} messages"] = s.messages if s else 0
            values[f"{topic} bytes"] = s.bytes if s else 0
            values[f"{topic} lost"] = lost[topic]
        level, message = "ok", self.state
        if self.state == FAILED:
            level, message = "error", f"failed: {self.failure}"
        elif values["lost"]:
            level, message = "warn", f"{self.state}, {values['lost']} message(s) lost"
        self._diagnostics.publish(
            diagnostic_array(
                self.get_clock().now().to_msg(),
                f"{self.get_fully_qualified_name()}: bag",
                self.get_fully_qualified_name(),
                level,
                message,
                values,
            )
        )

    # -- services ----------------------------------------------------------------------------
    @staticmethod
    def _answer(response, success: bool, message: str):
        response.success = success
        response.message = message
        return response

    def _srv_start(self, _request, response):
        if self.state in (RECORDING, PAUSED):
            return self._answer(response, False, f"already {self.state} to {self.bags[-1]}")
        if self.state == FAILED:
            return self._answer(response, False, f"recording failed: {self.failure}")
        try:
            self._start_bag()
        except BagConfigError as exc:  # e.g. the next bag's directory exists: try again later
            return self._answer(response, False, str(exc))
        except BagWriteError as exc:
            self._fail(exc)
            return self._answer(response, False, str(exc))
        return self._answer(response, True, f"recording to {self.bags[-1]}")

    def _srv_stop(self, _request, response):
        if self.writer is None:
            return self._answer(response, False, f"not recording ({self.state})")
        bag = self.bags[-1]
        self._close_bag()
        if self.state == FAILED:
            return self._answer(response, False, f"recording failed: {self.failure}")
        self.state = STOPPED
        return self._answer(response, True, f"bag {bag} closed")

    def _srv_pause(self, _request, response):
        if self.state != RECORDING:
            return self._answer(response, False, f"cannot pause: {self.state}")
        self.state = PAUSED
        self.log().info("paused")
        return self._answer(response, True, "paused")

    def _srv_resume(self, _request, response):
        if self.state != PAUSED:
            return self._answer(response, False, f"cannot resume: {self.state}")
        self.state = RECORDING
        self.log().info("resumed")
        return self._answer(response, True, "recording")

    def _srv_split(self, _request, response):
        if self.writer is None or self.state == FAILED:
            return self._answer(response, False, f"cannot split: {self.state}")
        closed = self.writer.current_file
        try:
            self.writer.split()
        except BagWriteError as exc:
            self._fail(exc)
            return self._answer(response, False, str(exc))
        return self._answer(response, True, f"closed {closed}, now {self.writer.current_file}")


def main(args=None) -> None:
    run_node(NAME, RecorderNode, args)


if __name__ == "__main__":
    main()
