"""The receiving ends of bench_view, each its own process, counting what arrives.

    view_peers.py bare TOPIC        a bare raw rclpy subscription (the reference)
    view_peers.py client URL TOPIC  a Foxglove WebSocket client of live_view

Each prints "ready" once it listens, then answers every line on stdin with its count.
"""

from __future__ import annotations

import contextlib
import sys
import threading

DEPTH = 1000  # live_view.queue_depth's default: both ends get the same subscription history


def bare(topic: str) -> None:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("bench_bare_subscriber")
    count = [0]

    def on_message(_data) -> None:
        count[0] += 1

    qos = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(JointState, topic, on_message, qos, raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=answer, args=(lambda: count[0],), daemon=True).start()
    print("ready", flush=True)
    # bench_view's SIGINT: rclpy's handler shuts the context down under spin_once.
    with contextlib.suppress(ExternalShutdownException):
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)


def client(url: str, topic: str) -> None:
    from snake_common.processes import wait_until
    from snake_view.testing import FoxgloveClient

    def connect() -> FoxgloveClient | None:
        try:
            return FoxgloveClient(url)
        except OSError:
            return None  # live_view may not listen yet

    fg = wait_until(connect, 30, f"live_view to listen at {url}", interval=0.1)
    with fg:
        wait_until(lambda: fg.has_channel(topic), 30, f"a channel {topic} at {url}")
        fg.subscribe(topic)
        print("ready", flush=True)
        answer(lambda: fg.count(topic))


def answer(count) -> None:
    for _line in sys.stdin:
        print(count(), flush=True)


if __name__ == "__main__":
    try:
        if sys.argv[1] == "bare":
            bare(sys.argv[2])
        else:
            client(sys.argv[2], sys.argv[3])
    except KeyboardInterrupt:  # bench_view's stop
        pass
