"""The gait_planner's command stream: what to command at each tick, and when gait_state is due.

A pure object, no rclpy and no clock (as snake_gait.sequencer): the node passes
its clock's time in integer nanoseconds and what it receives, and publishes what
the stream returns.

- Idle, the stream holds a pose. Before the first goal it follows the measured
  joints (the robot stays where it is); a goal, the stop service or a reset
  latches the hold, after which measured joints no longer move it.
- A goal runs a Sequencer on the time since the goal began, counted in integer
  nanoseconds before it becomes seconds: a goal's commands do not depend on when
  it starts. (In float seconds of the absolute clock they did, by rounding: a
  reused experiment graph's goal at sim time 31 s and a fresh graph's at 0 gave
  commands 4e-15 rad apart, which the contact model grew to micrometres.)
- A goal runs a Sequencer; when it ends, its last commanded pose is the hold.
- Every command is clipped to the joint limits of the plan it comes from: a last
  guard, never a setpoint outside them.
- gait_state is due at most STATE_RATE_HZ, and at once when the pattern, cycle,
  phase or anchor curve changes (StateThrottle).
- reset: a new run as a fresh node would start it, holding straight, latched
  (the simulator still reports the last run's pose until it has reset too).
- at_start: the hold and the idle state, sent while sim time waits at its start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from snake_common.stamps import NS_PER_S

from snake_gait.errors import GaitError
from snake_gait.plan import PATTERNS, GaitPlan
from snake_gait.sequencer import ABORTED, RUNNING, Sequencer

STATE_RATE_HZ = 50.0
PHASE_IDLE = 0  # snake_msgs/GaitState PHASE_IDLE: the phase reported while no goal runs


def goal_pattern(requested: str, default: str, cycles: int) -> str:
    """The pattern a locomote goal runs: its own, or `default` (gait.pattern) when it names
    none. GaitError when that pattern is unknown or fewer than 1 cycle is asked for."""
    pattern = requested or default
    if pattern not in PATTERNS:
        raise GaitError(f"pattern {requested!r} is not one of {', '.join(PATTERNS)}")
    if cycles < 1:
        raise GaitError("cycles must be at least 1")
    return pattern


class StateThrottle:
    """When gait_state is due: at most once per period, at once when its key changes.

    Integer nanoseconds, as the node clock counts them: in float seconds the 50 Hz
    period skipped the 100 Hz stream's ticks now and then (0.03 - 0.01 < 0.02), so the
    state came at 10, 40, 60 ms, 33 Hz at times.
    """

    def __init__(self, period_ns: int = round(NS_PER_S / STATE_RATE_HZ)):
        self.period_ns = int(period_ns)
        self.reset()

    def reset(self) -> None:
        """Forget the last state: the next one is due whatever its key."""
        self._key: tuple = ()
        self._time_ns: int | None = None

    def due(self, key: tuple, now_ns: int) -> bool:
        """Whether a state with this key is due at now_ns; if so, it counts as sent.

        Time running backwards (a reset sim clock) makes it due, as a changed key does.
        """
        now_ns = int(now_ns)
        last = self._time_ns
        if key != self._key or last is None or not 0 <= now_ns - last < self.period_ns:
            self._key, self._time_ns = key, now_ns
            return True
        return False


class GoalProgress:
    """A goal's feedback: due once per new (cycle, phase, distance), none during its
    approach (cycle 0), so a client sees each step of the goal once."""

    def __init__(self):
        self._last: tuple | None = None

    def due(self, cycle: int, phase: int, distance: float) -> tuple | None:
        """(cycle, phase, distance) if the client has not been told it yet, else None."""
        where = (cycle, phase, distance)
        if cycle <= 0 or where == self._last:
            return None
        self._last = where
        return where


@dataclass(frozen=True)
class GaitStateFields:
    """What gait_state says at one tick (the node adds the plan's fields and the stamp)."""

    pattern: str  # "" while idle
    cycle: int
    phase: int
    progress: float
    anchored: tuple[bool, ...]


def idle_state(plan: GaitPlan) -> GaitStateFields:
    """gait_state while no goal runs."""
    return GaitStateFields("", 0, PHASE_IDLE, 0.0, (False,) * plan.geometry.module_count)


@dataclass(frozen=True)
class Tick:
    """What one tick of the stream commands and reports."""

    q: np.ndarray
    qd: np.ndarray
    plan: GaitPlan  # the plan q comes from: the goal's, or the stream's while idle
    state: GaitStateFields | None  # gait_state to publish now, or None (throttled)
    cycle_one_started: bool  # the goal's first cycle began: its travel counts from here
    changed: bool  # the goal moved to a new phase or ended: its client is due a report


class CommandStream:
    """The hold pose, the running goal and the gait_state throttle of the gait_planner."""

    def __init__(self, throttle: StateThrottle | None = None):
        self.plan: GaitPlan | None = None  # the stream's plan while idle (replan sets it)
        self.run: Sequencer | None = None
        self.run_pattern = ""  # the running goal's pattern (what a change is checked against)
        self.run_start_ns = 0  # the node clock's time the running goal began at
        self.measured: np.ndarray | None = None
        self.hold = np.zeros(0)
        self.latched = False  # the hold no longer follows the measured joints
        self.throttle = throttle or StateThrottle()

    @property
    def running(self) -> bool:
        """Whether a goal runs (it may have ended and not been ticked yet: then False)."""
        return self.run is not None and self.run.status == RUNNING

    def replan(self, plan: GaitPlan) -> None:
        """The stream's new plan: the hold stays, within its limits (straight if the
        module count changed)."""
        self.plan = plan
        if self.hold.size != len(plan.joint_names):
            self.hold = np.zeros(len(plan.joint_names))
        self.hold = np.clip(self.hold, plan.lower, plan.upper)

    def on_measured(self, q: np.ndarray) -> None:
        """The measured joints (NaN where not measured); before the first goal the hold
        follows them when every joint is measured."""
        self.measured = q
        if not self.latched and self.run is None and np.all(np.isfinite(q)):
            self.hold = np.clip(q, self.plan.lower, self.plan.upper)

    def begin(self, run: Sequencer, pattern: str, now_ns: int) -> Sequencer:
        """A goal starts running `run` at the node clock's now_ns; returns it. `run` starts
        from self.hold at time 0: it runs on the time since now_ns (run_time)."""
        self.run, self.run_pattern, self.run_start_ns = run, pattern, int(now_ns)
        self.latched = True
        return run

    def run_time(self, now_ns: int) -> float:
        """Seconds since the running goal began, from integer nanoseconds."""
        return (int(now_ns) - self.run_start_ns) / NS_PER_S

    def tick(self, now_ns: int) -> Tick:
        """The command at the node clock's now_ns: the running goal's step, or the hold."""
        run, step = self.run, None
        cycle_one = changed = False
        if run is not None:
            step = run.step(self.run_time(now_ns), self.measured)
            cycle_one = (1, 1) in step.started
            changed = bool(step.started) or run.status != RUNNING
            if run.status != RUNNING:
                # The goal's coroutine keeps its run to report it; the stream holds its end.
                self.hold, self.run = run.hold.copy(), None
        if self.run is None:
            plan = self.plan
            q, qd = self.hold, np.zeros_like(self.hold)
            fields = idle_state(plan)
        else:
            plan = run.plan
            q, qd = step.q, step.qd
            fields = GaitStateFields(
                plan.pattern, step.cycle, step.phase, step.progress, step.anchored
            )
        q = np.clip(q, plan.lower, plan.upper)
        key = (fields.pattern, fields.cycle, fields.phase, plan.anchor_curve)
        state = fields if self.throttle.due(key, now_ns) else None
        return Tick(q, qd, plan, state, cycle_one, changed)

    def at_start(self) -> Tick | None:
        """What to send while sim time stands at its start, before the first tick: the
        hold and the idle state, so that every subscriber has heard this node before time
        moves (a subscriber waits for that: snake_record.session). Nothing is stepped or
        throttled. None while the hold does not follow the measured joints yet."""
        plan = self.plan
        if not self.latched and (self.measured is None or not np.all(np.isfinite(self.measured))):
            return None
        q = np.clip(self.hold, plan.lower, plan.upper)
        fields = idle_state(plan)
        return Tick(q, np.zeros_like(q), plan, fields, False, False)

    def stop(self, now_ns: int) -> tuple[bool, str]:
        """The stop service: abort a running goal where it is now, hold, latch.

        Returns whether a goal was stopped (its client is due a report) and the answer."""
        stopped = self.running
        if stopped:
            self.run.cancel("stopped by the stop service", status=ABORTED)
            self.run.step(self.run_time(now_ns), self.measured)
            self.hold = self.run.hold.copy()
            message = "stopped; holding the last commanded pose"
        else:
            message = "idle; holding the current pose"
        self.latched = True
        return stopped, message

    def abort(self, message: str) -> None:
        """End a goal that has not ended yet as aborted (shutdown)."""
        if self.run is not None:
            self.run.cancel(message, status=ABORTED)

    def reset(self) -> tuple[bool, str]:
        """A new run, as a fresh stream would start it, holding straight; refused during a goal.

        Returns whether it was done and the answer of the ~/reset service."""
        if self.running:
            return False, "a goal is running: cancel it or call stop first"
        self.run = None
        # Straight, latched: until the sim has reset too, joint_states still carry the
        # last run's pose, which an unlatched hold would follow and command again.
        self.hold = np.clip(np.zeros(len(self.plan.joint_names)), self.plan.lower, self.plan.upper)
        self.latched = True
        self.measured = None
        self.throttle.reset()
        return True, f"reset: holding straight, {self.plan.pattern} planned"
