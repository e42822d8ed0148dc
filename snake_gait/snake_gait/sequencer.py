"""Runs a plan for k cycles against a clock: what to command now, and when a phase may start.

The gait_planner node calls Sequencer.step(now, measured) from its timer; the
sequencer owns no clock and no ROS, so it is tested directly.

Closed loop: when a phase's time is up the sequencer holds the phase's end
and starts the next phase only once the measured joints are within the
tolerance of that end; if they are not there phase_timeout_s after the
phase's time ran out, the run aborts with a message naming the phase and the
joint furthest off. Open loop: phases follow each other on the clock.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from snake_common.params import check_fields, from_table, split_joints, table_default

from snake_gait.params import NODE_SPECS
from snake_gait.plan import GaitPlan, Phase


class Status(StrEnum):
    """Where a run is: the action's result follows the last three."""

    RUNNING = "running"
    SUCCEEDED = "succeeded"
    ABORTED = "aborted"
    CANCELED = "canceled"


RUNNING, SUCCEEDED, ABORTED, CANCELED = Status


# The parameter each Sequencing field is (their names say "phase" once, in the class name).
SEQUENCING_PARAMETERS = {
    "closed_loop": "gait.closed_loop",
    "tolerance_rad": "gait.phase_tolerance_rad",
    "tolerance_m": "gait.phase_tolerance_m",
    "timeout_s": "gait.phase_timeout_s",
}


def _default(field_name: str):
    return table_default(NODE_SPECS, SEQUENCING_PARAMETERS[field_name])


@dataclass(frozen=True)
class Sequencing:
    """How phases follow each other: defaults and ranges are those of NODE_SPECS."""

    closed_loop: bool = _default("closed_loop")
    tolerance_rad: float = _default("tolerance_rad")
    tolerance_m: float = _default("tolerance_m")
    timeout_s: float = _default("timeout_s")

    def __post_init__(self):
        check_fields(self, "", NODE_SPECS, SEQUENCING_PARAMETERS)

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> Sequencing:
        """From the gait.closed_loop and gait.phase_* parameters."""
        return from_table(cls, values, "", SEQUENCING_PARAMETERS)


@dataclass
class Step:
    """What to command at one tick and where the run is."""

    q: np.ndarray
    qd: np.ndarray
    cycle: int  # 1-based running cycle, 0 during the approach
    phase: int  # 1-based phase, 0 during the approach
    progress: float
    anchored: tuple[bool, ...]
    status: str
    started: list[tuple[int, int]] = field(default_factory=list)  # (cycle, phase) begun


class Sequencer:
    """k cycles of a plan, preceded by an approach from the current pose to the cycle start."""

    def __init__(
        self,
        plan: GaitPlan,
        cycles: int,
        q_from,
        now: float,
        sequencing: Sequencing,
        plan_for_next_cycle: Callable[[], GaitPlan] | None = None,
    ):
        if cycles < 1:
            raise ValueError(f"cycles must be >= 1, got {cycles}")
        self.plan = plan
        self.cycles = int(cycles)
        self.sequencing = sequencing
        self._next_plan = plan_for_next_cycle
        self.status = RUNNING
        self.message = ""
        self.cycles_completed = 0
        self._cycle = 0
        self._index = -1  # phase index within the cycle; -1 = the approach
        self._phase: Phase = plan.transition(q_from)
        self._start = float(now)
        self._waiting_since: float | None = None
        self._hold = self._phase.q_start.copy()
        self._pending: list[tuple[int, int]] = [(0, 0)]

    @property
    def cycle(self) -> int:
        """1-based running cycle (0 during the approach)."""
        return self._cycle

    @property
    def phase(self) -> int:
        """1-based phase within the cycle (0 during the approach)."""
        return self._index + 1

    @property
    def distance(self) -> float:
        """Predicted advance over the completed cycles, m."""
        return self.cycles_completed * self.plan.predicted_cycle_distance

    @property
    def hold(self) -> np.ndarray:
        """The pose to hold once the run has ended."""
        return self._hold

    def cancel(self, message: str = "canceled", status: str = CANCELED) -> None:
        """Stop where the command is now (the last commanded pose is held)."""
        if self.status == RUNNING:
            self.status = status
            self.message = message

    def step(self, now: float, measured: np.ndarray | None) -> Step:
        """Advance to time now (with the measured joints, if any); what to command."""
        now = float(now)
        started: list[tuple[int, int]] = []
        if self.status == RUNNING:
            self._advance(now, measured)
        started, self._pending = self._pending, []
        if self.status != RUNNING:
            return self._step(self._hold, np.zeros_like(self._hold), 1.0, started)
        elapsed = now - self._start
        q, qd, _ = self._phase.sample(elapsed)
        q, qd = np.clip(q, self.plan.lower, self.plan.upper), qd
        if self._waiting_since is not None:
            qd = np.zeros_like(qd)
        self._hold = q
        progress = min(max(elapsed / self._phase.duration, 0.0), 1.0)
        return self._step(q, qd, progress, started)

    # internals ----------------------------------------------------------------------
    def _step(self, q, qd, progress, started) -> Step:
        return Step(
            q=q,
            qd=qd,
            cycle=self._cycle,
            phase=self._index + 1,
            progress=progress,
            anchored=self._phase.anchored,
            status=self.status,
            started=started,
        )

    def _advance(self, now: float, measured) -> None:
        while self.status == RUNNING and now - self._start >= self._phase.duration:
            end_time = self._start + self._phase.duration
            if self.sequencing.closed_loop:
                if self._waiting_since is None:
                    self._waiting_since = end_time
                off = self._worst_error(measured)
                if off is not None:
                    if now - end_time > self.sequencing.timeout_s:
                        self._abort(off)
                    return
                self._waiting_since = None
                self._begin_next(now)
            else:
                self._begin_next(end_time)

    def _begin_next(self, start: float) -> None:
        self._hold = self._phase.q_end.copy()
        if self._index + 1 >= len(self.plan.phases) or self._index < 0:
            if self._index >= 0:
                self.cycles_completed += 1
            if self.cycles_completed >= self.cycles:
                self.status = SUCCEEDED
                self.message = f"{self.cycles_completed} cycle(s) of {self.plan.pattern} done"
                return
            if self._index >= 0 and self._next_plan is not None:
                self.plan = self._next_plan()
            self._cycle += 1
            self._index = 0
        else:
            self._index += 1
        self._phase = self.plan.phases[self._index]
        self._start = start
        self._pending.append((self._cycle, self._index + 1))

    def _worst_error(self, measured) -> str | None:
        """None when the measured joints are at the phase end, else what is off."""
        if measured is None:
            return "no joint_states received"
        measured = np.asarray(measured, float)
        target = self._phase.q_end
        low, high = self._phase.arrival
        revolute, linear = split_joints(target)
        error = np.maximum(low - measured, measured - high)  # 0 or less: within the band
        tolerance = np.concatenate(
            [
                np.full(revolute.size, self.sequencing.tolerance_rad),
                np.full(linear.size, self.sequencing.tolerance_m),
            ]
        )
        bad = ~(error <= tolerance)  # NaN counts as off
        if not np.any(bad):
            return None
        ratio = np.where(bad, np.nan_to_num(error / tolerance, nan=np.inf), 0.0)
        j = int(np.argmax(ratio))
        unit = "rad" if j < revolute.size else "m"
        wanted = (
            f"{target[j]:.4g}"
            if np.isclose(low[j], high[j], rtol=0.0, atol=1e-12)
            else f"{low[j]:.4g} to {high[j]:.4g}"  # a pressing anchor: wall to command
        )
        return (
            f"{self.plan.joint_names[j]} is {measured[j]:.4g} {unit}, "
            f"{wanted} {unit} expected (tolerance {tolerance[j]:.4g} {unit})"
        )

    def _abort(self, off: str) -> None:
        name = (
            "the approach"
            if self._index < 0
            else (f"phase {self._index + 1} ({self._phase.name}) of cycle {self._cycle}")
        )
        self.status = ABORTED
        self.message = (
            f"the joints did not reach the end of {name} within "
            f"gait.phase_timeout_s = {self.sequencing.timeout_s:g} s: {off}"
        )
