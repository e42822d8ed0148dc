"""player: replays a bag into the graph with its original timing.

Rate factor, loop, start offset, topic filter and remap, /clock, pause/resume/step services, and
per-topic publisher QoS from the bag's offered_qos_profiles (rosbag2's rule). Messages are
published as the raw CDR bytes of the bag. A background thread keeps the schedule; the executor
thread serves the services and the /clock timer. Without loop the node exits when every message
is out and acknowledged.
"""

from __future__ import annotations

import threading
import time
from dataclasses import replace

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from snake_common.params import ParamSpec
from snake_common.rclpy_private import RCLError
from snake_common.ros_params import declare
from snake_common.stamps import split_nanoseconds
from std_srvs.srv import Trigger

from snake_record.bag import bag_metadata, iter_messages
from snake_record.conversions import declare_string_arrays, message_class, qos_to_rclpy
from snake_record.errors import BagConfigError, BagError
from snake_record.node_support import logger, run_node
from snake_record.playback import PlaybackClock, parse_remaps
from snake_record.qos import Durability, adapt_offer_to_recorded_offers
from snake_record.selection import TopicSelection

NAME = "player"
DEFAULT_NAMESPACE = "/snake"
SPECS = [
    ParamSpec("player.bag", "", "bag directory to play (required)"),
    ParamSpec("player.rate", 1.0, "playback speed factor", min=1e-3, max=1e3),
    ParamSpec("player.loop", False, "start again at the end"),
    ParamSpec(
        "player.start_offset", 0.0, "skip this much of the bag's start", unit="s", min=0.0, max=1e9
    ),
    ParamSpec("player.regex", "", "play only topics fully matching this regex"),
    ParamSpec(
        "player.clock_rate_hz",
        0.0,
        "publish /clock with the bag time at this rate; 0 = no",
        unit="Hz",
        min=0.0,
        max=1000.0,
    ),
    ParamSpec("player.start_paused", False, "wait for the resume (or step) service"),
    ParamSpec(
        "player.delay_s",
        0.0,
        "wait this long after start-up before playing",
        unit="s",
        min=0.0,
        max=3600.0,
    ),
    ParamSpec(
        "player.wait_for_subscribers",
        0,
        "before playing, wait until every publisher has this many subscriptions (10 s at most)",
        min=0,
        max=1000,
        integer=True,
    ),
    ParamSpec(
        "player.queue_depth",
        1000,
        "history depth of volatile publishers",
        min=1,
        max=1_000_000,
        integer=True,
    ),
]
ARRAYS = {
    "player.topics": "play only these topics (empty = all)",
    "player.exclude": "never play these topics",
    "player.remap": "rename topics, each '/from=/to'",
}
WAIT_FOR_SUBSCRIBERS_S = 10.0
ACK_TIMEOUT_S = 5.0


class PlayerNode(Node):
    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NAME, **kwargs)
        self.params = declare(self, SPECS, read_only=[s.name for s in SPECS])
        self.params.update(declare_string_arrays(self, ARRAYS))
        if not self.params["player.bag"]:
            raise BagConfigError("player.bag is required (the bag directory)")
        self.bag = self.params["player.bag"]
        self.metadata = bag_metadata(self.bag)
        topics = tuple(self.resolve_topic_name(t) for t in self.params["player.topics"])
        self.selection = TopicSelection(
            topics=topics,
            regex=self.params["player.regex"],
            all=not (topics or self.params["player.regex"]),
            exclude=tuple(self.resolve_topic_name(t) for t in self.params["player.exclude"]),
            include_hidden=True,
        )
        self.remaps = parse_remaps(self.params["player.remap"])
        self.publishers_by_topic = {}
        for info in self.metadata.topics:
            if not self.selection.wants(info.name):
                continue
            qos = adapt_offer_to_recorded_offers(info.offered_qos_profiles)
            if qos.durability != Durability.TRANSIENT_LOCAL:
                qos = replace(qos, depth=self.params["player.queue_depth"])
            target = self.remaps.get(info.name, info.name)
            try:
                msg_type = message_class(info.type)
            except BagError as exc:
                self.log().warning(f"not playing {info.name}: {exc}")
                continue
            self.publishers_by_topic[info.name] = self.create_publisher(
                msg_type, target, qos_to_rclpy(qos)
            )
            self.log().info(
                f"will play {info.name}"
                + (f" as {target}" if target != info.name else "")
                + f" [{info.type}] {qos.reliability}/{qos.durability}"
            )
        if not self.publishers_by_topic:
            raise BagConfigError(f"no topic of {self.bag} passes the topic filter")
        self.start_ns = self.metadata.starting_time_ns + int(
            self.params["player.start_offset"] * 1e9
        )
        self._cond = threading.Condition()
        # Bag time stands still until _prepare() is done (delay, waiting for subscribers).
        self._schedule = PlaybackClock(
            self.start_ns, time.monotonic_ns(), self.params["player.rate"], paused=True
        )
        self._step = False
        self._stop = False
        self.done = False
        self.published = 0
        self.error: BagError | None = None
        for action in ("pause", "resume", "step"):
            self.create_service(Trigger, f"~/{action}", getattr(self, f"_srv_{action}"))
        if self.params["player.clock_rate_hz"] > 0:
            self._clock_pub = self.create_publisher(ClockMsg, "/clock", 10)
            self.create_timer(
                1.0 / self.params["player.clock_rate_hz"],
                self._publish_clock,
                clock=Clock(clock_type=ClockType.STEADY_TIME),  # the player makes the clock
            )
        self._thread = threading.Thread(target=self._run, name="playback", daemon=True)
        self._thread.start()

    def log(self):
        return logger(self)

    # -- playback thread ---------------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._prepare()
            first = True
            while not self._stop:
                self._play_once(first)
                first = False
                if not self.params["player.loop"] or self._stop:
                    break
            with self._cond:  # /clock stands still from here on (never steps back)
                self._schedule.pause(time.monotonic_ns())
            if not self._stop:
                for publisher in self.publishers_by_topic.values():
                    publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
                self.log().info(f"playback finished: {self.published} messages")
        except BagError as exc:
            self.error = exc
        except RCLError as exc:
            if self.context.ok():  # after Ctrl-C the context is gone: that is no error
                self.error = BagError(f"publishing failed: {exc}")
        finally:
            self.done = True

    def _prepare(self) -> None:
        deadline = time.monotonic() + self.params["player.delay_s"]
        while not self._stop and time.monotonic() < deadline:
            time.sleep(0.01)
        wanted = self.params["player.wait_for_subscribers"]
        if wanted:
            give_up = time.monotonic() + WAIT_FOR_SUBSCRIBERS_S
            while not self._stop and time.monotonic() < give_up:
                counts = [p.get_subscription_count() for p in self.publishers_by_topic.values()]
                if min(counts) >= wanted:
                    break
                time.sleep(0.01)
            else:
                self.log().warning(f"playing without {wanted} subscriber(s) on every topic")

    def _play_once(self, first: bool) -> None:
        anchored = False
        for _schema, channel, message in iter_messages(self.bag, list(self.publishers_by_topic)):
            if message.log_time < self.start_ns:
                continue
            if not anchored:
                # The schedule starts once the first message is in hand: opening the file and
                # decompressing its first chunk must not delay it against the ones after.
                with self._cond:
                    now = time.monotonic_ns()
                    self._schedule.jump(self.start_ns, now)
                    if first and not self.params["player.start_paused"]:
                        self._schedule.resume(now)
                anchored = True
            if not self._wait_until_due(message.log_time):
                return
            self.publishers_by_topic[channel.topic].publish(bytes(message.data))
            self.published += 1

    def _wait_until_due(self, bag_ns: int) -> bool:
        with self._cond:
            while not self._stop:
                now = time.monotonic_ns()
                if self._schedule.paused:
                    if self._step:
                        self._step = False
                        self._schedule.jump(bag_ns, now)
                        return True
                    self._cond.wait(0.1)
                    continue
                due = self._schedule.wall_time(bag_ns)
                if due <= now:
                    return True
                self._cond.wait(min((due - now) / 1e9, 0.1))
        return False

    # -- services and timers -----------------------------------------------------------------
    def _publish_clock(self) -> None:
        with self._cond:
            bag_now = self._schedule.bag_time(time.monotonic_ns())
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = split_nanoseconds(bag_now)
        self._clock_pub.publish(msg)

    def _srv_pause(self, _request, response):
        with self._cond:
            self._schedule.pause(time.monotonic_ns())
            self._cond.notify_all()
        response.success, response.message = True, "paused"
        return response

    def _srv_resume(self, _request, response):
        with self._cond:
            self._schedule.resume(time.monotonic_ns())
            self._cond.notify_all()
        response.success, response.message = True, "playing"
        return response

    def _srv_step(self, _request, response):
        with self._cond:
            if not self._schedule.paused:
                response.success, response.message = False, "step needs the player paused"
                return response
            self._step = True
            self._cond.notify_all()
        response.success, response.message = True, "published the next message"
        return response

    def finish(self) -> int:
        """Stop the playback thread; the exit code (always 0: errors surface as exceptions)."""
        with self._cond:
            self._stop = True
            self._cond.notify_all()
        self._thread.join(timeout=ACK_TIMEOUT_S + 1.0)
        return 0


def main(args=None) -> None:
    run_node(NAME, PlayerNode, args)


if __name__ == "__main__":
    main()
