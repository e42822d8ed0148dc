"""The bus cycle's pace: when the next cycle is due, overruns, the measured rate.

CyclePacer owns no clock: the bus thread tells it `now` after every cycle and
waits the delay it returns. A cycle that ends after the next one was due is
an overrun; the schedule then restarts from now instead of firing the missed
cycles back to back (a burst would only flood the bus and the subscribers).
"""

from __future__ import annotations


class CyclePacer:
    """A fixed-rate schedule of bus cycles with overrun accounting."""

    def __init__(self, period_s: float, now: float):
        if not period_s > 0.0:
            raise ValueError(f"the cycle period must be positive, got {period_s}")
        self.period_s = float(period_s)
        self.cycles = 0  # cycles that produced a snapshot (the link was up)
        self.overruns = 0
        self._next = float(now)
        self._mark = (float(now), 0)

    def step(self, now: float, produced: bool) -> float:
        """Account one finished cycle; return how long to wait for the next (>= 0)."""
        if produced:
            self.cycles += 1
        self._next += self.period_s
        delay = self._next - now
        if delay < 0.0:
            self.overruns += 1
            self._next = now
            return 0.0
        return delay

    def rate(self, now: float) -> float:
        """Cycles per second since the previous call (or since the start)."""
        mark_time, mark_cycles = self._mark
        self._mark = (now, self.cycles)
        return (self.cycles - mark_cycles) / max(now - mark_time, 1e-9)
