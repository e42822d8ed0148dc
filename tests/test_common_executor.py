"""OneThreadExecutor: rclpy's single-threaded executor without the wake-up it gives
itself after each callback (one wait per callback instead of two) and with one wait
set kept across waits (rclpy_private.WaitCache); the same callbacks run (plain and
coroutine, timers, subscriptions, services, guard conditions), entities made and
destroyed while spinning included."""

from __future__ import annotations

import threading

import pytest
import rclpy
import rclpy.executors
from harness import wait_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.task import Future
from snake_common.rclpy_private import OneThreadExecutor
from std_msgs.msg import String
from std_srvs.srv import Trigger

TICKS = 100


class _CountingWaitSets:
    """Stands in for rclpy.executors._rclpy and counts the waits of its wait sets."""

    def __init__(self, real):
        self._real = real
        self.waits = 0

    def __getattr__(self, name):
        return getattr(self._real, name)

    def WaitSet(self, *args):  # the name rclpy calls
        outer, inner = self, self._real.WaitSet(*args)

        class Counted:
            def __getattr__(self, name):
                return getattr(inner, name)

            def wait(self, timeout):
                outer.waits += 1
                return inner.wait(timeout)

        return Counted()


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


def counted(monkeypatch, context, name, executor_type):
    """(wait counter, node, executor): a node spun by executor_type, its waits counted."""
    counter = _CountingWaitSets(rclpy.executors._rclpy)
    monkeypatch.setattr(rclpy.executors, "_rclpy", counter)
    node = rclpy.create_node(name, context=context)
    executor = executor_type(context=context)
    executor.add_node(node)
    return counter, node, executor


def waits_per_tick(monkeypatch, context, executor_type) -> float:
    """Waits of the executor per call of a 1 kHz timer, over TICKS calls."""
    counter, node, executor = counted(monkeypatch, context, "executor_waits", executor_type)
    ticks = []
    node.create_timer(0.001, lambda: ticks.append(0))
    try:
        while len(ticks) < 10:  # warm-up: the first passes set up the wait sets
            executor.spin_once(timeout_sec=1.0)
        counter.waits, ticks[:] = 0, []
        while len(ticks) < TICKS:
            executor.spin_once(timeout_sec=1.0)
        return counter.waits / TICKS
    finally:
        monkeypatch.undo()
        executor.shutdown()
        node.destroy_node()


def test_one_wait_per_callback_where_rclpy_waits_twice(monkeypatch, context):
    stock = waits_per_tick(monkeypatch, context, SingleThreadedExecutor)
    lean = waits_per_tick(monkeypatch, context, OneThreadExecutor)
    # rclpy: the timer's wait, then one the handler's own trigger ends at once
    assert stock >= 1.8
    assert lean <= 1.2


def test_an_rclpy_without_the_internals_gets_rclpys_handler(monkeypatch, context):
    def fallback(**kw):
        executor = OneThreadExecutor(**kw)
        executor.lean = False  # what __init__ finds when an internal is missing
        return executor

    assert waits_per_tick(monkeypatch, context, fallback) >= 1.8


def test_plain_and_coroutine_callbacks_all_run(context):
    """A coroutine timer that suspends (its callback group busy meanwhile), then a
    subscription and a service of the same group: every one runs once the coroutine
    has resumed and ended, and only the plain ones take the lean handler."""
    node = rclpy.create_node("executor_callbacks", context=context)
    executor = OneThreadExecutor(context=context)
    executor.add_node(node)
    got, answered, resumed = [], [], []
    gate = Future()

    async def waiting():
        if not resumed:
            resumed.append("started")
            await gate
            resumed.append("resumed")

    def on_msg(msg):
        got.append(msg.data)

    def on_trigger(_req, resp):
        answered.append(1)
        resp.success = True
        return resp

    node.create_subscription(String, "executor_test", on_msg, 10)
    node.create_service(Trigger, "executor_test_srv", on_trigger)
    coroutine_timer = node.create_timer(0.01, waiting)
    pub = node.create_publisher(String, "executor_test", 10)
    client = node.create_client(Trigger, "executor_test_srv")
    stop = threading.Event()
    spinner = threading.Thread(
        target=lambda: [executor.spin_once(timeout_sec=0.05) for _ in iter(stop.is_set, True)]
    )
    spinner.start()
    try:
        wait_until(lambda: resumed == ["started"], 5.0, "the coroutine timer to start")
        gate.set_result(None)  # as a response or a goal's result would, from elsewhere
        wait_until(lambda: resumed == ["started", "resumed"], 5.0, "the coroutine to resume")
        wait_until(lambda: pub.get_subscription_count() > 0, 5.0, "the subscription")
        pub.publish(String(data="hello"))
        wait_until(lambda: got == ["hello"], 5.0, "the message")
        wait_until(client.service_is_ready, 5.0, "the service")
        future = client.call_async(Trigger.Request())
        wait_until(future.done, 5.0, "the service's answer")
        assert future.result().success and answered == [1]
        coroutine_timer.cancel()
        assert executor.lean_handlers > 0
    finally:
        stop.set()
        spinner.join()
        executor.shutdown()
        node.destroy_node()


def _spin_until(executor, done, timeout: float, what: str) -> None:
    """Spin executor on this thread until done() (the condition, not a sleep)."""
    import time

    end = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        executor.spin_once(timeout_sec=0.05)


def test_the_kept_wait_set_serves_entities_made_and_destroyed_while_spinning(context):
    """A subscription made in a callback is waited on from the next wait, one destroyed
    is not (no callback after), and the waits in between use the kept wait set."""
    node = rclpy.create_node("executor_cache", context=context)
    executor = OneThreadExecutor(context=context)
    executor.add_node(node)
    got, late = [], []
    subs = []
    pub = node.create_publisher(String, "executor_cache", 10)

    def make_subscription():
        if not subs:
            subs.append(node.create_subscription(String, "executor_cache", got.append, 10))

    maker = node.create_timer(0.01, make_subscription)
    try:
        _spin_until(executor, lambda: subs and pub.get_subscription_count() == 1, 5.0, "the sub")
        maker.cancel()
        before = executor.cached_waits
        for i in range(5):
            pub.publish(String(data=str(i)))
        _spin_until(executor, lambda: len(got) == 5, 5.0, "five messages")
        assert [m.data for m in got] == ["0", "1", "2", "3", "4"]
        assert executor.cached_waits > before  # the new subscription is in the kept set
        node.destroy_subscription(subs[0])
        node.create_subscription(String, "executor_cache_other", late.append, 10)
        _spin_until(executor, lambda: pub.get_subscription_count() == 0, 5.0, "the destroy")
        pub.publish(String(data="after"))
        for _ in range(10):
            executor.spin_once(timeout_sec=0.01)
        assert len(got) == 5
    finally:
        executor.shutdown()
        node.destroy_node()


def test_a_guard_condition_and_a_timeout_on_the_kept_wait_set(context):
    """A node's guard condition triggered from another thread runs its callback; a
    spin_once with nothing to do returns after its timeout."""
    import time

    node = rclpy.create_node("executor_guard", context=context)
    executor = OneThreadExecutor(context=context)
    executor.add_node(node)
    fired = []
    guard = node.create_guard_condition(lambda: fired.append(1))
    try:
        executor.spin_once(timeout_sec=0.01)  # builds the kept wait set
        threading.Thread(target=guard.trigger).start()
        _spin_until(executor, lambda: fired == [1], 5.0, "the guard's callback")
        start = time.monotonic()
        executor.spin_once(timeout_sec=0.2)
        waited = time.monotonic() - start
        assert 0.15 <= waited < 2.0
        assert fired == [1] and executor.cached_waits > 0
    finally:
        executor.shutdown()
        node.destroy_node()


def test_a_polled_subscription_never_wakes_the_executor_and_keeps_its_messages(
    monkeypatch, context
):
    """gait_planner's measured inputs: the executor leaves a Polled subscription out of
    its wait set (the kept one, not rclpy's fallback), so messages wake nothing and wait
    in its queue until take_all() hands them over, oldest first."""
    from snake_common.rclpy_private import polled_group, take_all

    counter, node, executor = counted(monkeypatch, context, "executor_polled", OneThreadExecutor)
    ran = []
    sub = node.create_subscription(String, "executor_polled", ran.append, 10,
                                   callback_group=polled_group())  # fmt: skip
    pub = node.create_publisher(String, "executor_polled", 10)
    try:
        wait_until(lambda: pub.get_subscription_count() == 1, 5.0, "the subscription")
        executor.spin_once(timeout_sec=0.0)  # builds the kept wait set
        waits, cached = counter.waits, executor.cached_waits
        for i in range(5):
            pub.publish(String(data=str(i)))
        for _ in range(5):  # each would return at once if a message were waited on
            executor.spin_once(timeout_sec=0.02)
        assert ran == []
        assert counter.waits - waits == 5  # one wait per spin_once: none ended early
        assert executor.cached_waits - cached == 5  # on the kept set, not rclpy's pass
        taken = []
        wait_until(lambda: taken.extend(take_all(sub)) or len(taken) == 5, 5.0, "5 messages")
        assert [m.data for m in taken] == ["0", "1", "2", "3", "4"]
        assert take_all(sub) == []
    finally:
        monkeypatch.undo()
        executor.shutdown()
        node.destroy_node()
