"""When gait_planner's command stream ticks on sim time: the grid of rcl's timer.

On sim time gait_planner ticks in its /clock callback instead of from an rclpy
timer on the ROS clock: that timer fires only after rclpy's own /clock
subscription has moved the clock and the executor has woken a second time, one
more wake-up per step-locked step, the dearest thing a step costs there
(docs/sim.md, "Where the step-locked time goes"). The ticks fall where the
timer's would (rcl_timer_call): the first one period after the start, then on
that grid; a jump over several periods ticks once and skips the missed ones.
One difference: a jump of several periods that lands exactly on the grid ticks
once here, where rcl's timer is due again at once and ticks twice at the same
time. A jump back starts the period again from there. Integer nanoseconds, as
rcl counts them.

StartHold says whether the time is still the first one the node saw: there
gait_planner answers every /clock with its hold and idle state (docs/gait_planner.md).
"""

from __future__ import annotations


class TickSchedule:
    """A periodic tick on a clock that jumps (sim time): step(now) says if it is due."""

    def __init__(self, period_ns: int, now_ns: int):
        if period_ns <= 0:
            raise ValueError(f"a tick period must be positive, got {period_ns} ns")
        self.period_ns = int(period_ns)
        self.start_ns = int(now_ns)
        self.next_ns = self.start_ns + self.period_ns
        self.last_ns = self.start_ns  # the latest time seen

    def retime(self, period_ns: int, now_ns: int) -> None:
        """A new period from now on (the timer's reset)."""
        self.__init__(period_ns, now_ns)

    def step(self, now_ns: int) -> bool:
        """Whether a tick is due at now_ns: a grid point has passed since the last tick."""
        now_ns = int(now_ns)
        if now_ns < self.last_ns:
            self.__init__(self.period_ns, now_ns)
            return False
        self.last_ns = now_ns
        if now_ns < self.next_ns:
            return False
        # the first grid point after now
        self.next_ns = now_ns + self.period_ns - (now_ns - self.start_ns) % self.period_ns
        return True


class StartHold:
    """Whether sim time still stands where the node first saw it.

    The simulator holds its time at the start until its graph is ready (its consumers
    have heard every topic, sim.hold_until_release), repeating /clock meanwhile. Once
    the time has moved the start is over for good: a later hold (a run's end, a reset)
    is not a start.
    """

    def __init__(self):
        self._at: int | None = None  # ns: the first time seen
        self.over = False

    def holding(self, now_ns: int) -> bool:
        """Whether now_ns is still the first time seen (call it on every /clock)."""
        if self.over:
            return False
        now_ns = int(now_ns)
        if self._at is None:
            self._at = now_ns
        elif now_ns != self._at:
            self.over = True
        return not self.over
