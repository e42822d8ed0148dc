"""One graph of the stack per ROS domain: a runner refuses a domain that has another.

snake-experiment starts its own kinematic_sim, gait_planner and recorder in
/snake. A second graph in /snake on the same domain (a second snake-experiment
given the same ROS_DOMAIN_ID, a hand-started sim, the robot's bus_driver, a
player) shares every topic with it: each recorder records both graphs'
messages, each gait_planner takes the other sim's /clock, and goals and
services reach the wrong nodes. Nothing in the bags would show it. So the
runner looks for the stack's node names before it starts its nodes, once they
are up, and at each run's end (docs/experiments.md, "One graph per domain").

Observers in other namespaces or under other names (the ros2 CLI, Foxglove, a
test's probe, snake_view) are no conflict and are not counted.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from enum import StrEnum

from snake_common.params import names
from snake_common.processes import ProcessError


class StackNode(StrEnum):
    """The stack's nodes that publish or serve in /snake (their default names)."""

    KINEMATIC_SIM = "kinematic_sim"
    GAIT_PLANNER = "gait_planner"
    RECORDER = "recorder"
    BUS_DRIVER = "bus_driver"
    PLAYER = "player"


STACK_NODES = names(StackNode)
# How long a new client looks for another graph before the runner starts its nodes.
# Fast DDS's participants announce themselves every 3 s (its default announcement
# period); a new client saw a running node's name after 0.07-2.5 s here. The checks
# after the start are the backstop for a graph discovered later still.
DISCOVERY_S = 3.0


class DomainInUse(ProcessError):
    """Another graph of the stack runs on the domain (every run there would meet it)."""


def foreign_nodes(discovered: Iterable[tuple[str, str]], namespace: str,
                  ours: Iterable[str]) -> list[str]:  # fmt: skip
    """Full names of the stack's nodes in namespace beyond one of each of ours.

    discovered: (name, namespace) of every node on the domain, as rclpy lists them.
    """
    own = set(ours)
    counts = Counter(n for n, ns in discovered if ns == namespace and n in STACK_NODES)
    return [f"{namespace}/{n}" for n, k in sorted(counts.items()) if k > (n in own)]


def refusal(domain_id: int, found: list[str], when: str) -> DomainInUse:
    """The error for found nodes of another graph, seen `when`."""
    return DomainInUse(
        f"ROS domain {domain_id} has another graph's {', '.join(found)} {when}: another "
        "snake-experiment, a hand-started graph or the robot's nodes run there, and their "
        "messages would mix with this run's. Stop them, or unset ROS_DOMAIN_ID and "
        "snake-experiment claims a free domain."
    )
