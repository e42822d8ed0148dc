"""Head travel of a locomote goal as measured, beside the gait's prediction (no rclpy).

The gait predicts its advance (eq. 1/2); a goal's result also says what the graph measured,
so a user sees at once whether the robot slipped. Two sources, in order of trust:

- body_state.head_x: the simulator's ground truth of the head in the pipe frame.
- head_range: the robot's forward distance sensor. While it sees a target ahead (a reading
  within [min_range, max_range]) the head's advance is the decrease of the range; an
  out-of-range reading (+-inf, REP 117) breaks the chain, so readings before and after a
  lost target are never mixed. A head heading theta shortens the true advance by cos(theta)
  (docs/experiments.md lists that error term).

Range readings are noisy: the start and the end are each the median of the last few valid
readings (the robot is at rest at a goal's start and at a cycle's end).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import StrEnum
from statistics import median


class TravelSource(StrEnum):
    """What a goal's measured travel comes from (NONE: nothing measured it yet)."""

    BODY_STATE = "body_state"
    HEAD_RANGE = "head_range"
    NONE = ""


BODY_STATE, HEAD_RANGE, NONE = TravelSource
RANGE_SAMPLES = 5  # readings in the median (the sim's head_range comes at its publish rate)


@dataclass(frozen=True)
class Travel:
    """The distance travelled since the goal started and where it was measured."""

    distance: float  # m along the pipe axis since the goal started; NaN when not measured
    source: str  # BODY_STATE, HEAD_RANGE or NONE


NOT_MEASURED = Travel(math.nan, NONE)


class HeadOdometry:
    """Feed it body_state and head_range as they come; start() at a goal, travel() any time."""

    def __init__(self, range_samples: int = RANGE_SAMPLES):
        if range_samples < 1:
            raise ValueError("range_samples must be at least 1")
        self._head_x: float | None = None
        self._ranges: deque[float] = deque(maxlen=range_samples)
        self._start_x: float | None = None
        self._start_range: float | None = None
        # a target lost after the start: the range no longer tells the travel
        self._range_broken = False

    def body(self, head_x: float) -> None:
        """A body_state message's head_x (m)."""
        if math.isfinite(head_x):
            self._head_x = float(head_x)

    def range(self, reading: float, min_range: float, max_range: float) -> None:
        """A head_range reading with the message's limits (m)."""
        if math.isfinite(reading) and min_range <= reading <= max_range:
            self._ranges.append(float(reading))
            return
        self._ranges.clear()
        if self._start_range is not None:
            self._range_broken = True

    def _range_now(self) -> float | None:
        return median(self._ranges) if self._ranges else None

    def start(self) -> None:
        """A goal starts here: travel() is measured from the latest values."""
        self._start_x = self._head_x
        self._start_range = self._range_now()
        self._range_broken = False

    def travel(self) -> Travel:
        """Head travel since start(), from the best source that saw both ends."""
        if self._start_x is not None and self._head_x is not None:
            return Travel(self._head_x - self._start_x, BODY_STATE)
        now = self._range_now()
        if self._start_range is not None and now is not None and not self._range_broken:
            return Travel(self._start_range - now, HEAD_RANGE)
        return NOT_MEASURED
