"""recorder: records topics of the graph into a rosbag2-compatible MCAP bag.

Serialized (raw) subscriptions, QoS adapted to the publishers the way rosbag2 does, new topics
found by polling the graph, a flush + fsync every recorder.flush_interval_s so that a crash
loses at most that much, services to start/stop/pause/resume/split, status on /diagnostics.
With recorder.step_topics it is a consumer of a fast-mode simulator: it publishes on
step_received the sim time up to which it has taken every step topic, and the simulator
steps no further. The state, per-topic accounting and the before-/clock buffer live in
snake_record.session; this node wires them to rclpy. Everything runs in the executor's one
thread, so the bag writer needs no locking.
"""

from __future__ import annotations

import functools
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.time import Time
from snake_common.diagnostics import diagnostics_msg
from snake_common.health import Health
from snake_common.rclpy_private import drop_clock_subscription, polled_group, taker
from snake_common.ros_params import declare
from snake_common.stamps import cdr_stamp_ns, split_nanoseconds
from snake_common.step_path import subscription_events
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from snake_record.bag_writer import BagWriter
from snake_record.conversions import (
    declare_string_arrays,
    message_class,
    qos_from_rclpy,
    qos_to_rclpy,
    type_hash_string,
)
from snake_record.errors import BagConfigError, BagError, BagWriteError
from snake_record.node_support import logger, run_node
from snake_record.qos import adapt_request_to_offers, compatible
from snake_record.recorder_settings import (
    ARRAYS,
    SPECS,
    default_bag_name,
    next_bag_dir,
    parse_custom_data,
)
from snake_record.schema import DefinitionSource
from snake_record.selection import TopicSelection, named_topics
from snake_record.session import RecordingSession, State, TopicRecord

NAME = "recorder"
DEFAULT_NAMESPACE = "/snake"

OUTPUT = "recorder.output"
STEP_RECEIVED = "step_received"  # docs/design.md "Extensions"
# Messages taken from one subscription per executor wake-up, not one: rclpy's executor takes
# one per ready subscription and then rebuilds its wait set, which costs far more than the
# message (a flooded recorder spent most of its time in _wait_for_ready_callbacks,
# docs/recorder.md "Throughput"). An rclpy without the handle's take gets one per wake-up.
BATCH = 64
DRAIN_S = 2.0  # s: at most this long to take what is still queued when stopping
DIAGNOSTICS = "/diagnostics"
# A paced recorder wakes on /clock, the simulator's last message of a step, and takes the
# other topics then (docs/recorder.md "Pacing a simulator").
CLOCK = "/clock"
RETRY_S = 0.001  # s: how soon a polling recorder looks again for a step message on its way
RETRIES = 50  # looks per wait at most; then the discovery timer's (a topic that went silent)


class RecorderNode(Node):
    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NAME, **kwargs)
        # A recording's setup is fixed once it runs; only where the next bag goes may
        # change (a runner that starts one bag per run of a graph it keeps, docs/recorder.md).
        read_only = [s.name for s in SPECS if s.name != OUTPUT]
        self.params = declare(self, SPECS, read_only=read_only)
        self.add_post_set_parameters_callback(self._on_output)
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
        step_topics = tuple(self.resolve_topic_name(t) for t in self.params["recorder.step_topics"])
        self.session = RecordingSession(
            self._sim_time, step_topics, required=self.selection.topics if step_topics else ()
        )
        self.output = Path(self.params["recorder.output"] or default_bag_name()).absolute()
        self.bags: list[Path] = []
        self.writer: BagWriter | None = None
        self._subs: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._step_pub = None
        self._taken = 0  # messages taken, all topics
        self._takers: dict[str, object] = {}
        # Paced, every topic but /clock is polled: one wake-up per step, /clock's, instead
        # of one per message (docs/recorder.md). Without rclpy support: callbacks.
        self._polled = polled_group() if CLOCK in step_topics else None
        self._polled_topics: list[str] = []
        self.retries = 0  # looks again for a step message still on its way (tests read it)
        self._sets_clock = False  # the /clock we record also sets our clock (rclpy's dropped)
        self._retry = None  # the look-again timer (polled only)
        self._retries_left = 0
        if step_topics:
            # Transient local: a simulator that starts after us still hears where we are.
            latched = QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            )
            self._step_pub = self.create_publisher(Header, STEP_RECEIVED, latched)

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
        if self._polled is not None:
            self._retry = self.create_timer(RETRY_S, self._on_retry, clock=steady)
            self._retry.cancel()
        self.create_timer(
            self.params["recorder.diagnostics_period_s"], self._publish_status, clock=steady
        )

    def log(self):
        return logger(self)

    # -- bag lifecycle -----------------------------------------------------------------------
    def _on_output(self, params) -> None:
        for p in params:
            if p.name == OUTPUT:
                self.output = Path(p.value or default_bag_name()).absolute()

    def _start_bag(self, paused: bool = False) -> None:
        bag_dir = next_bag_dir(self.output, self.bags, Path.exists)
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
        self.session.new_bag()  # its status counts its own losses only
        for topic in self._subs:
            self._add_to_bag(topic)
        self.session.started(paused)
        self.log().info(f"recording to {bag_dir} ({self.state}, compression {writer.compression})")

    @property
    def state(self) -> str:
        return self.session.state.value

    def _close_bag(self) -> None:
        if self.writer is not None:
            # Stopped before any /clock arrived: these messages can only be stamped 0.
            self._write_all(self.session.release(0))
            self._write_final_status()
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
        if self.session.fail(str(exc)):
            self.log().error(f"recording stopped: {exc}; files closed earlier are intact")

    def finish(self) -> int:
        """Take what is queued, close the bag; 1 when recording had failed, else 0."""
        self._drain()
        self._take_queued()
        self._close_bag()
        return 1 if self.session.state is State.FAILED else 0

    def _drain(self) -> None:
        """Messages already on their way when we are stopped (a publisher's last ones) go in."""
        executor = self.executor
        if executor is None or not self.context.ok():
            return
        deadline = time.monotonic() + DRAIN_S
        idle = 0
        while idle < 2 and time.monotonic() < deadline:  # two quiet waits: a timer ran once
            before = self._taken
            executor.spin_once(timeout_sec=0.05)
            idle = idle + 1 if self._taken == before else 0

    # -- topics ------------------------------------------------------------------------------
    def _discover(self) -> None:
        self._take_polled()  # at least this often, when /clock stands still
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
        self.session.add(
            topic,
            TopicRecord(
                type_name,
                definition,
                offers,
                min(hashes, default=""),
                request,
                publishers=len(publishers),
            ),
        )
        polled = self._polled is not None and topic != CLOCK
        # A polled subscription's QoS events would never run (its group never executes), and
        # with rmw_fastrtps a lost-message handler waits on a condition every unread message
        # triggers: none. Its losses are still counted, from the sequence numbers.
        events = (
            subscription_events()
            if polled
            else SubscriptionEventCallbacks(message_lost=functools.partial(self._on_lost, topic))
        )
        self._subs[topic] = self.create_subscription(
            msg_type,
            topic,
            functools.partial(self._on_message, topic),
            qos_to_rclpy(request, depth=self.params["recorder.queue_depth"]),
            event_callbacks=events,
            raw=True,
            callback_group=self._polled if polled else None,
        )
        self._takers[topic] = taker(self._subs[topic])
        if polled:
            self._polled_topics.append(topic)
        elif topic == CLOCK and self._polled is not None and self._sim_time:
            # One /clock subscription, the recorded one: rclpy's would wake us a second time
            # per step for the same message.
            self._sets_clock = drop_clock_subscription(self)
        self._add_to_bag(topic)
        self.log().info(
            f"subscribed to {topic} [{type_name}] {request.reliability}/{request.durability}"
        )

    def _check_publishers(self, topic: str) -> None:
        """On a change of publishers: restart gap counting, warn about incompatible QoS."""
        if not self.session.publishers_changed(topic, self.count_publishers(topic)):
            return
        request = self.session.topics[topic].request
        for info in self.get_publishers_info_by_topic(topic):
            offer = qos_from_rclpy(info.qos_profile)
            if not compatible(request, offer):
                self.log().warning(
                    f"publisher {info.node_namespace}/{info.node_name} on {topic} offers "
                    f"{offer.reliability}/{offer.durability}, incompatible with the recording "
                    f"subscription ({request.reliability}/{request.durability}): "
                    "its messages are not recorded"
                )

    def _add_to_bag(self, topic: str) -> None:
        if self.writer is None:
            return
        r = self.session.topics[topic]
        try:
            self.writer.add_topic(topic, r.type_name, r.definition, r.offers, r.type_hash)
        except BagWriteError as exc:
            self._fail(exc)

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        self._receive(topic, data, info)
        take = self._takers.get(topic)
        if take is None:
            return
        try:
            for _ in range(BATCH - 1):
                taken = take()
                if taken is None:
                    return
                self._receive(topic, *taken)
        except InvalidHandle:
            return  # destroyed meanwhile (shutting down)

    def _receive(self, topic: str, data: bytes, info: dict) -> None:
        if topic == CLOCK:
            # The step's other messages, published before this /clock, go in first, at
            # the time before it, as they would have as they came.
            self._take_queued(self._polled_topics)
            if self._sets_clock:
                self._set_clock(data)
            self._record(topic, data, info)
            self._look_again_if_lagging()
            return
        self._record(topic, data, info)

    def _record(self, topic: str, data: bytes, info: dict) -> None:
        self._taken += 1
        session = self.session
        if session.topics[topic].publishers == 1:
            # A second publisher matched since the last discovery: its numbers are not the
            # first one's continuation (e.g. the sim's 44 after our own status's 3 is no gap
            # of 40). A sample comes only from a matched writer, so this count includes it.
            matched = self._subs[topic].get_publisher_count()
            if matched > 1:
                session.publishers_changed(topic, matched)
        now = self.get_clock().now().nanoseconds if self._sim_time else time.time_ns()
        writes = session.receive(topic, data, info, now)
        if writes:
            self._write_all(writes)
        if self._step_pub is not None and session.topics[topic].step:
            acked = session.acknowledge()
            if acked is not None:
                self._publish_step(acked)

    def _write_all(self, writes) -> None:
        writer = self.writer
        for w in writes:
            if self.session.state is not State.RECORDING:
                return
            try:
                writer.write(w.topic, w.data, w.log_time, w.publish_time, w.sequence & 0xFFFFFFFF)
            except BagWriteError as exc:
                self.session.write_failed(w.topic)
                self._fail(exc)

    def _publish_step(self, stamp_ns: int) -> None:
        msg = Header(frame_id=self.get_fully_qualified_name())
        msg.stamp.sec, msg.stamp.nanosec = split_nanoseconds(stamp_ns)
        self._step_pub.publish(msg)

    def _set_clock(self, data: bytes) -> None:
        """What rclpy.time_source would do with this /clock."""
        try:
            ns = cdr_stamp_ns(data)
        except ValueError:
            return  # not a time: the message is recorded all the same
        if ns >= 0:
            self.get_clock().set_ros_time_override(Time(nanoseconds=ns))

    def _take_queued(self, topics=None) -> None:
        """What has arrived but not been taken yet goes into the bag being closed (a
        ~/stop is served before the subscriptions' callbacks of messages sent before it)."""
        for topic in list(self._takers if topics is None else topics):
            take = self._takers[topic]
            if take is None:
                continue  # an rclpy without the handle's take: its callbacks have them
            try:
                while (taken := take()) is not None:
                    self._record(topic, *taken)
            except InvalidHandle:
                continue  # destroyed meanwhile (shutting down)

    def _take_polled(self) -> None:
        self._take_queued(self._polled_topics)
        self._look_again_if_lagging()

    def _look_again_if_lagging(self) -> None:
        """If a step message is still on its way (its topic's stamp behind another's),
        look again in RETRY_S rather than at the next /clock, which the simulator sends
        only once this step is acknowledged."""
        if self._retry is not None and self._retry.is_canceled() and self.session.lagging():
            self._retries_left = RETRIES
            self._retry.reset()

    def _on_retry(self) -> None:
        self.retries += 1
        self._retries_left -= 1
        self._take_queued(self._polled_topics)
        if not self.session.lagging() or self._retries_left <= 0:
            self._retry.cancel()

    def _on_lost(self, topic: str, event) -> None:
        self.session.lost_event(topic, int(event.total_count_change))
        self.log().warning(f"{event.total_count_change} message(s) lost on {topic}")

    # -- timers ------------------------------------------------------------------------------
    def _flush(self) -> None:
        if self.session.before_clock and self.writer is not None:
            now = self.get_clock().now().nanoseconds
            if now:
                self._write_all(self.session.release(now))
        if self.writer is not None and self.session.state in (State.RECORDING, State.PAUSED):
            try:
                self.writer.flush()
            except BagWriteError as exc:
                self._fail(exc)

    def _status(self) -> DiagnosticArray:
        writer = self.writer
        file = ""
        if writer is not None and writer.current_file is not None:
            file = str(writer.current_file)
        stats = writer.stats if writer is not None else {}
        bag = str(self.bags[-1]) if self.bags else ""
        level, message, values = self.session.status(stats, bag, file)
        me = self.get_fully_qualified_name()
        status = Health(f"{me}: bag", me, level, message, values)
        return diagnostics_msg(self.get_clock().now().to_msg(), [status])

    def _publish_status(self) -> None:
        self._diagnostics.publish(self._status())

    def _write_final_status(self) -> None:
        """The final counts (losses included) into the bag, when it records /diagnostics."""
        writer = self.writer
        if self.session.state not in (State.RECORDING, State.PAUSED):
            return
        if not writer.has_topic(DIAGNOSTICS):
            return
        now = self.get_clock().now().nanoseconds or time.time_ns()
        try:
            writer.write(DIAGNOSTICS, serialize_message(self._status()), now, now)
        except BagWriteError as exc:
            self.log().warning(f"could not store the final status in the bag: {exc}")

    # -- services ----------------------------------------------------------------------------
    @staticmethod
    def _answer(response, success: bool, message: str):
        response.success = success
        response.message = message
        return response

    def _srv_start(self, _request, response):
        refusal = self.session.can_start()
        if refusal is not None:
            if self.writer is not None:
                refusal += f" to {self.bags[-1]}"
            return self._answer(response, False, refusal)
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
        self._take_queued()
        self._close_bag()
        if self.session.state is State.FAILED:
            return self._answer(response, False, f"recording failed: {self.session.failure}")
        self.session.stopped()
        return self._answer(response, True, f"bag {bag} closed")

    def _srv_pause(self, _request, response):
        refusal = self.session.pause()
        if refusal is not None:
            return self._answer(response, False, refusal)
        self.log().info("paused")
        return self._answer(response, True, "paused")

    def _srv_resume(self, _request, response):
        refusal = self.session.resume()
        if refusal is not None:
            return self._answer(response, False, refusal)
        self.log().info("resumed")
        return self._answer(response, True, "recording")

    def _srv_split(self, _request, response):
        if self.writer is None or self.session.state is State.FAILED:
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
