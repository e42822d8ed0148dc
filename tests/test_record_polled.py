"""A recorder paced by a simulator (recorder.step_topics with /clock) takes every topic
but /clock when /clock comes, so it runs one callback per step, not one per message; a step
message that comes after its /clock is still taken (the 1 ms look-again), and the bag
holds every message. In-process: the recorder node and a stand-in simulator node in
one rclpy context, over real DDS (the process-level tests are test_record_nodes and
test_experiment_complete)."""

from __future__ import annotations

import pytest
import rclpy
from harness import wait_until
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from snake_common.rclpy_private import OneThreadExecutor, Polled
from snake_record.recorder_node import RecorderNode
from std_msgs.msg import Header

STEPS = 40
DT_NS = 10_000_000
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


@pytest.fixture
def paced(tmp_path):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    recorder = RecorderNode(
        context=ctx,
        parameter_overrides=[
            Parameter("use_sim_time", value=True),
            Parameter("recorder.output", value=str(tmp_path / "bag")),
            Parameter("recorder.topics", value=["a", "b", "/clock"]),
            Parameter("recorder.step_topics", value=["a", "/clock"]),
        ],
    )
    sim = rclpy.create_node("stand_in_sim", namespace="/snake", context=ctx)
    executor = OneThreadExecutor(context=ctx)
    executor.add_node(recorder)
    executor.add_node(sim)
    try:
        yield recorder, sim, executor
    finally:
        executor.shutdown()
        recorder.destroy_node()
        sim.destroy_node()
        rclpy.shutdown(context=ctx)


def stamped(ns: int) -> Header:
    msg = Header(frame_id="x")
    msg.stamp.sec, msg.stamp.nanosec = divmod(ns, 10**9)
    return msg


def clock(ns: int) -> Clock:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 10**9)
    return msg


def run_steps(sim, executor, clock_first: bool) -> tuple[list[int], float]:
    """STEPS steps as kinematic_sim sends them (step topics, then /clock; or /clock
    first), each sent once the last was acknowledged: (the acknowledgements heard, the
    callbacks the executor ran per step)."""
    a = sim.create_publisher(Header, "a", 10)
    b = sim.create_publisher(Header, "b", 10)  # a topic that is recorded, not a step's
    tick = sim.create_publisher(Clock, "/clock", 10)
    acks: list[int] = []
    sim.create_subscription(
        Header, "step_received", lambda m: acks.append(m.stamp.sec * 10**9 + m.stamp.nanosec),
        LATCHED,
    )  # fmt: skip

    def spin_until(condition, what):
        wait_until(lambda: executor.spin_once(timeout_sec=0.01) or condition(), 20.0, what)

    def send(ns):
        for pub, msg in (
            ((tick, clock(ns)), (a, stamped(ns)), (b, stamped(ns)))
            if clock_first
            else ((a, stamped(ns)), (b, stamped(ns)), (tick, clock(ns)))
        ):
            pub.publish(msg)

    # As the sim at its start: repeat step 0 until the recorder has every named topic.
    spin_until(lambda: send(0) or acks, "the first acknowledgement")
    handlers = executor.lean_handlers  # one per callback the executor runs
    for k in range(1, STEPS + 1):
        send(k * DT_NS)
        spin_until(lambda k=k: acks and acks[-1] >= k * DT_NS, f"step {k} acknowledged")
    return acks, (executor.lean_handlers - handlers) / STEPS


def bag_counts(recorder) -> dict[str, list[int]]:
    recorder.finish()
    with AnyReader(recorder.bags) as reader:
        stamps: dict[str, list[int]] = {}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            at = msg.clock if conn.topic == "/clock" else msg.stamp
            stamps.setdefault(conn.topic, []).append(at.sec * 10**9 + at.nanosec)
    return stamps


def test_a_paced_recorder_wakes_once_per_step_and_records_every_message(paced):
    recorder, sim, executor = paced
    _, callbacks_per_step = run_steps(sim, executor, clock_first=False)
    polled = {t for t, s in recorder._subs.items() if isinstance(s.callback_group, Polled)}
    assert polled == {"/snake/a", "/snake/b"}
    # Without polling: a, b, /clock and rclpy's own /clock subscription, each a callback
    # the executor runs, and the stand-in's step_received one more. Polled: /clock's and
    # step_received's (and the discovery timer's now and then).
    assert callbacks_per_step <= 2.5, callbacks_per_step
    stamps = bag_counts(recorder)
    steps = [k * DT_NS for k in range(1, STEPS + 1)]
    for topic in ("/snake/a", "/snake/b", "/clock"):
        assert [s for s in stamps[topic] if s > 0] == steps, topic  # each once, in order


def test_a_step_message_after_its_clock_is_still_taken_and_acknowledged(paced):
    recorder, sim, executor = paced
    acks, _ = run_steps(sim, executor, clock_first=True)
    assert acks[-1] == STEPS * DT_NS
    assert recorder.retries > 0  # the look-again took them, not a later /clock
    stamps = bag_counts(recorder)
    steps = [k * DT_NS for k in range(1, STEPS + 1)]
    for topic in ("/snake/a", "/snake/b", "/clock"):
        assert [s for s in stamps[topic] if s > 0] == steps, topic
