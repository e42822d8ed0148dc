"""live_view as a real process against a running kinematic_sim, watched by a Foxglove client.

The client (snake_view.testing) speaks the documented Foxglove WebSocket protocol and
shares no code with the live view; the CDR payloads are decoded by rosbags' deserializer from the
schema text the channel advertises (an independent reference decoder), and compared to what a
plain rclpy subscription in the test receives from the sim.
"""

from __future__ import annotations

import socket
import threading
from pathlib import Path

import pytest
from harness import wait_until
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, Range
from snake_record.schema import DefinitionSource
from snake_view.testing import FoxgloveClient
from visualization_msgs.msg import MarkerArray
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

pytestmark = pytest.mark.integration
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# Fast mode at real time: /clock runs (the server time) without loading a busy machine.
SIM_FAST = {"sim.mode": "fast", "sim.wait_for_commands": False, "sim.real_time_factor": 1.0}


def start_view(graph, **params):
    params = {"live_view.port": 0, "live_view.discovery_interval_s": 0.1, **params}
    proc = graph.start("live_view", params=params)
    match = proc.wait_for_output(r"live view on ws://([0-9.]+):(\d+)", timeout=30)
    return proc, f"ws://{match.group(1)}:{match.group(2)}", int(match.group(2))


def start_sim(graph):
    graph.start("kinematic_sim", params=SIM_FAST)
    graph.wait_for_topic("/snake/markers", timeout=30)
    graph.wait_for_topic("/clock", timeout=30)


def raw_probe(graph, topic: str, msg_type) -> list[bytes]:
    """The CDR bytes DDS delivers to a plain rclpy subscription in the test."""
    got: list[bytes] = []
    lock = threading.Lock()

    def store(data):
        with lock:
            got.append(data)

    graph._subscriptions.append(graph.subscription(msg_type, topic, store, RELIABLE, raw=True))
    return got


def decoder(channel: dict):
    """A rosbags deserializer built only from what the channel advertises."""
    assert channel["encoding"] == "cdr"
    assert channel["schemaEncoding"] == "ros2msg"
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(channel["schema"], channel["schemaName"]))
    return lambda payload: store.deserialize_cdr(payload, channel["schemaName"])


def stamp(msg) -> tuple[int, int]:
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def test_a_foxglove_client_sees_the_sims_topics_and_decodes_what_it_published(graph):
    start_sim(graph)
    probe = {
        "/snake/joint_states": raw_probe(graph, "/snake/joint_states", JointState),
        "/snake/markers": raw_probe(graph, "/snake/markers", MarkerArray),
    }
    clocks = graph.subscribe("/clock", Clock, RELIABLE)
    _proc, url, _port = start_view(graph)
    with FoxgloveClient(url) as client:
        wait_until(lambda: client.state.server_info, 10, "serverInfo")
        assert "time" in client.state.server_info["capabilities"]
        topics = ("/snake/joint_states", "/snake/markers", "/clock")
        wait_until(lambda: all(client.has_channel(t) for t in topics), 20, "the sim's channels")
        types = {"/snake/joint_states": "sensor_msgs/msg/JointState",
                 "/snake/markers": "visualization_msgs/msg/MarkerArray",
                 "/clock": "rosgraph_msgs/msg/Clock"}  # fmt: skip
        for topic, type_name in types.items():
            channel = client.channel(topic)
            assert channel["schemaName"] == type_name
            assert channel["schemaEncoding"] == "ros2msg"
            # the schema the recorder writes into bags, byte for byte
            assert channel["schema"] == DefinitionSource().get(type_name).text
        client.subscribe("/snake/joint_states", "/snake/markers")
        wait_until(
            lambda: (
                client.count("/snake/joint_states") >= 50 and client.count("/snake/markers") >= 3
            ),
            30,
            lambda: (
                f"messages (got {client.count('/snake/joint_states')} joint_states, "
                f"{client.count('/snake/markers')} markers)"
            ),
        )
        got = {t: client.snapshot(t) for t in probe}
        times = list(client.state.times)
        decode = {t: decoder(client.channel(t)) for t in probe}
    # The sim published each message once; the probe saw it too (reliable, subscribed first).
    wait_until(
        lambda: all(r.payload in set(probe[t]) for t in probe for r in got[t]),
        10,
        "every forwarded payload among the probe's",
    )
    for topic, msg_type in (("/snake/joint_states", JointState), ("/snake/markers", MarkerArray)):
        published = {}
        for data in list(probe[topic]):
            msg = deserialize_message(data, msg_type)
            published[stamp(msg.markers[0]) if topic.endswith("markers") else stamp(msg)] = msg
        for received in got[topic]:
            value = decode[topic](received.payload)
            if topic.endswith("joint_states"):
                ref = published[stamp(value)]
                assert list(value.name) == list(ref.name)
                assert value.position.tolist() == list(ref.position)
                assert value.velocity.tolist() == list(ref.velocity)
                assert value.effort.tolist() == list(ref.effort)
            else:
                ref = published[stamp(value.markers[0])]
                assert [(m.ns, m.id, m.type) for m in value.markers] == [
                    (m.ns, m.id, m.type) for m in ref.markers
                ]
                for mine, theirs in zip(value.markers, ref.markers, strict=True):
                    assert mine.header.frame_id == theirs.header.frame_id == "pipe"
                    p, q = mine.pose.position, theirs.pose.position
                    assert (p.x, p.y, p.z) == (q.x, q.y, q.z)
                    assert [(a.x, a.y) for a in mine.points] == [(a.x, a.y) for a in theirs.points]
    # Server time and log times are the sim's /clock, not the wall clock.
    sim_times = {c.clock.sec * 10**9 + c.clock.nanosec for c in list(clocks)}
    assert len(times) >= 3
    assert set(times[-3:]) <= sim_times, (times[-3:], sorted(sim_times)[-5:])
    assert {r.log_time for r in got["/snake/joint_states"]} <= sim_times


def test_a_new_simulation_starts_a_new_session_for_the_clients(graph):
    sim = graph.start("kinematic_sim", params=SIM_FAST)
    graph.wait_for_topic("/clock", timeout=30)
    _proc, url, _port = start_view(graph)
    with FoxgloveClient(url) as client:
        wait_until(lambda: client.has_channel("/clock"), 20, "the /clock channel")
        wait_until(lambda: client.state.times, 10, "server time")
        first = list(client.state.sessions)
        assert len(first) == 1
        assert sim.stop() == 0
        graph.start("kinematic_sim", params=SIM_FAST, name="kinematic_sim")
        # Its clock starts again at 0, behind the time the clients have: a new session,
        # so Foxglove drops the old time line instead of drawing both on one axis.
        wait_until(lambda: len(client.state.sessions) > 1, 30, "a new serverInfo session")
        assert client.state.sessions[-1] != first[0]


def test_new_topics_appear_and_topics_without_publishers_go(graph):
    _proc, url, _port = start_view(graph)
    with FoxgloveClient(url) as client:
        wait_until(lambda: client.state.server_info, 10, "serverInfo")
        pub = graph.publisher(Range, "/snake/late_range", RELIABLE)
        wait_until(lambda: client.has_channel("/snake/late_range"), 20, "the new topic's channel")
        assert client.channel("/snake/late_range")["schemaName"] == "sensor_msgs/msg/Range"
        client.subscribe("/snake/late_range")
        msg = Range(radiation_type=Range.INFRARED, range=0.375, max_range=0.75)  # exact in float32

        def delivered():
            pub.publish(msg)  # until the lazy subscription exists and has matched
            return client.count("/snake/late_range")

        wait_until(delivered, 20, "a message on the new topic", interval=0.05)
        value = decoder(client.channel("/snake/late_range"))(
            client.snapshot("/snake/late_range")[0].payload
        )
        assert (value.range, value.max_range, value.radiation_type) == (0.375, 0.75, 1)
        graph.destroy(pub)
        wait_until(
            lambda: "/snake/late_range" in client.state.withdrawn, 20, "the channel withdrawn"
        )


def test_only_the_chosen_topics_on_the_chosen_loopback_address(graph):
    start_sim(graph)
    _proc, url, port = start_view(
        graph, **{"live_view.topics": ["joint_states", "late"], "live_view.host": "127.0.0.2"}
    )
    assert url.startswith("ws://127.0.0.2:")
    assert listening_address(port) == "127.0.0.2"
    with FoxgloveClient(url) as client:
        wait_until(lambda: client.has_channel("/snake/joint_states"), 20, "joint_states")
        pub = graph.publisher(Range, "/snake/late", RELIABLE)
        # Offered in a poll after every sim topic existed: had it wanted any other, the
        # client would have got its advertise first.
        wait_until(lambda: client.has_channel("/snake/late"), 20, "the late topic")
        assert set(client.state.channels) == {"/snake/joint_states", "/snake/late"}
        graph.destroy(pub)


def test_by_default_it_listens_on_localhost_only(graph):
    _proc, url, port = start_view(graph)
    assert url.startswith("ws://127.0.0.1:")
    assert listening_address(port) == "127.0.0.1"


def listening_address(port: int) -> str:
    """The local address of the TCP socket listening on port (from /proc/net/tcp)."""
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, _remote, state = line.split()[1:4]
        address, local_port = local.split(":")
        if int(local_port, 16) == port and state == "0A":  # LISTEN
            return socket.inet_ntoa(bytes.fromhex(address)[::-1])
    raise AssertionError(f"nothing listens on port {port}")


def test_bad_client_input_and_connection_churn_leave_it_serving(graph):
    start_sim(graph)
    proc, url, _port = start_view(graph)
    with FoxgloveClient(url) as bad:
        wait_until(lambda: bad.has_channel("/snake/joint_states"), 20, "joint_states")
        bad.subscribe_channel_id(999_999)
        wait_until(lambda: bad.state.statuses, 10, "a status answer")
        assert "999999" in bad.state.statuses[0]["message"]
        for garbage in (
            "not json {",
            '{"op": "no-such-op"}',
            '{"op": "subscribe"}',
            '{"op": "subscribe", "subscriptions": [{"id": "x", "channelId": -1}]}',
            '{"op": "unsubscribe", "subscriptionIds": [424242]}',
            b"\xff\x00\x01garbage",
            b"",
        ):
            try:
                bad.send(garbage)
            except Exception:  # the server may hang up on a client that talks nonsense
                break
    # A client of the protocol's older name only (foxglove.websocket.v1) is refused at the
    # handshake: the SDK speaks foxglove.sdk.v1 (docs/live_view.md, Clients).
    with pytest.raises(InvalidStatus, match="400"):
        connect(url, subprotocols=["foxglove.websocket.v1"], proxy=None, open_timeout=10)
    assert proc.running()
    cycles = 150
    for i in range(cycles):
        client = FoxgloveClient(url)
        if i % 3 == 0:
            wait_until(lambda c=client: c.has_channel("/snake/joint_states"), 10, "joint_states")
            client.subscribe("/snake/joint_states")
        if i % 2:
            client.ws.socket.shutdown(socket.SHUT_RDWR)  # gone without a closing handshake
        client.close()
    assert proc.running()
    with FoxgloveClient(url) as client:
        wait_until(lambda: client.has_channel("/snake/joint_states"), 20, "joint_states")
        client.subscribe("/snake/joint_states")
        wait_until(
            lambda: client.count("/snake/joint_states") >= 20, 20, "joint_states after churn"
        )
    # Nobody watches any more: the lazy subscription is gone, none leaked by the churn.
    wait_until(
        lambda: graph.node.count_subscribers("/snake/joint_states") == 0,
        20,
        "the live view to drop its joint_states subscription",
    )
    assert "Traceback" not in proc.output()


def test_a_taken_port_or_a_bad_port_exits_with_a_one_line_reason(graph):
    _first, _url, port = start_view(graph)
    second = graph.start("live_view", params={"live_view.port": port}, name="second")
    third = graph.start("live_view", params={"live_view.port": 70000}, name="third")
    for proc in (second, third):
        proc.expected_exit = 1
        wait_until(lambda p=proc: not p.running(), 30, f"{proc.label} to exit")
        assert proc.popen.returncode == 1
    assert f"live_view: error: cannot listen on 127.0.0.1:{port}" in second.output()
    assert "Address already in use" in second.output()
    assert "live_view.port" in third.output()
    for proc in (second, third):
        assert "Traceback" not in proc.output()
