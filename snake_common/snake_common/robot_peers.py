"""Another node standing in for the robot in the same namespace.

kinematic_sim and bus_driver each stand for the robot: a second sim started by
hand, a driver beside a sim, or a player replaying a bag into a live graph all
publish joint_states there too, and whoever reads them (gait_planner's closed
loop, the recorder, the live view) gets two robots' measurements interleaved,
with nothing in the messages to tell them apart. The node asks the graph
periodically and says so in its log and on /diagnostics (docs/design.md,
"Topics"). Pure: the node passes the publishers it found, no rclpy here.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable

ROBOT_TOPIC = "joint_states"  # what every stand-in for the robot publishes
CHECK_PERIOD_S = 1.0  # wall clock: a graph query is ~0.1 ms


def full_name(name: str, namespace: str) -> str:
    """A node's full name from its name and namespace, as `ros2 node list` prints it."""
    return f"{namespace.rstrip('/')}/{name}"


class RobotPeers:
    """The other publishers of ROBOT_TOPIC, and what to say when they change."""

    def __init__(self, me: str):
        self.me = me  # this node's full name
        self.others: tuple[str, ...] = ()

    def update(self, publishers: Iterable[tuple[str, str]]) -> str | None:
        """Take the (name, namespace) of every ROBOT_TOPIC publisher now on the graph
        (this node's own among them); the text to log when the others changed, else None.

        Names count, not sets: two nodes can have one full name (a second sim started
        with the defaults), and only one of them is this node."""
        counts = Counter(full_name(n, ns) for n, ns in publishers)
        counts[self.me] -= 1
        others = tuple(sorted(counts.elements()))
        if others == self.others:
            return None
        self.others = others
        return self.message() or f"no other node publishes {ROBOT_TOPIC} any more"

    def check(self, endpoints: Iterable, logger) -> bool:
        """update() from the graph's endpoint infos of ROBOT_TOPIC (node_name and
        node_namespace, as rclpy's get_publishers_info_by_topic gives them), the change
        logged: a warning while others publish, a note when they are gone. True when
        the others changed."""
        text = self.update((e.node_name, e.node_namespace) for e in endpoints)
        if text is None:
            return False
        if self.others:
            logger.warning(text)
        else:
            logger.info(text)
        return True

    def message(self) -> str:
        """The warning while another node publishes ROBOT_TOPIC, else ""."""
        if not self.others:
            return ""
        return (
            f"another node publishes {ROBOT_TOPIC}: {', '.join(self.others)} "
            "(two robots in one graph: their measurements interleave)"
        )

    def value(self) -> str:
        """The others as /diagnostics carries them ("" for none)."""
        return ", ".join(self.others)
