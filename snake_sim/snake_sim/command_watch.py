"""Whether kinematic_sim's joint commands can still be followed (docs/kinematic_sim.md).

A pure object, no rclpy and no clock, as the step lock: the node tells it what
arrived and when, and asks at each step whether the commands just went stale.
It counts rejected commands per kind (a NaN, an unknown joint, a setpoint out
of range: never applied) and holds the stale-command rule of sim.command_timeout:
once the latest accepted command is older than the timeout, the model holds its
measured position until a new command arrives (pyrobosim's "zero stale
commands", for a position-controlled robot).
"""

from __future__ import annotations

from collections import Counter


class CommandWatch:
    """The latest command's age and the rejected commands of one run."""

    def __init__(self, timeout: float, fast: bool, now: float):
        self.timeout = timeout  # s; 0: commands never go stale
        # Fast mode ages a command by sim time from its stamp (sim time may run far
        # ahead of or behind the wall); real time by the wall time since it arrived.
        self.fast = fast
        self.holding = False  # the commands went stale; the model holds its position
        self.rejected: Counter = Counter()  # rejected commands per CommandError kind
        self._arrived = now  # wall time the latest accepted command arrived

    def reject(self, kind: str) -> None:
        """A command was rejected (and not applied): count it under its kind."""
        self.rejected[kind] += 1

    def accept(self, now: float) -> None:
        """A command was applied at wall time `now`: the model follows commands again."""
        self.holding = False
        self._arrived = now

    def goes_stale(self, stamp: float | None, sim_time: float, now: float) -> bool:
        """Whether the commands turn stale at this step (True once per stale spell:
        the caller then holds the model). stamp: sim time of the latest accepted
        command (None before the first); now: wall time."""
        if self.timeout <= 0 or self.holding or stamp is None:
            return False
        age = sim_time - stamp if self.fast else now - self._arrived
        self.holding = age > self.timeout
        return self.holding

    def restart(self, timeout: float) -> None:
        """A new run (the model was reset): no hold, no rejections, the new timeout."""
        self.timeout = timeout
        self.holding = False
        self.rejected.clear()

    def stale_text(self) -> str:
        """The warning the node logs when the commands go stale."""
        return f"joint_commands older than {self.timeout} s: holding position"
