"""live_view: the graph, live in Foxglove, through the Foxglove SDK's WebSocket server.

Every topic of the graph (or a chosen set) becomes a channel with its ros2msg schema, the same
definition text the recorder writes into bags; a client watching a channel gets the CDR bytes of
a raw subscription as they are, without a decode. /clock is the server time while it runs
(kinematic_sim in fast mode). New topics appear by polling the graph, as the recorder finds them.
Everything that touches ROS runs in the executor's one thread; the SDK's server threads only
trigger a guard condition when a client (un)subscribes. docs/live_view.md.
"""

from __future__ import annotations

import functools
import ipaddress
import time

import foxglove
from foxglove.websocket import Capability
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from snake_common.node_main import run_node
from snake_common.params import ParamSpec
from snake_common.ros_params import declare
from snake_record.conversions import (
    declare_string_arrays,
    message_class,
    qos_from_rclpy,
    qos_to_rclpy,
)
from snake_record.errors import BagError
from snake_record.qos import adapt_request_to_offers
from snake_record.schema import DefinitionSource
from snake_record.selection import TopicSelection

from snake_view.server_time import AUTO, SOURCES, ServerTime, clock_ns_from_cdr
from snake_view.topics import CLOCK_TOPIC, GraphTopic, LiveViewError, TopicBook

NAME = "live_view"
DEFAULT_NAMESPACE = "/snake"
TICK_S = 0.05  # wall-time broadcasts while there is no /clock

SPECS = [
    ParamSpec(
        "live_view.port", 8765, "WebSocket port; 0 = any free one (logged)",
        min=0, max=65535, integer=True,
    ),
    ParamSpec(
        "live_view.host", "127.0.0.1",
        "address to listen on; 0.0.0.0 opens the view to the network (docs/live_view.md)",
    ),
    ParamSpec("live_view.include_hidden", False, "also offer hidden topics (a part starts with _)"),
    ParamSpec(
        "live_view.time_source", AUTO.value,
        "server time: auto = /clock while one is published, else wall time; wall = always wall",
        choices=SOURCES,
    ),
    ParamSpec(
        "live_view.discovery_interval_s", 0.25, "how often the graph is polled for topics",
        unit="s", min=0.01, max=60.0,
    ),
    ParamSpec(
        "live_view.queue_depth", 1000, "history depth of each subscription (as the recorder's)",
        min=1, max=100_000, integer=True,
    ),
    ParamSpec(
        "live_view.client_backlog", 1024,
        "messages buffered per client; a slow client loses the oldest beyond it",
        min=1, max=1_000_000, integer=True,
    ),
]  # fmt: skip
ARRAYS = {
    "live_view.topics": "topics to offer (absolute, or relative to the namespace); empty = all",
    "live_view.exclude": "topics never to offer",
}


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class SinkListener:
    """The SDK calls this from its own threads: only wake the executor (rclpy#255)."""

    def __init__(self, guard):
        self._guard = guard

    def on_subscribe(self, _client, _channel) -> None:
        self._guard.trigger()

    def on_unsubscribe(self, _client, _channel) -> None:
        self._guard.trigger()


class LiveViewNode(Node):
    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NAME, **kwargs)
        self.params = declare(self, SPECS, read_only=[s.name for s in SPECS])
        self.params.update(declare_string_arrays(self, ARRAYS))
        topics = tuple(self.resolve_topic_name(t) for t in self.params["live_view.topics"])
        self.book = TopicBook(
            TopicSelection(
                topics=topics,
                all=not topics,
                exclude=tuple(self.resolve_topic_name(t) for t in self.params["live_view.exclude"]),
                include_hidden=self.params["live_view.include_hidden"],
            )
        )
        self.time = ServerTime(self.params["live_view.time_source"])
        self.definitions = DefinitionSource()
        self._channels: dict[str, foxglove.Channel] = {}
        self._subs: dict[str, object] = {}
        self.forwarded = 0

        host, port = self.params["live_view.host"], self.params["live_view.port"]
        self._fg = foxglove.Context()  # our channels only, not the SDK's global ones
        guard = self.create_guard_condition(self._sync_subscriptions)
        try:
            self.server = foxglove.start_server(
                name=self.get_fully_qualified_name(),
                host=host,
                port=port,
                capabilities=[Capability.Time],
                supported_encodings=["cdr"],
                server_listener=SinkListener(guard),
                context=self._fg,
                message_backlog_size=self.params["live_view.client_backlog"],
            )
        except RuntimeError as exc:  # FoxgloveError: the port is taken, the host is unknown
            raise LiveViewError(f"cannot listen on {host}:{port}: {exc}") from None
        self.get_logger().info(
            f"live view on ws://{host}:{self.server.port} (Foxglove: Open connection, "
            "Foxglove WebSocket)"
        )
        if not is_loopback(host):
            self.get_logger().warning(
                f"listening on {host}: anyone who can reach this machine sees the graph"
            )
        self._discover()
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # the view runs in wall time
        self.create_timer(
            self.params["live_view.discovery_interval_s"], self._discover, clock=steady
        )
        self.create_timer(TICK_S, self._tick, clock=steady)

    # -- topics and channels ---------------------------------------------------------------
    def _graph(self) -> list[GraphTopic]:
        return [
            GraphTopic(name, tuple(types), self.count_publishers(name))
            for name, types in self.get_topic_names_and_types()
        ]

    def _discover(self) -> None:
        plan = self.book.plan(self._graph())
        for topic in plan.withdraw:
            self._withdraw(topic)
        for topic, type_name in plan.offer:
            self._offer(topic, type_name)
        self._sync_subscriptions()

    def _offer(self, topic: str, type_name: str) -> None:
        try:
            message_class(type_name)  # a raw subscription still needs the type support
            definition = self.definitions.get(type_name)
        except BagError as exc:
            self.get_logger().warning(f"not offering {topic}: {exc}")
            self.book.refuse(topic, (type_name,))
            return
        self._channels[topic] = foxglove.Channel(
            topic,
            schema=foxglove.Schema(
                name=type_name, encoding=definition.encoding, data=definition.text.encode()
            ),
            message_encoding="cdr",
            context=self._fg,
        )
        self.book.offer(topic, type_name)
        self.get_logger().info(f"offering {topic} [{type_name}]")

    def _withdraw(self, topic: str) -> None:
        self._unsubscribe(topic)
        channel = self._channels.pop(topic, None)
        if channel is not None:
            channel.close()
        self.book.withdraw(topic)
        if topic == CLOCK_TOPIC:
            self.time.clock_lost()
        self.get_logger().info(f"withdrew {topic}: no publisher")

    # -- subscriptions -----------------------------------------------------------------------
    def _sync_subscriptions(self) -> None:
        watched = {t for t, channel in self._channels.items() if channel.has_sinks()}
        add, drop = self.book.subscriptions(watched, set(self._subs))
        for topic in drop:
            self._unsubscribe(topic)
        for topic in add:
            self._subscribe(topic)

    def _subscribe(self, topic: str) -> None:
        publishers = self.get_publishers_info_by_topic(topic)
        request = adapt_request_to_offers([qos_from_rclpy(p.qos_profile) for p in publishers])
        callback = self._on_clock if topic == CLOCK_TOPIC else self._forward
        self._subs[topic] = self.create_subscription(
            message_class(self.book.offered[topic]),
            topic,
            functools.partial(callback, self._channels[topic]),
            qos_to_rclpy(request, depth=self.params["live_view.queue_depth"]),
            raw=True,
        )

    def _unsubscribe(self, topic: str) -> None:
        sub = self._subs.pop(topic, None)
        if sub is not None:
            self.destroy_subscription(sub)

    def _forward(self, channel, data: bytes, info: dict) -> None:
        received = info.get("received_timestamp") or time.time_ns()
        channel.log(data, log_time=self.time.log_time(received))
        self.forwarded += 1

    def _on_clock(self, channel, data: bytes, info: dict) -> None:
        try:
            clock_ns = clock_ns_from_cdr(data)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring a /clock message: {exc}", throttle_duration_sec=5)
        else:
            server_ns, back = self.time.on_clock(clock_ns, time.time_ns())
            if back:  # a new simulation: the clients' buffers are from another time line
                self.server.clear_session()
            if server_ns is not None:
                self.server.broadcast_time(server_ns)
        if channel.has_sinks():
            self._forward(channel, data, info)

    def _tick(self) -> None:
        server_ns = self.time.on_tick(time.time_ns())
        if server_ns is not None:
            self.server.broadcast_time(server_ns)

    def finish(self) -> None:
        for channel in self._channels.values():
            channel.close()
        self.server.stop()


def main(args=None) -> None:
    run_node(
        NAME,
        LiveViewNode,
        args,
        startup_errors=(LiveViewError, BagError),
        close=LiveViewNode.finish,
    )


if __name__ == "__main__":
    main()
