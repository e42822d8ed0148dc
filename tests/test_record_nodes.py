"""recorder and player as real processes over real DDS; bags checked by rosbags."""

from __future__ import annotations

import copy
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from harness import wait_until
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from samples import sample_messages
from sensor_msgs.msg import JointState, Range
from snake_record.bag import read_messages
from snake_record.metadata import read_metadata
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

pytestmark = pytest.mark.integration
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
BEST_EFFORT = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)


def standard_messages() -> dict[str, object]:
    """The standard types of the docs/design.md topic table, on test topics."""
    js = JointState(name=["rev_1", "lin_1"], position=[0.3, 0.02], velocity=[0.1, 0.0])
    js.header.frame_id = "pipe"
    marker = Marker(ns="body", id=3, type=Marker.CUBE, action=Marker.ADD)
    marker.scale.x = 0.13
    marker.color.a = 1.0
    diag = DiagnosticArray(
        status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name="bus", message="slow",
                                 values=[KeyValue(key="rx_errors", value="3")])]
    )  # fmt: skip
    clock = Clock()
    clock.clock.sec = 12
    return {
        "sample/joint_states": js,
        "sample/head_range": Range(
            radiation_type=Range.INFRARED, range=0.375, max_range=1.5
        ),  # exact in float32
        "sample/markers": MarkerArray(markers=[marker, marker]),
        "sample/diagnostics": diag,
        "sample/clock": clock,
    }


def variant(msg, i: int):
    """A copy of msg that differs per index i, so order and content are both checked."""
    out = copy.deepcopy(msg)
    if hasattr(out, "header"):
        out.header.stamp.sec = 1000 + i
    elif hasattr(out, "clock"):
        out.clock.nanosec = i
    elif hasattr(out, "markers"):
        out.markers[0].id = i
    else:
        field = next(f for f, t in out.get_fields_and_field_types().items() if "int" in t)
        setattr(out, field, i)
    return out


def raw_recorder(graph, topics: dict[str, type], qos=RELIABLE) -> dict[str, list[bytes]]:
    """Raw subscriptions in the test process: the bytes DDS delivers, per topic, in order."""
    got: dict[str, list[bytes]] = {t: [] for t in topics}
    for topic, msg_type in topics.items():
        graph._subscriptions.append(
            graph.subscription(
                msg_type, topic, lambda data, t=topic: got[t].append(data), qos, raw=True
            )
        )
    return got


class Stream:
    """Publishes publish(i) for i = 0, 1, ... at rate_hz in a thread while in the with block."""

    def __init__(self, publish, rate_hz: float):
        self.publish = publish
        self.period = 1.0 / rate_hz
        self.count = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            self.publish(self.count)
            self.count += 1
            self._stop.wait(self.period)  # pacing of the stream, not synchronisation

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(5)


def aligned(data: bytes) -> bytes:
    return data + bytes(-len(data) % 4)


def status_values(graph, predicate, timeout=15.0) -> dict[str, str]:
    """The recorder's /diagnostics key-values once predicate(values) holds."""
    msg = graph.wait_for_message(
        "/diagnostics",
        DiagnosticArray,
        lambda m: any(
            s.name.startswith("/snake/recorder") and predicate({v.key: v.value for v in s.values})
            for s in m.status
        ),
        timeout=timeout,
    )
    (status,) = [s for s in msg.status if s.name.startswith("/snake/recorder")]
    return {v.key: v.value for v in status.values}


def start_recorder(graph, bag: Path, topics: list[str], **params):
    base = {"recorder.output": str(bag), "recorder.topics": topics,
            "recorder.diagnostics_period_s": 0.2}  # fmt: skip
    base.update(params)
    proc = graph.start("recorder", params=base)
    proc.wait_for_output("recording to", timeout=20)
    return proc


def wait_subscribed(proc, topics, timeout=20.0):
    for topic in topics:
        proc.wait_for_output(f"subscribed to {topic} ", timeout=timeout)


def rosbags_decode(bag: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for connection, _t, raw in reader.messages():
            out.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return out


def test_round_trip_of_every_type_gives_the_same_bytes_in_order(graph, tmp_path):
    messages = {"/" + k: v for k, v in {**sample_messages(), **standard_messages()}.items()}
    types = {t: type(m) for t, m in messages.items()}
    count = 4
    publishers = {t: graph.publisher(types[t], t, RELIABLE) for t in messages}
    reference = raw_recorder(graph, types)
    bag = tmp_path / "roundtrip"
    recorder = start_recorder(graph, bag, sorted(messages), **{"recorder.compression": "lz4"})
    wait_subscribed(recorder, messages)
    for topic, pub in publishers.items():
        wait_until(lambda p=pub: p.get_subscription_count() >= 2, 10, f"recorder on {topic}")
    for i in range(count):
        for topic, pub in publishers.items():
            pub.publish(variant(messages[topic], i))
    total = count * len(messages)
    wait_until(lambda: sum(map(len, reference.values())) == total, 10, "the reference copies")
    values = status_values(graph, lambda v: v.get("messages") == str(total))
    assert values["lost"] == "0" and values["state"] == "recording"
    assert all(values[f"{t} messages"] == str(count) for t in messages)
    assert recorder.stop() == 0

    recorded: dict[str, list[bytes]] = {}
    for m in read_messages(bag):
        recorded.setdefault(m.topic, []).append(m.data)
    # Between processes Fast DDS delivers the CDR padded with zeros to a multiple of 4 bytes
    # (the test's own subscription shares the publisher's process and gets it unpadded).
    assert recorded == {t: [aligned(d) for d in v] for t, v in reference.items()}
    # rosbags decodes every message with the schemas (and hashes) of the bag alone.
    decoded = rosbags_decode(bag)
    assert {t: len(v) for t, v in decoded.items()} == {t: count for t in messages}
    for topic, items in recorded.items():
        for i, data in enumerate(items):
            assert deserialize_message(data, types[topic]) == variant(messages[topic], i)

    replayed = raw_recorder(graph, types)
    player = graph.start(
        "player", params={"player.bag": str(bag), "player.wait_for_subscribers": 1}
    )
    wait_until(lambda: sum(map(len, replayed.values())) == total, 30, "the replayed messages")
    wait_until(lambda: not player.running(), 20, "the player to finish")
    assert player.popen.returncode == 0
    assert replayed == recorded


def test_kill_9_loses_at_most_the_flush_interval_and_recover_restores_the_rest(graph, tmp_path):
    flush = 0.5
    rate_hz = 200.0
    bag = tmp_path / "killed"
    pub = graph.publisher(JointState, "/snake/joint_states", RELIABLE)
    recorder = start_recorder(
        graph, bag, ["/snake/joint_states"], **{"recorder.flush_interval_s": flush}
    )
    wait_subscribed(recorder, ["/snake/joint_states"])
    wait_until(lambda: pub.get_subscription_count() >= 1, 10, "the recorder's subscription")
    stream = Stream(lambda i: pub.publish(JointState(name=["seq"], position=[float(i)])), rate_hz)
    with stream:
        status_values(graph, lambda v: int(v.get("messages", 0)) >= 3 * rate_hz * flush)
        recorder.popen.kill()  # SIGKILL: no handler runs, nothing is finished
        killed_at = time.time_ns()
        recorder.popen.wait(10)
    recorder.expected_exit = -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()

    result = subprocess.run(["snake-bag", "recover", str(bag)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    got = list(read_messages(bag))
    seqs = [deserialize_message(m.data, JointState).position[0] for m in got]
    assert seqs == [float(s) for s in range(int(seqs[0]), int(seqs[0]) + len(seqs))]  # no gaps
    # Everything received more than one flush interval (+ scheduling slack) before the kill
    # is in the bag.
    slack = 0.25
    assert got[-1].log_time_ns >= killed_at - (flush + slack) * 1e9
    assert read_metadata(bag).message_count == len(got)
    assert len(rosbags_decode(bag)["/snake/joint_states"]) == len(got)


def test_services_pause_resume_split_stop_start(graph, tmp_path):
    bag = tmp_path / "svc"
    recorder = start_recorder(graph, bag, [], **{"recorder.regex": "/svc/.*"})
    # The topic appears after the recorder started: found by discovery.
    pub = graph.publisher(JointState, "/svc/joint_states", RELIABLE)
    wait_subscribed(recorder, ["/svc/joint_states"])
    wait_until(lambda: pub.get_subscription_count() >= 1, 10, "the recorder's subscription")

    def batch(start: int) -> None:
        for i in range(start, start + 10):
            pub.publish(JointState(name=["seq"], position=[float(i)]))

    def call(action: str) -> Trigger.Response:
        return graph.call(f"/snake/recorder/{action}", Trigger, timeout=10)

    batch(0)
    status_values(graph, lambda v: v.get("messages") == "10")
    assert call("pause").success
    assert not call("pause").success  # already paused: refused, says why
    batch(10)
    status_values(graph, lambda v: v.get("not recorded (paused or stopped)") == "10")
    assert call("resume").success
    batch(20)
    status_values(graph, lambda v: v.get("messages") == "20")
    split = call("split")
    assert split.success and "svc_1.mcap" in split.message
    batch(30)
    status_values(graph, lambda v: v.get("messages") == "30")
    assert call("stop").success
    assert (bag / "metadata.yaml").exists()
    assert not call("stop").success
    started = call("start")
    assert started.success and "svc_2" in started.message
    batch(40)
    status_values(graph, lambda v: v.get("messages") == "10" and v.get("state") == "recording")
    assert recorder.stop() == 0

    def seqs(path: Path) -> list[int]:
        return [
            int(deserialize_message(m.data, JointState).position[0]) for m in read_messages(path)
        ]

    assert seqs(bag) == list(range(10)) + list(range(20, 40))
    assert [f.message_count for f in read_metadata(bag).files] == [20, 10]
    assert len(rosbags_decode(bag)["/svc/joint_states"]) == 30  # both files of the split bag
    assert seqs(tmp_path / "svc_2") == list(range(40, 50))
    assert len(rosbags_decode(tmp_path / "svc_2")["/svc/joint_states"]) == 10


def test_qos_is_adapted_to_publishers_and_offered_again_by_the_player(graph, tmp_path):
    latched = graph.publisher(Range, "/q/latched", LATCHED)
    latched.publish(Range(range=0.5))  # before the recorder exists: only transient local gets it
    lossy = graph.publisher(JointState, "/q/lossy", BEST_EFFORT)
    bag = tmp_path / "qos"
    recorder = start_recorder(graph, bag, ["/q/latched", "/q/lossy"])
    wait_subscribed(recorder, ["/q/latched", "/q/lossy"])
    wait_until(lambda: lossy.get_subscription_count() >= 1, 10, "the recorder's subscription")
    # Best effort may drop: keep publishing until the recorder has some.
    with Stream(lambda i: lossy.publish(JointState(name=[str(i)])), rate_hz=100.0):
        status_values(graph, lambda v: int(v.get("/q/lossy messages", 0)) >= 3
                      and v.get("/q/latched messages") == "1")  # fmt: skip
    assert "reliable/transient_local" in recorder.output().split("subscribed to /q/latched")[1]
    assert recorder.stop() == 0
    meta = read_metadata(bag)
    assert meta.topic("/q/latched").offered_qos_profiles[0].durability == "transient_local"
    assert meta.topic("/q/lossy").offered_qos_profiles[0].reliability == "best_effort"
    assert meta.topic("/q/lossy").type_description_hash.startswith("RIHS01_")

    player = graph.start("player", params={"player.bag": str(bag), "player.start_paused": True})
    player.wait_for_output("will play /q/lossy", timeout=20)

    def player_qos(topic):
        infos = [
            i for i in graph.node.get_publishers_info_by_topic(topic) if i.node_name == "player"
        ]
        return infos[0].qos_profile if infos else None

    wait_until(lambda: player_qos("/q/lossy") and player_qos("/q/latched"), 10, "player endpoints")
    assert player_qos("/q/lossy").reliability == ReliabilityPolicy.BEST_EFFORT
    assert player_qos("/q/latched").durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert player.stop() == 0


def make_bag(path: Path, n: int = 20, dt_ns: int = 50_000_000) -> list[tuple[int, bytes]]:
    """A bag written by the core with known stamps: /p/a n messages, /p/b n // 2."""
    from snake_record.bag_writer import BagWriter
    from snake_record.qos import Qos
    from snake_record.schema import DefinitionSource
    from test_record_writer import joint_state

    source = DefinitionSource()
    writer = BagWriter(path)
    writer.open()
    for topic in ("/p/a", "/p/b"):
        writer.add_topic(topic, "sensor_msgs/msg/JointState",
                         source.get("sensor_msgs/msg/JointState"), [Qos()])  # fmt: skip
    t0 = 1_700_000_000 * 10**9
    sent = []
    for i in range(n):
        writer.write("/p/a", joint_state(i), t0 + i * dt_ns)
        sent.append((t0 + i * dt_ns, joint_state(i)))
        if i % 2:
            writer.write("/p/b", joint_state(100 + i), t0 + i * dt_ns + 1)
    writer.close()
    return sent


def test_player_rate_offset_filter_remap_and_clock(graph, tmp_path):
    bag = tmp_path / "play"
    sent = make_bag(bag)
    stamps: list[int] = []
    got: list[bytes] = []

    def on_a(data, info):
        got.append(data)
        stamps.append(info["received_timestamp"])

    graph._subscriptions.append(graph.subscription(JointState, "/q/a", on_a, RELIABLE, raw=True))
    others = raw_recorder(graph, {"/p/a": JointState, "/p/b": JointState})
    clocks = graph.subscribe("/clock", Clock)
    rate = 4.0
    player = graph.start(
        "player",
        params={
            "player.bag": str(bag), "player.rate": rate, "player.start_offset": 0.25,
            "player.topics": ["/p/a"], "player.remap": ["/p/a=/q/a"],
            "player.clock_rate_hz": 50.0, "player.wait_for_subscribers": 1,
        },
    )  # fmt: skip
    expected = [data for t, data in sent if t >= sent[0][0] + 250_000_000]
    wait_until(lambda: len(got) == len(expected), 20, lambda: f"{len(expected)} on /q/a")
    wait_until(lambda: not player.running(), 20, "the player to finish")
    assert player.popen.returncode == 0
    assert got == expected
    assert others == {"/p/a": [], "/p/b": []}
    # Original spacing divided by the rate: 50 ms at 4x = 12.5 ms (1x would be 50). The median
    # gap, as the first sample may wait for the subscriber's side of the DDS match.
    gap = float(np.median(np.diff(stamps))) / 1e9
    assert 0.5 * 0.0125 < gap < 2 * 0.0125
    bag_times = [c.clock.sec * 10**9 + c.clock.nanosec for c in clocks]
    assert bag_times and bag_times == sorted(bag_times)
    assert sent[0][0] + 250_000_000 <= bag_times[0] and bag_times[-1] <= sent[-1][0] + 10**8


def test_player_step_resume_and_loop(graph, tmp_path):
    bag = tmp_path / "step"
    sent = make_bag(bag, n=6, dt_ns=10_000_000)
    got = raw_recorder(graph, {"/p/a": JointState})["/p/a"]
    player = graph.start(
        "player",
        params={"player.bag": str(bag), "player.start_paused": True, "player.loop": True,
                "player.topics": ["/p/a"]},
    )  # fmt: skip
    player.wait_for_output("will play /p/a", timeout=20)
    graph.wait_for_service("/snake/player/step", Trigger, timeout=10)
    wait_until(lambda: graph.node.count_publishers("/p/a") >= 1, 10, "the player's publisher")
    for k in range(1, 4):
        assert graph.call("/snake/player/step", Trigger).success
        wait_until(lambda k=k: len(got) >= k, 10, f"{k} stepped message(s)")
    assert got == [data for _, data in sent[:3]]
    assert graph.call("/snake/player/resume", Trigger).success
    assert not graph.call("/snake/player/step", Trigger).success  # only while paused
    wait_until(lambda: len(got) >= 2 * len(sent), 20, "a second loop")
    assert got[: 2 * len(sent)] == [data for _, data in sent] * 2
    assert player.stop() == 0


def test_sigterm_finishes_the_bag(graph, tmp_path):
    bag = tmp_path / "term"
    pub = graph.publisher(JointState, "/snake/joint_states", RELIABLE)
    recorder = start_recorder(  # a relative topic name: in the node's namespace /snake
        graph, bag, ["joint_states"], **{"recorder.custom_data": ["operator=ana", "run=7"]}
    )
    wait_subscribed(recorder, ["/snake/joint_states"])
    wait_until(lambda: pub.get_subscription_count() >= 1, 10, "the recorder's subscription")
    for i in range(50):
        pub.publish(JointState(name=["seq"], position=[float(i)]))
    status_values(graph, lambda v: v.get("messages") == "50")
    assert recorder.stop(sig=signal.SIGTERM) == 0
    assert read_metadata(bag).message_count == 50
    assert read_metadata(bag).custom_data == {"operator": "ana", "run": "7"}
    assert len(rosbags_decode(bag)["/snake/joint_states"]) == 50


def test_with_no_selection_the_recorder_takes_the_stacks_topics(graph, tmp_path):
    """`recorder --ros-args -p recorder.output:=X` (the README's hand-started graph)
    records docs/design.md's topic table in its namespace, and nothing else."""
    bag = tmp_path / "manual"
    stack = graph.publisher(JointState, "/snake/joint_states", RELIABLE)
    other = graph.publisher(JointState, "/snake/not_in_the_table", RELIABLE)
    recorder = graph.start("recorder", params={"recorder.output": str(bag)})
    recorder.wait_for_output("recording to", timeout=20)
    wait_subscribed(recorder, ["/snake/joint_states"])
    wait_until(lambda: stack.get_subscription_count() >= 1, 10, "the recorder's subscription")
    for i in range(5):
        stack.publish(JointState(name=["seq"], position=[float(i)]))
        other.publish(JointState(name=["seq"], position=[float(i)]))
    status_values(graph, lambda v: v.get("/snake/joint_states messages") == "5")
    assert recorder.stop() == 0
    # its own status on /diagnostics is in the table too
    assert set(rosbags_decode(bag)) == {"/snake/joint_states", "/diagnostics"}
    assert "subscribed to /snake/not_in_the_table" not in recorder.output()


def test_bad_output_and_bad_parameters_exit_with_a_clear_error(graph, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    cases = [
        ({"recorder.output": str(blocker / "bag"), "recorder.all": True}, "cannot create bag"),
        ({"recorder.output": str(tmp_path / "c"), "recorder.all": True,
          "recorder.compression": "gzip"}, "compression"),
        ({"recorder.output": str(tmp_path / "d"), "recorder.all": True,
          "recorder.custom_data": ["no equals sign"]}, "key=value"),
    ]  # fmt: skip
    for params, reason in cases:
        proc = graph.start("recorder", params=params)
        wait_until(lambda p=proc: not p.running(), 20, "the recorder to exit")
        graph.processes.remove(proc)  # judged here: a non-zero exit is the point
        assert proc.popen.returncode == 1, proc.output()
        assert reason in proc.output() and "Traceback" not in proc.output()
    player = graph.start("player", params={"player.bag": str(tmp_path / "absent")})
    wait_until(lambda: not player.running(), 20, "the player to exit")
    graph.processes.remove(player)
    assert player.popen.returncode == 1 and "Traceback" not in player.output()
    assert "absent" in player.output()


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_split_bags_of_the_recorder_are_read_by_rosbags(graph, tmp_path, compression):
    bag = tmp_path / "split"
    pub = graph.publisher(JointState, "/snake/joint_states", RELIABLE)
    recorder = start_recorder(
        graph, bag, ["/snake/joint_states"],
        **{"recorder.compression": compression, "recorder.max_bag_size": 4096,
           "recorder.chunk_size": 1024},
    )  # fmt: skip
    wait_subscribed(recorder, ["/snake/joint_states"])
    wait_until(lambda: pub.get_subscription_count() >= 1, 10, "the recorder's subscription")
    sent = [JointState(name=["rev_1", "lin_1"], position=[0.01 * i, 0.0]) for i in range(300)]
    for msg in sent:
        pub.publish(msg)
    status_values(graph, lambda v: v.get("messages") == "300")
    assert recorder.stop() == 0
    meta = read_metadata(bag)
    assert len(meta.files) >= 3 and sum(f.message_count for f in meta.files) == 300
    decoded = rosbags_decode(bag)["/snake/joint_states"]
    assert [list(m.position) for m in decoded] == [list(m.position) for m in sent]


FULL_DISK = (
    "import os, resource, signal, sys\n"
    "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # kept across exec: write() gets EFBIG\n"
    "resource.setrlimit(resource.RLIMIT_FSIZE, (40000, 40000))\n"
    "os.execvp('recorder', ['recorder', *sys.argv[1:]])\n"
)


def test_a_full_disk_while_recording_is_reported_and_earlier_files_stay_readable(graph, tmp_path):
    # The file size limit of the process stands in for a full disk (same failing write()).
    bag = tmp_path / "full"
    pub = graph.publisher(JointState, "/snake/joint_states", RELIABLE)
    args = ["--ros-args", "-p", f"recorder.output:={bag}",
            "-p", "recorder.topics:=[/snake/joint_states]", "-p", "recorder.compression:=none",
            "-p", "recorder.diagnostics_period_s:=0.2", "-p", "recorder.flush_interval_s:=0.1"]  # fmt: skip
    recorder = graph.start(sys.executable, "-c", FULL_DISK, *args, ros=False)
    recorder.wait_for_output("subscribed to /snake/joint_states", timeout=20)
    wait_until(lambda: pub.get_subscription_count() >= 1, 10, "the recorder's subscription")
    for part in range(2):  # two small files, closed by the split service
        for _ in range(5):
            pub.publish(JointState(name=["early"], position=[float(part)]))
        status_values(graph, lambda v, n=5 * (part + 1): v.get("messages") == str(n))
        assert graph.call("/snake/recorder/split", Trigger).success
    big = JointState(name=[f"j{i}" for i in range(100)], position=[1.0] * 100)
    with Stream(lambda _i: pub.publish(big), rate_hz=200.0):
        msg = graph.wait_for_message(
            "/diagnostics", DiagnosticArray,
            lambda m: any(s.level == DiagnosticStatus.ERROR for s in m.status), timeout=30,
        )  # fmt: skip
    (status,) = msg.status
    assert "full_2.mcap" in status.message and "File too large" in status.message
    recorder.expected_exit = 1
    assert recorder.stop() == 1
    assert "recording stopped: writing" in recorder.output()
    assert "Traceback" not in recorder.output()
    for path in (bag / "full_0.mcap", bag / "full_1.mcap"):  # complete as they are
        with AnyReader([path]) as reader:
            assert sum(1 for _ in reader.messages()) == 5


def test_messages_the_recorder_misses_are_counted_as_lost(graph, tmp_path):
    # A subscription history of 1 cannot hold a burst: samples are overwritten before the
    # callback takes them. The publisher's sequence numbers show how many.
    bag = tmp_path / "lossy"
    pub = graph.publisher(JointState, "/snake/joint_states", RELIABLE)
    recorder = start_recorder(graph, bag, ["/snake/joint_states"], **{"recorder.queue_depth": 1})
    wait_subscribed(recorder, ["/snake/joint_states"])
    wait_until(lambda: pub.get_subscription_count() >= 1, 10, "the recorder's subscription")
    pub.publish(JointState(name=["first"]))  # sequence 1, received before the burst
    status_values(graph, lambda v: v.get("messages") == "1")
    burst = 3000
    for i in range(burst):
        pub.publish(JointState(name=["seq"], position=[float(i)]))
    # Reliable: the last sample always arrives, so received + lost reaches all of them.
    values = status_values(
        graph, lambda v: int(v.get("messages", 0)) + int(v.get("lost", 0)) == burst + 1
    )
    assert values["state"] == "recording" and int(values["lost"]) > 0
    assert recorder.stop() == 0
    from mcap.reader import make_reader

    with open(bag / "lossy_0.mcap", "rb") as f:
        sequences = [m.sequence for _, _, m in make_reader(f).iter_messages()]
    assert sequences[0] == 1 and sequences[-1] == burst + 1
    assert burst + 1 - len(sequences) == int(values["lost"])


def test_with_sim_time_log_time_is_the_graph_clock(graph, tmp_path):
    bag = tmp_path / "sim"
    clock_pub = graph.publisher(Clock, "/clock", 10)
    sim_start = 1_000_000_000_000  # 1000 s of sim time, far from the wall clock

    def tick(i):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(sim_start + i * 10_000_000, 10**9)
        clock_pub.publish(msg)

    recorder = start_recorder(graph, bag, ["/snake/joint_states"], use_sim_time=True)
    # The topic appears later and there is no /clock yet: discovery runs on the wall clock.
    pub = graph.publisher(JointState, "/snake/joint_states", RELIABLE)
    wait_subscribed(recorder, ["/snake/joint_states"])
    wait_until(lambda: pub.get_subscription_count() >= 1, 10, "the recorder's subscription")
    for i in range(5):  # before any /clock: sim time is still 0
        pub.publish(JointState(name=["seq"], position=[float(i)]))
    pub.wait_for_all_acked()
    with Stream(tick, rate_hz=100.0):
        graph.wait_for_message(  # the recorder's status is stamped with sim time: it has /clock
            "/diagnostics", DiagnosticArray, lambda m: m.header.stamp.sec >= sim_start // 10**9
        )
        for i in range(5, 20):
            pub.publish(JointState(name=["seq"], position=[float(i)]))
        status_values(graph, lambda v: v.get("messages") == "20")
    assert recorder.stop() == 0
    got = list(read_messages(bag))
    assert [deserialize_message(m.data, JointState).position[0] for m in got] == [
        float(i) for i in range(20)
    ]
    # The early ones carry the first sim time the recorder saw, none is stamped 0.
    assert all(sim_start <= m.log_time_ns < sim_start + 600 * 10**9 for m in got)
