"""Every experiment kind at full fast-mode pace: the bag holds every message each publisher sent.

An independent raw subscriber (this test's probe) sees what each publisher sent, by its
sequence numbers (the publication_sequence_number of the message info, as
snake_record.loss counts them). It registers as a second consumer of the sim
(step_received, sim.consumers 2), so it is paced like the recorder and cannot lose
messages itself. The bag must hold exactly the probe's messages of each publisher, from
its first message on; only the startup repeats at sim time 0 (sent before the recorder
had met every publisher) may be missing before that, and at the very end up to END_SLACK
messages sent while the graph is being stopped (no longer paced: a process that exits
right after sending may not deliver to both subscribers). /diagnostics has several
publishers: they are told apart by their status name.
"""

import json
import subprocess
import threading

import pytest
from harness import wait_until
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from snake_record.bag import iter_messages
from snake_record.conversions import message_class
from snake_record.session import RecordingSession, State, TopicRecord
from std_msgs.msg import Header

pytestmark = pytest.mark.integration

NS = "/snake"
TOPICS = {
    f"{NS}/joint_commands": "sensor_msgs/msg/JointState",
    f"{NS}/joint_states": "sensor_msgs/msg/JointState",
    f"{NS}/module_states": "snake_msgs/msg/ModuleStateArray",
    f"{NS}/head_range": "sensor_msgs/msg/Range",
    f"{NS}/gait_state": "snake_msgs/msg/GaitState",
    f"{NS}/body_state": "snake_msgs/msg/BodyState",
    f"{NS}/markers": "visualization_msgs/msg/MarkerArray",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/clock": "rosgraph_msgs/msg/Clock",
}
STEP_TOPICS = (*(f"{NS}/{t}" for t in ("joint_states", "module_states", "head_range",
                                       "body_state")), "/clock")  # fmt: skip
END_SLACK = 3  # messages sent while the graph stops that one subscriber may miss
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def key(topic: str, data: bytes) -> str:
    """Which publisher: the topic, and for /diagnostics the status name."""
    if topic != "/diagnostics":
        return topic
    msg = deserialize_message(data, message_class(TOPICS[topic]))
    return f"{topic} {msg.status[0].name}"


def stamp(topic: str, data: bytes) -> float:
    msg = deserialize_message(data, message_class(TOPICS[topic]))
    t = msg.clock if topic == "/clock" else (msg.markers[0] if topic.endswith("markers")
                                             else msg).header.stamp  # fmt: skip
    return t.sec + 1e-9 * t.nanosec


class Probe:
    """Raw subscriptions on every recorded topic, paced as a step_received consumer."""

    def __init__(self, graph):
        self.seen: dict[str, list[tuple[int, str, bytes]]] = {t: [] for t in TOPICS}
        self.lock = threading.Lock()
        # As the recorder: no report before a message of every topic has come.
        self.session = RecordingSession(False, STEP_TOPICS, required=tuple(TOPICS))
        for topic in TOPICS:
            ones = 0 if topic == "/diagnostics" else 1
            self.session.add(topic, TopicRecord(TOPICS[topic], publishers=ones))
        self.session.state = State.PAUSED  # it keeps nothing itself, it only counts
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip
        self.ack = graph.publisher(Header, f"{NS}/step_received", latched)
        self.subs = {
            topic: graph.subscription(message_class(type_name), topic,
                                      lambda data, info, t=topic: self._on(t, data, info),
                                      RELIABLE, raw=True)
            for topic, type_name in TOPICS.items()
        }  # fmt: skip

    def _on(self, topic, data, info):
        with self.lock:
            self.seen[topic].append((info["publication_sequence_number"], topic, data))
            self.session.receive(topic, data, info, 0)
            acked = self.session.acknowledge() if topic in STEP_TOPICS else None
        if acked is not None:
            msg = Header(frame_id="/test_probe")
            msg.stamp.sec, msg.stamp.nanosec = divmod(acked, 1_000_000_000)
            self.ack.publish(msg)

    def count(self) -> int:
        with self.lock:
            return sum(map(len, self.seen.values()))

    def by_publisher(self, run: int = 0) -> dict[str, list[tuple[int, str, bytes]]]:
        """What each publisher sent in the run-th graph of the experiment (a friction
        experiment runs its calibration graph first: new processes, whose sequence
        numbers start again)."""
        out: dict[str, list] = {}
        with self.lock:
            for items in self.seen.values():
                for seq, t, data in items:
                    out.setdefault(key(t, data), []).append((seq, t, data))
        runs = {}
        for who, items in out.items():
            starts = [0] + [i for i in range(1, len(items)) if items[i][0] < items[i - 1][0]]
            if run < len(starts):
                end = starts[run + 1] if run + 1 < len(starts) else len(items)
                runs[who] = items[starts[run] : end]
        return runs


def bag_messages(bag) -> dict[str, list[tuple[int, str, bytes]]]:
    out: dict[str, list] = {}
    for _schema, channel, message in iter_messages(bag):
        if message.sequence == 0:
            continue  # the recorder's final status, written into the bag, not published
        data = bytes(message.data)
        out.setdefault(key(channel.topic, data), []).append((message.sequence, channel.topic, data))
    return out


def assert_same_run(who: str, a: list, b: list, a_name: str) -> list[int]:
    """a starts earlier (or with) b: what a has before b's first is startup at sim time 0."""
    first = b[0][0]
    early = [(t, d) for s, t, d in a if s < first]
    assert all(stamp(t, d) == 0.0 for t, d in early), (
        f"{who}: {a_name} has messages of the run before sequence {first}"
    )
    return [s for s, _, _ in a if s >= first]


def own_status(who: str) -> bool:
    """The recorder's own status: it records itself, which says nothing of a loss."""
    return who.startswith("/diagnostics") and who.endswith("recorder: bag")


def assert_complete(probe: Probe, bag, run: int = 0) -> None:
    recorded = bag_messages(bag)

    # The probe is stopped only now: let it take what is still on its way.
    def settled():
        now = probe.count()
        settled.counts.append(now)
        return len(settled.counts) > 25 and settled.counts[-25] == now  # 0.5 s unchanged

    settled.counts = []
    wait_until(settled, 30, "the probe to take the last messages", interval=0.02)
    sent = probe.by_publisher(run)
    assert probe.session.lost() == {t: 0 for t in sorted(TOPICS)}, "the probe itself lost some"
    checked = 0
    for who, items in sent.items():
        if own_status(who):
            continue
        seqs = [s for s, _, _ in items]
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), f"{who}: probe saw a gap"
        got = recorded.get(who, [])
        assert got, f"{who}: nothing recorded of {len(seqs)} sent"
        # Whichever subscriber met the publisher first saw a few more startup repeats.
        if got[0][0] > items[0][0]:
            assert_same_run(who, items, got, "the probe")
        else:
            assert_same_run(who, got, items, "the bag")
        # The run is paced; its end is not: what a node sends while the graph is being
        # stopped (the sim's last /clock repeats, the last commands and statuses) can
        # miss one of the two subscribers when its process exits before delivery. A few
        # such messages at the very end are allowed (END_SLACK), nothing in between.
        start, last = max(got[0][0], items[0][0]), min(got[-1][0], items[-1][0])
        assert abs(got[-1][0] - items[-1][0]) <= END_SLACK, f"{who}: the ends differ"
        in_bag = [s for s, _, _ in got if start <= s <= last]
        assert in_bag == [s for s in seqs if start <= s <= last], f"{who}: bag != sent"
        checked += len(got)
    assert checked > 0


@pytest.mark.parametrize(
    ("kind", "args"),
    [
        ("locomotion", ["--cycles", "1"]),
        ("friction", ["--speeds", "6,9,12"]),
        ("rectilinear", ["--cycles", "1", "--surfaces", "dry"]),
        (
            "stability",
            ["--curves", "cycloid", "--slopes", "0", "--pipes", "circular", "--voltages", "8"],
        ),
    ],
)
def test_every_message_sent_is_in_the_bag(graph, tmp_path, kind, args):
    probe = Probe(graph)
    out = tmp_path / "out"
    res = subprocess.run(
        [
            "snake-experiment",
            kind,
            "--out",
            str(out),
            "--jobs",
            "1",
            "--param",
            "sim.consumers:=2",
            # The bound is a safety net; on this shared 2-core machine a consumer (the
            # probe runs in the test process) can stall longer than the 2 s default.
            "--param",
            "sim.consumer_timeout:=10",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    # A late command (a lock timeout, on a loaded machine) breaks lockstep but loses nothing.
    kinds = {w["kind"] for w in summary["warnings"]}
    assert not kinds & {"lost_messages", "consumer_timeouts"}, summary["warnings"]
    bags = sorted(p.parent.name for p in out.glob("*/metadata.yaml"))
    # friction: its no-load calibration graph first, then the run, one after the other
    order = ["calibration", "bag"] if kind == "friction" else bags[:1]  # one graph, one bag
    assert bags == sorted(order)
    for run, name in enumerate(order):
        assert_complete(probe, out / name, run)


def test_every_message_sent_is_in_its_bag_on_a_reused_graph(graph, tmp_path):
    """Two sweep conditions on one graph (reset between them): each bag holds every
    message each publisher sent from the bag's first to its last, and the bags follow
    one another (what is sent between them, while the graph resets, is in neither)."""
    probe = Probe(graph)
    out = tmp_path / "out"
    res = subprocess.run(
        ["snake-experiment", "stability", "--out", str(out), "--workers", "1",
         "--param", "sim.consumers:=2", "--param", "sim.consumer_timeout:=10",
         "--curves", "cycloid", "--slopes", "0,30", "--pipes", "circular", "--voltages", "8"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr[-3000:]
    assert "resetting the graph" in res.stderr  # the second condition ran on the first's nodes
    summary = json.loads((out / "summary.json").read_text())
    kinds = {w["kind"] for w in summary["warnings"]}
    assert not kinds & {"lost_messages", "consumer_timeouts"}, summary["warnings"]
    names = [c["bag"] for c in summary["conditions"]]
    assert len(names) == 2

    def settled():
        now = probe.count()
        settled.counts.append(now)
        return len(settled.counts) > 25 and settled.counts[-25] == now

    settled.counts = []
    wait_until(settled, 30, "the probe to take the last messages", interval=0.02)
    assert probe.session.lost() == {t: 0 for t in sorted(TOPICS)}, "the probe itself lost some"
    sent = probe.by_publisher(0)  # one graph: every publisher's numbers run on
    ends: dict[str, int] = {}
    for name in names:
        recorded = bag_messages(out / name)
        for who, items in sent.items():
            if own_status(who) or who not in recorded:
                assert own_status(who) or who.startswith("/diagnostics"), f"{name}: no {who}"
                continue
            got = [s for s, _, _ in recorded[who]]
            if name == names[0]:
                # The first bag starts with the graph: the startup repeats at sim time 0,
                # sent before the probe had met every publisher, may be in the bag only.
                got = assert_same_run(who, recorded[who], items, name)
            first, last = got[0], got[-1]
            assert got == [s for s, _, _ in items if first <= s <= last], f"{name}: {who}"
            assert first > ends.get(who, 0), f"{who}: {name} overlaps the bag before"
            ends[who] = last
