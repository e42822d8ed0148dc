"""SpinThread: entity changes from other threads never overlap the executor's work."""

from __future__ import annotations

import contextlib
import sys
import threading
from pathlib import Path

import pytest
import rclpy
from harness import ProcessError, wait_until
from rclpy.executors import SingleThreadedExecutor
from snake_common.spin_thread import SpinThread, SpunNode
from std_msgs.msg import String
from std_srvs.srv import Trigger

from snake_msgs.action import Locomote

GOALS = 400  # enough that the unpaused race (about 1 in 100 here) shows


@pytest.fixture
def spun(request):
    """A node on a fresh context, spun by a SpinThread with the given period (default 0.05 s)."""
    period = getattr(request, "param", 0.05)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("spin_thread_test", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spin = SpinThread(executor, context, period_s=period).start()
    try:
        yield node, spin
    finally:
        spin.stop()
        spin.stop()  # twice is safe
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


@contextlib.contextmanager
def flooding(pub):
    """Publish to pub from a thread as fast as it goes, for the block."""
    stop = threading.Event()

    def flood():
        while not stop.is_set():
            pub.publish(String(data="x"))
            stop.wait(0.0002)  # pacing of the flood, not synchronisation

    flooder = threading.Thread(target=flood, daemon=True)
    flooder.start()
    try:
        yield
    finally:
        stop.set()
        flooder.join(5)


def test_no_callback_runs_inside_a_paused_block(spun):
    node, spin = spun
    pub = node.create_publisher(String, "/spin_flood", 100)
    state = {"paused": False, "overlaps": 0, "calls": 0}

    def on_msg(_msg):
        state["calls"] += 1
        state["overlaps"] += state["paused"]

    node.create_subscription(String, "/spin_flood", on_msg, 100)
    with flooding(pub):
        wait_until(lambda: state["calls"] > 50, 10, "the flood to reach the callback")
        # The pattern that crashed a test run: subscriptions and clients made and
        # dropped from another thread while messages keep the executor busy.
        for _ in range(150):
            with spin.paused():
                state["paused"] = True
                sub = node.create_subscription(String, "/spin_flood", lambda _m: None, 10)
                client = node.create_client(Trigger, "/spin_nothing")
                node.destroy_subscription(sub)
                node.destroy_client(client)
                state["paused"] = False
        calls = state["calls"]
        wait_until(lambda: state["calls"] > calls + 50, 10, "callbacks to resume after pauses")
    assert state["overlaps"] == 0


@pytest.mark.parametrize("spun", [60.0], indirect=True)
def test_a_pause_ends_a_spin_blocked_in_wait_at_once(spun):
    """With nothing to do the executor waits a whole period; a pause must not wait with it."""
    _node, spin = spun
    done = threading.Event()

    def pause_three_times():
        for _ in range(3):
            with spin.paused():
                pass
        done.set()

    threading.Thread(target=pause_three_times, daemon=True).start()
    # Executor.wake() alone would leave each pause to the 60 s period.
    wait_until(done.is_set, 10, "three pauses of an idle executor")


def test_paused_inside_a_callback_is_a_no_op(spun):
    node, spin = spun
    made = []

    def on_timer():
        if not made:
            with spin.paused():  # would deadlock if it waited for its own spin to end
                made.append(node.create_publisher(String, "/from_callback", 1))

    node.create_timer(0.01, on_timer)
    wait_until(lambda: made, 10, "the callback to create a publisher")


def test_stop_ends_the_thread_and_callbacks(spun):
    node, spin = spun
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(1))
    wait_until(lambda: len(ticks) > 3, 10, "the timer to run")
    spin.stop()
    assert not spin._thread.is_alive()
    count = len(ticks)
    with spin.paused():  # a stopped thread is never spinning: no wait
        assert len(ticks) == count


INSTANT_SERVER = str(Path(__file__).parent / "tools" / "instant_action_server.py")


@pytest.mark.integration
def test_goal_answers_from_another_process_are_never_dropped(graph):
    """rclpy 7.1's ActionClient files a goal request only after sending it (rclpy#1123).

    An answer the spin thread handles in between is dropped ("Ignoring unexpected
    goal response") and the future never completes: a fresh-clone run of
    snake-experiment hung that way. Sent by SpunNode.send_goal (inside paused()),
    every goal is answered.
    A 1 us GIL switch interval makes the race likely: without the pause this test
    failed 3 runs of 3 (one or more of its 400 goals never answered).
    """
    graph.start(sys.executable, INSTANT_SERVER, ros=False).wait_for_output("serving", 20)
    client = graph.action_client(Locomote, "/instant/locomote")
    assert client.wait_for_server(timeout_sec=20)
    before = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        lost = 0
        for _ in range(GOALS):
            future = graph.send_goal(client, Locomote.Goal(cycles=1))  # SpunNode: paused inside
            try:
                wait_until(future.done, 5, "the goal's answer")
            except ProcessError:
                lost += 1
    finally:
        sys.setswitchinterval(before)
        graph.destroy(client)
    assert lost == 0


def test_a_spun_node_changes_entities_under_a_flood_and_closes_once():
    """SpunNode's methods pause internally: the crash pattern of rclpy#255, without a wrapper."""
    spun = SpunNode("spun_node_test", thread_name="spun-test")
    calls = []
    try:
        pub = spun.publisher(String, "/spun_flood", 100)
        spun.subscription(String, "/spun_flood", lambda _m: calls.append(1), 100)
        with flooding(pub):
            wait_until(lambda: len(calls) > 50, 10, "the flood to reach the callback")
            for _ in range(150):
                sub = spun.subscription(String, "/spun_flood", lambda _m: None, 10)
                client = spun.client(Trigger, "/spun_nothing")
                spun.destroy(sub, client)
            count = len(calls)
            wait_until(lambda: len(calls) > count + 50, 10, "callbacks to go on after the changes")
        assert spun.node.count_subscribers("/spun_flood") == 1  # every extra one destroyed
    finally:
        spun.close()
        spun.close()  # twice is safe
    assert not spun.context.ok()
