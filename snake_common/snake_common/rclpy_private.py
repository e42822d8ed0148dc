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
  without the wake-up it gives itself after every callback (see there); it
  replaces Executor._make_handler and uses the executor's task list and work
  tracker. Fallback: an rclpy whose executor lacks them gets rclpy's handler.
"""

from __future__ import annotations

import inspect
from typing import Any

from rclpy.client import Client
from rclpy.executors import SingleThreadedExecutor
from rclpy.guard_condition import GuardCondition
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.task import Task
from rclpy.timer import Timer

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


# What OneThreadExecutor's handler uses of rclpy's Executor (rclpy 7.1).
_EXECUTOR_INTERNALS = ("_make_handler", "_tasks", "_tasks_lock", "_work_tracker", "_is_shutdown")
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

    def _make_handler(self, entity, node, take_from_wait_list):
        callback = getattr(entity, "callback", None)
        if not self.lean or not isinstance(entity, _LEAN) or inspect.iscoroutinefunction(callback):
            return super()._make_handler(entity, node, take_from_wait_list)
        self.lean_handlers += 1
        entity._executor_event = True  # as rclpy's: not waited on again until taken

        async def handler(entity, is_shutdown, work_tracker):
            if is_shutdown or not entity.callback_group.beginning_execution(entity):
                entity._executor_event = False
                return
            with work_tracker:
                call = take_from_wait_list(entity)
                entity._executor_event = False
                try:
                    if call is not None:
                        await call()
                finally:
                    entity.callback_group.ending_execution(entity)

        task = Task(handler, (entity, self._is_shutdown, self._work_tracker), executor=self)
        with self._tasks_lock:
            self._tasks.append((task, entity, node))
        return task
