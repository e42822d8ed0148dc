"""The four places the stack reaches into rclpy's private API, each with a fallback.

rclpy 7 (Jazzy) exposes none of these publicly; each is guarded so that a
different rclpy build degrades to the fallback instead of failing at import.

- RCLError: the exception rclpy's C extension raises (e.g. when Ctrl-C lands
  inside node construction, or a publish after the context shut down); it is
  defined only in rclpy._rclpy_pybind11. Fallback: RuntimeError, its base.
- lifecycle_state(): a lifecycle node's own state label. rclpy keeps it in
  LifecycleNode._state_machine (its get_state service reads the same); there is
  no public getter. Fallback: None, and the caller uses what it knows itself.
- drop_clock_subscription(): the /clock subscription of use_sim_time, which the
  node that publishes /clock does not need (see there). Fallback: it stays.
- OneThreadExecutor: run_node's executor, rclpy's SingleThreadedExecutor
  without the wake-up it gives itself after every callback, and with one wait
  set kept across waits (WaitCache, below) instead of one built per
  wake-up (see there); it replaces Executor._make_handler and
  _wait_for_ready_callbacks and uses the executor's task list, work tracker,
  guard conditions and take functions. Fallback: an rclpy whose executor lacks
  them gets rclpy's handler and rclpy's wait.
- polled_group(), taker() and take_all(): subscriptions that no executor waits on,
  whose node takes what has arrived when it needs it (gait_planner at its tick, a
  paced recorder at /clock), and the recorder's batches, through the handle's
  take_message as rclpy's executor does. Fallback: None, an ordinary subscription
  whose callback the executor runs per message.
"""

from __future__ import annotations

import contextlib
import inspect
import time
from dataclasses import dataclass, field
from typing import Any

import rclpy.executors
from rclpy.callback_groups import CallbackGroup
from rclpy.client import Client
from rclpy.exceptions import InvalidHandle
from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
)
from rclpy.guard_condition import GuardCondition
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from rclpy.utilities import timeout_sec_to_nsec

try:
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - other rclpy builds
    RCLError = RuntimeError


def lifecycle_state(node: Any) -> str | None:
    """The lifecycle state label ('unconfigured', 'inactive', ...), or None if unknown."""
    machine = getattr(node, "_state_machine", None)
    try:
        return str(machine.current_state[1])
    except (AttributeError, IndexError, TypeError):
        return None


def drop_clock_subscription(node: Any) -> bool:
    """Destroy the /clock subscription rclpy's TimeSource made for use_sim_time.

    For a node that sets its clock itself (ROSClock.set_ros_time_override,
    public): kinematic_sim in fast mode publishes /clock and would take back
    every tick it sends, a wake-up per step, to learn a time it already knows;
    gait_planner has a /clock subscription of its own that ticks its stream
    and, unlike rclpy's, has no QoS event handlers (snake_common.step_path).
    rclpy keeps the subscription in Node._time_source._clock_sub. Fallback:
    False, the subscription stays (and also moves the node's clock).
    """
    source = getattr(node, "_time_source", None)
    subscription = getattr(source, "_clock_sub", None)
    if subscription is None:
        return False
    node.destroy_subscription(subscription)
    source._clock_sub = None
    return True


# OneThreadExecutor's kept wait set. rclpy 7.1's Executor._wait_for_ready_callbacks
# builds its wait set anew at every wake-up: it filters every entity of every node,
# enters each handle's context, counts, allocates an rcl wait set, adds everything,
# waits, then scans every entity of every node for the ready ones; in Python that is
# ~40 entities' worth of work per message, most of a node's CPU where messages come
# every step (docs/workspace.md, "The wait set"). WaitCache gathers once and keeps it
# while nothing changes. It uses rclpy.executors._rclpy (the C extension's WaitSet),
# the entities' handles and pointers, Waitable.add_to_wait_set / is_ready, and the
# _executor_event and _executor_triggered flags.


class Polled(CallbackGroup):
    """A callback group no executor runs. rclpy's wait (and WaitCache) leave out every
    entity whose group cannot execute, so its subscriptions never wake the node: a
    message only waits in the subscription's queue until take_all() takes it. Their
    QoS event handlers (same group) never run either: give them none."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def polled_group() -> Polled | None:
    """A Polled group if this rclpy's subscription handles can be taken from directly."""
    handle = getattr(rclpy.executors._rclpy, "Subscription", None)
    return Polled() if handle is not None and hasattr(handle, "take_message") else None


def taker(subscription):
    """A function taking subscription's next queued (message, info), or None when its queue
    is empty; None if this rclpy's subscription handle cannot be taken from directly."""
    handle = getattr(subscription, "handle", None)
    if handle is None or not hasattr(handle, "take_message"):
        return None

    def take():
        with handle:
            return handle.take_message(subscription.msg_type, subscription.raw)

    return take


def take_all(subscription) -> list:
    """Every message waiting in subscription's queue, oldest first (bytes if raw)."""
    take = taker(subscription)
    taken = []
    while got := take():
        taken.append(got[0])
    return taken


@dataclass
class WaitCache:
    """The entities of the executor's nodes and one rcl wait set holding them."""

    nodes: list
    subscriptions: list = field(default_factory=list)  # (entity, node), creation order
    timers: list = field(default_factory=list)
    clients: list = field(default_factory=list)
    services: list = field(default_factory=list)
    guards: list = field(default_factory=list)  # the nodes' guard conditions
    waitables: list = field(default_factory=list)
    wake_guards: list = field(default_factory=list)  # the executor's own two
    by_pointer: dict = field(default_factory=dict)  # handle pointer -> (entity, node)
    entities: list = field(default_factory=list)  # every entity whose flags gate a wait
    wait_set: Any = None
    _held: contextlib.ExitStack = field(default_factory=contextlib.ExitStack)

    @classmethod
    def build(cls, nodes, wake_guards, context) -> WaitCache:
        """Gather the nodes' entities, enter their handles, allocate the wait set."""
        c = cls(list(nodes), wake_guards=list(wake_guards))
        try:
            for node in c.nodes:
                for kind, entities in (
                    (c.subscriptions, node.subscriptions),
                    (c.timers, node.timers),
                    (c.clients, node.clients),
                    (c.services, node.services),
                    (c.guards, node.guards),
                ):
                    for e in entities:
                        if isinstance(getattr(e, "callback_group", None), Polled):
                            continue  # never waited on (rclpy's pass leaves it out too)
                        c._held.enter_context(e.handle)
                        kind.append((e, node))
                        c.by_pointer[e.handle.pointer] = (e, node)
                for w in node.waitables:
                    if isinstance(getattr(w, "callback_group", None), Polled):
                        continue  # a polled subscription's QoS events: never run either
                    c._held.enter_context(w)
                    c.waitables.append((w, node))
            for g in c.wake_guards:
                c._held.enter_context(g.handle)
            c.entities = [e for kind in c._kinds() for e, _ in kind] + [w for w, _ in c.waitables]
            counts = [len(k) for k in c._kinds()]
            extra = [w.get_num_entities() for w, _ in c.waitables]
            events = sum(n.num_events for n in extra)
            c.wait_set = rclpy.executors._rclpy.WaitSet(
                counts[0] + sum(n.num_subscriptions for n in extra),
                counts[4] + len(c.wake_guards) + sum(n.num_guard_conditions for n in extra),
                counts[1] + sum(n.num_timers for n in extra),
                counts[2] + sum(n.num_clients for n in extra),
                counts[3] + sum(n.num_services for n in extra),
                events,
                context.handle,
            )
        except BaseException:
            c.release()
            raise
        return c

    def _kinds(self) -> tuple:
        return self.subscriptions, self.timers, self.clients, self.services, self.guards

    def usable(self, can_execute) -> bool:
        """Whether every entity would be waited on now, as rclpy's pass would decide."""
        for e in self.entities:
            if not can_execute(e):
                return False
        return not any(g._executor_triggered for g, _ in self.guards)

    def wait(self, timeout_nsec: int) -> None:
        """Refill the wait set and wait (rcl_wait empties what is not ready)."""
        ws = self.wait_set
        ws.clear_entities()
        for e, _ in self.subscriptions:
            ws.add_subscription(e.handle)
        for e, _ in self.clients:
            ws.add_client(e.handle)
        for e, _ in self.services:
            ws.add_service(e.handle)
        for e, _ in self.timers:
            ws.add_timer(e.handle)
        for e, _ in self.guards:
            ws.add_guard_condition(e.handle)
        for g in self.wake_guards:
            ws.add_guard_condition(g.handle)
        for w, _ in self.waitables:
            w.add_to_wait_set(ws)
        ws.wait(timeout_nsec)

    def ready(self, kind: str) -> list:
        """(entity, node) of the kind ('subscription', 'timer', ...) the wait found ready,
        in the order they were added (the nodes' creation order, as rclpy's scan)."""
        found = []
        for pointer in self.wait_set.get_ready_entities(kind):
            hit = self.by_pointer.get(pointer)
            if hit is not None:
                found.append(hit)
        return found

    def release(self) -> None:
        """Leave the handles (a deferred destroy happens now) and the wait set."""
        self.wait_set = None
        self._held.close()


# What OneThreadExecutor's handler uses of rclpy's Executor (rclpy 7.1).
_EXECUTOR_INTERNALS = ("_make_handler", "_tasks", "_tasks_lock", "_work_tracker", "_is_shutdown")
# What its kept wait set (WaitCache) uses besides.
_WAIT_INTERNALS = ("_guard", "_sigint_gc", "_context", "_take_subscription", "_take_timer",
                   "_take_client", "_take_service", "_take_guard_condition", "_take_waitable")  # fmt: skip
# Entities whose plain callbacks take the lean handler.
_LEAN = (Subscription, Timer, Service, Client, GuardCondition)


class OneThreadExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor whose handlers of plain callbacks do not wake it.

    rclpy's Executor._make_handler wraps each callback in a task that triggers
    the executor's guard condition twice, after taking the message and after
    running the callback: that wakes a concurrent wait (a multi-threaded
    executor) to put the entity back into its wait set. A single-threaded
    executor has no concurrent wait: the handler runs on the spinning thread
    before the next wait set is built, which puts the entity back anyway. The
    trigger only makes the next wait return at once with nothing to do, so each
    callback cost two passes of rclpy's wait-set rebuild in Python, most of a
    node's CPU at the stack's rates (docs/workspace.md, "The executor").

    Only plain (non-coroutine) callbacks of subscriptions, timers, services,
    clients and guard conditions get the lean handler. A coroutine may suspend
    with its callback group busy, and the trigger at its end is what lets the
    group's other entities back in; waitables (action servers and clients, QoS
    event handlers) run coroutines of their own. Both keep rclpy's handler.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.lean = all(hasattr(self, name) for name in _EXECUTOR_INTERNALS)
        self.lean_handlers = 0  # handlers made without the self-wake (a test reads it)
        self.cached = self.lean and all(hasattr(self, n) for n in _WAIT_INTERNALS)
        self.cached_waits = 0  # waits on the kept wait set; the rest were rclpy's (tests)
        self._cache: WaitCache | None = None
        self._stale = True  # the nodes' entities may have changed since the cache

    # Every create_* and destroy_* of a node calls wake(); add_node and remove_node
    # trigger the guard themselves.
    def wake(self) -> None:
        self._stale = True
        super().wake()

    def add_node(self, node) -> bool:
        self._stale = True
        return super().add_node(node)

    def remove_node(self, node) -> None:
        self._stale = True
        super().remove_node(node)

    def shutdown(self, timeout_sec=None) -> bool:
        done = super().shutdown(timeout_sec)
        self._drop_cache()
        return done

    def _drop_cache(self) -> None:
        cache, self._cache = self._cache, None
        if cache is not None:
            cache.release()

    def _usable_cache(self) -> WaitCache | None:
        """The kept wait set if this wait may use it (else rclpy's pass runs)."""
        if self._stale or self._cache is None:
            self._drop_cache()
            self._stale = False
            try:
                self._cache = WaitCache.build(
                    self.get_nodes(), (self._guard, self._sigint_gc), self._context
                )
            except InvalidHandle:
                self._stale = True
                return None
        return self._cache if self._cache.usable(self.can_execute) else None

    def _wait_for_ready_callbacks(self, timeout_sec=None, nodes=None, condition=lambda: False):
        if not self.cached or nodes is not None:
            yield from super()._wait_for_ready_callbacks(timeout_sec, nodes, condition)
            return
        seconds = getattr(timeout_sec, "timeout", timeout_sec)  # a TimeoutObject's
        timeout_nsec = timeout_sec_to_nsec(seconds)
        deadline = time.monotonic_ns() + timeout_nsec if timeout_nsec > 0 else None
        yielded = False
        while not yielded and not self._is_shutdown and not condition():
            # As rclpy's pass: resume the tasks in progress before waiting for new work.
            with self._tasks_lock:
                tasks = list(self._tasks)
            if tasks:
                for task, entity, node in reversed(tasks):
                    if not task.executing() and not task.done():
                        yielded = True
                        yield task, entity, node
                with self._tasks_lock:
                    self._tasks = [t for t in self._tasks if not (t[0].done() or t[0].cancelled())]
            left = timeout_nsec if deadline is None else max(0, deadline - time.monotonic_ns())
            cache = self._usable_cache()
            if cache is None:  # (it yields the tasks again: resuming one twice is harmless)
                yield from super()._wait_for_ready_callbacks(
                    None if timeout_nsec < 0 else left / 1e9, None, condition
                )
                return
            try:
                with self._context.handle:
                    cache.wait(left)
            except InvalidHandle:  # an entity destroyed behind the cache: rclpy's pass
                self._stale = True
                continue
            if self._is_shutdown:
                raise ShutdownException()
            if not self._context.ok():
                raise ExternalShutdownException()
            self.cached_waits += 1
            for work in self._ready_work(cache):
                yielded = True
                yield work
            if not yielded and (
                timeout_nsec == 0 or (deadline and time.monotonic_ns() >= deadline)
            ):
                raise TimeoutException()
        if self._is_shutdown:
            raise ShutdownException()
        if condition():
            raise ConditionReachedException()

    def _ready_work(self, cache: WaitCache):
        """(handler, entity, node) of what the cache's last wait found ready, in rclpy's
        order: waitables, timers, subscriptions, guard conditions, clients, services."""
        ready = {k: cache.ready(k) for k in ("timer", "subscription", "client", "service")}
        triggered = set(cache.wait_set.get_ready_entities("guard_condition"))
        for g, _ in cache.guards:
            if g.handle.pointer in triggered:
                g._executor_triggered = True
        waitables = [(w, n) for w, n in cache.waitables if w.is_ready(cache.wait_set)]
        for w, node in waitables:
            if w.callback_group.can_execute(w):
                yield self._make_handler(w, node, self._take_waitable), w, node
        for tmr, node in ready["timer"]:
            if tmr.handle.is_timer_ready() and tmr.callback_group.can_execute(tmr):
                yield self._make_handler(tmr, node, self._take_timer), tmr, node
        for sub, node in ready["subscription"]:
            if sub.callback_group.can_execute(sub):
                yield self._make_handler(sub, node, self._take_subscription), sub, node
        for gc, node in cache.guards:
            if gc._executor_triggered and gc.callback_group.can_execute(gc):
                yield self._make_handler(gc, node, self._take_guard_condition), gc, node
        for cli, node in ready["client"]:
            if cli.callback_group.can_execute(cli):
                yield self._make_handler(cli, node, self._take_client), cli, node
        for srv, node in ready["service"]:
            if srv.callback_group.can_execute(srv):
                yield self._make_handler(srv, node, self._take_service), srv, node

    def _make_handler(self, entity, node, take_from_wait_list):
        callback = getattr(entity, "callback", None)
        if not self.lean or not isinstance(entity, _LEAN) or inspect.iscoroutinefunction(callback):
            return super()._make_handler(entity, node, take_from_wait_list)
        self.lean_handlers += 1
        entity._executor_event = True  # as rclpy's: not waited on again until taken
        return _RunNow(entity, take_from_wait_list, self._is_shutdown, self._work_tracker)


class _RunNow:
    """A plain callback's handler, run when called: rclpy's handler is a Task that
    the executor lists, schedules and later sweeps from its list, for a callback that
    cannot suspend (a plain function's await_or_execute returns at once). What
    SingleThreadedExecutor._spin_once_impl asks of a handler: call it, then
    exception() and result(); an exception of the callback propagates from the call."""

    __slots__ = ("entity", "is_shutdown", "take", "work_tracker")

    def __init__(self, entity, take, is_shutdown, work_tracker):
        self.entity, self.take = entity, take
        self.is_shutdown, self.work_tracker = is_shutdown, work_tracker

    def __call__(self) -> None:
        entity = self.entity
        group = entity.callback_group
        if self.is_shutdown or not group.beginning_execution(entity):
            entity._executor_event = False
            return
        with self.work_tracker:
            call = self.take(entity)
            entity._executor_event = False
            try:
                if call is not None:
                    _run_to_end(call())
            finally:
                group.ending_execution(entity)

    def exception(self):
        return None

    def result(self):
        return None


def _run_to_end(coroutine) -> None:
    """Run the take functions' _execute coroutine of a plain callback: it returns at
    its first step, since nothing in it awaits anything that suspends."""
    try:
        coroutine.send(None)
    except StopIteration:
        return
    coroutine.close()
    raise RuntimeError("a plain callback's execution suspended (a coroutine callback?)")
