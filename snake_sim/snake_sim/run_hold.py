"""When kinematic_sim's time stands still between runs, and what ~/hold, ~/release, ~/reset answer.

A pure object, no rclpy and no clock (as snake_sim.step_lock): the node passes
the wall time and the step lock's last /clock, and does what it is told.

- held: time does not move (fast mode only). At the start and after ~/reset when
  sim.hold_until_release is set (a runner starts what a run needs, a bag and a
  goal, before time moves), and after ~/hold; ~/release lets time move again.
- quiet: held at a run's end (~/hold): nothing is stepped and nothing repeated,
  so a recorder that closes its bag then has every message the graph will send.
  Held but not quiet (waiting for ~/release), the held state and its /clock are
  repeated every clock_repeat, as while the step lock waits for a consumer:
  whoever starts then (a recorder's new bag) gets them, and the gait's clock
  stays put.
- ~/release of a held, not quiet, state sends it once more before time moves: a
  recorder that started its bag since the last repeat would otherwise begin a
  step after it.
- realtime mode: time follows the wall clock; ~/hold is refused, nothing is held.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Idle(Enum):
    """What a fast-mode timer tick does."""

    ADVANCE = "advance"  # not held: ask the step lock
    REPEAT = "repeat"  # held, waiting for ~/release: send the held state and /clock again
    NOTHING = "nothing"  # held quietly, or repeated recently enough


@dataclass(frozen=True)
class Release:
    """The ~/release answer, and whether the held state is to be sent once more first."""

    message: str
    repeat: bool


class RunHold:
    """Whether sim time stands still, and why (module docstring)."""

    def __init__(self, fast: bool, hold_until_release: bool):
        self.fast = bool(fast)
        self.held = False
        self.quiet = False
        self.reset(hold_until_release)

    def reset(self, hold_until_release: bool) -> str:
        """A new run (start or ~/reset): held until ~/release if asked, never quiet.

        Returns what the ~/reset answer adds ("" when time moves at once)."""
        self.held = self.fast and bool(hold_until_release)
        self.quiet = False
        return "; time held until ~/release" if self.held else ""

    def hold(self, sim_time: float) -> tuple[bool, str]:
        """~/hold, a run's end: held quietly until ~/reset or ~/release (fast mode only).

        Returns the service's success and message."""
        if not self.fast:
            return False, "realtime mode: time follows the wall clock, it cannot be held"
        self.held = self.quiet = True
        return True, f"held at sim time {sim_time:.6f} s"

    def release(self) -> Release:
        """~/release: time moves again."""
        answer = Release("released" if self.held else "not held", self.held and not self.quiet)
        self.held = self.quiet = False
        return answer

    def idle(self, now: float, clock_sent_at: float, clock_repeat: float) -> Idle:
        """What the fast-mode timer does at wall time `now`, given when /clock was last
        sent and how often a held state is repeated."""
        if not self.held:
            return Idle.ADVANCE
        if self.quiet or now - clock_sent_at < clock_repeat:
            return Idle.NOTHING
        return Idle.REPEAT
