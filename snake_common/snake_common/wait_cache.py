"""One wait set kept across waits for OneThreadExecutor (snake_common.rclpy_private).

rclpy 7.1's Executor._wait_for_ready_callbacks builds its wait set anew at every
wake-up: it filters every entity of every node, enters each handle's context,
counts, allocates an rcl wait set, adds everything, waits, and then scans every
entity of every node for the ready ones. In Python that is ~40 entities' worth
of work per message, and most of a node's CPU where messages come every step
(54 % of the recorder's in a sweep; docs/workspace.md, "The wait set").

A WaitCache does that gathering once and keeps it while nothing changes: the
entities, their handles (entered once, so that a destroy from elsewhere waits
for release() as it waits for rclpy's wait), the rcl wait set and a map from
each ready pointer to its entity. A wait then only refills the wait set, waits,
and looks up what is ready. The executor drops the cache whenever rclpy says
the graph changed (Executor.wake, add_node, remove_node: every create_* and
destroy_* of a node calls wake) and does not use it while any entity is
excluded from waiting (a busy callback group, a handler not yet run, a guard
left triggered): then rclpy's own pass runs, exactly as before.

Uses rclpy's private API: rclpy.executors._rclpy (the C extension's WaitSet),
the entities' handles and pointers, Waitable.add_to_wait_set / is_ready, the
_executor_event and _executor_triggered flags. The executor falls back to
rclpy's pass where any of these is missing or raises.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from typing import Any

import rclpy.executors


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
                        c._held.enter_context(e.handle)
                        kind.append((e, node))
                        c.by_pointer[e.handle.pointer] = (e, node)
                for w in node.waitables:
                    c._held.enter_context(w)
                    c.waitables.append((w, node))
            for g in c.wake_guards:
                c._held.enter_context(g.handle)
            c.entities = [e for kind in c._kinds() for e, _ in kind] + [w for w, _ in c.waitables]
            events = sum(w.get_num_entities().num_events for w, _ in c.waitables)
            counts = [len(k) for k in c._kinds()]
            extra = [w.get_num_entities() for w, _ in c.waitables]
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
