"""The fast-mode step lock: when kinematic_sim may advance sim time (docs/kinematic_sim.md).

A pure object, no rclpy and no clock: the node passes the wall time `now` and
what it sees of the graph (how many joint_commands publishers, how many
registered consumers) to `poll`, which says whether to step, whether to repeat
the /clock the graph waits at, and what to warn about. Sim time moves when

- the commands are in: the commander's command stamped at the current sim time
  has arrived when one is due (its period is gait.rate_hz), at most
  sim.lock_timeout of wall time; at the start, the first command of a new
  commander (sim.wait_for_commands, sim.first_command_timeout);
- the consumers are done: every consumer that registered (a publisher of
  step_received) has reported taking the messages of the current sim time's
  step, at most sim.consumer_timeout of wall time per step (its first report:
  sim.first_command_timeout); at the start, sim.consumers of them must exist;
- the pace is under the cap sim.real_time_factor, if one is set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from snake_common.params import table_default

from snake_sim.settings import SIM

EPS = 1e-9  # s: stamps that are equal up to float rounding
STALL_S = 0.02  # s of wall time between polls beyond which the node counts as stalled
CONSUMED = "step_received"  # consumers report here the sim time of the last step they took


class Event(Enum):
    """What a poll gave up waiting for (each is counted and warned about)."""

    FIRST_COMMAND_TIMEOUT = "first_command_timeout"
    LOCK_TIMEOUT = "lock_timeout"
    CONSUMER_TIMEOUT = "consumer_timeout"


@dataclass(frozen=True)
class LockSettings:
    """The fast mode's timings and counts (sim.* parameters)."""

    dt: float  # s of sim time per step
    command_period: float  # s of sim time between the commander's commands
    lock_timeout: float  # s of wall time for a due command
    first_command_timeout: float  # s of wall time for a new commander's or consumer's first
    consumer_timeout: float  # s of wall time for the consumers to take a step
    wait_for_commands: bool = table_default(SIM, "sim.wait_for_commands")
    consumers: int = table_default(SIM, "sim.consumers")  # to wait for before the first step
    real_time_factor: float = table_default(SIM, "sim.real_time_factor")  # cap; 0 = none
    clock_repeat: float = 0.05  # s of wall time between repeats of the /clock waited at
    # Polls further apart than this mean the node itself did not run (descheduled on a
    # loaded machine): that time is not waiting, as the command may sit in its queue.
    max_poll_gap: float = math.inf

    @classmethod
    def from_params(cls, values: dict) -> LockSettings:
        """From the node's parameter values (sim.* and gait.rate_hz)."""
        return cls(
            dt=1.0 / values["sim.rate_hz"],
            command_period=1.0 / values["gait.rate_hz"],
            lock_timeout=values["sim.lock_timeout"],
            first_command_timeout=values["sim.first_command_timeout"],
            consumer_timeout=values["sim.consumer_timeout"],
            wait_for_commands=values["sim.wait_for_commands"],
            consumers=values["sim.consumers"],
            real_time_factor=values["sim.real_time_factor"],
            max_poll_gap=STALL_S,
        )


@dataclass(frozen=True)
class Verdict:
    """What the node does after one poll of the step lock."""

    step: bool = False  # advance sim time by one step now
    repeat_clock: bool = False  # publish /clock at the current time again
    # ... and the step's outputs: a consumer has not reported at all yet, so it may have
    # subscribed after they went out (it reports once it has one of each).
    repeat_outputs: bool = False
    # Held back only by the pace cap: ready at a later wall time, with nothing to come
    # from the graph. Any other wait ends with a command or a consumer's report (the node
    # polls again when one arrives) or with a timeout, so the node need not poll often.
    paced: bool = False
    event: Event | None = None  # a wait that expired in this poll


class _Wait:
    """Wall time spent waiting at one sim time, for one reason."""

    def __init__(self):
        self.since: float | None = None

    def expired(self, now: float, bound: float) -> bool:
        if self.since is None:
            self.since = now
        if now - self.since >= bound:
            self.since = None
            return True
        return False

    def clear(self) -> None:
        self.since = None

    def shift(self, gap: float) -> None:
        """gap seconds did not count as waiting."""
        if self.since is not None:
            self.since += gap


class StepLock:
    """The handshake between the sim's clock, its commander and its consumers."""

    def __init__(self, settings: LockSettings, now: float):
        self.settings = settings
        self.time = 0.0  # s: the sim time published on /clock
        self.steps = 0
        self.command_stamp: float | None = None  # sim time of the latest valid command
        self.commander_since: float | None = None  # sim time the commander(s) appeared
        self.first_pending = False  # the new commander's first command has not come yet
        self.silent = False  # a commander that sent nothing within first_command_timeout
        self._heard = False  # a command came since the commander (re)appeared
        self.acks: dict[str, float] = {}  # consumer -> latest sim time it reported taken
        self.counts = {event: 0 for event in Event}
        self._commands = _Wait()
        self._consumers = _Wait()
        self._clock_sent = -math.inf
        self._unready = False  # the last poll waited for a consumer's first report
        self._wall_start = now
        self._last_poll = now

    # inputs ---------------------------------------------------------------------------
    def command(self, stamp: float) -> None:
        """A valid joint command stamped at sim time `stamp` has arrived."""
        self.command_stamp = stamp
        self.first_pending = self.silent = False
        self._heard = True

    def consumed(self, consumer: str, stamp: float) -> None:
        """`consumer` has taken every message of the steps up to sim time `stamp`."""
        self.acks[consumer] = max(stamp, self.acks.get(consumer, -math.inf))

    def restart(self) -> None:
        """A new run (the model was reset): wait for the commander's first command again,
        and count the new run's timeouts from zero."""
        self.counts = {event: 0 for event in Event}
        self.command_stamp = None
        self.commander_since = None
        self._heard = False

    def describe(self, event: Event) -> str:
        """The warning for an event a poll returned, at the current sim time."""
        t, s = self.time, self.settings
        return {
            Event.FIRST_COMMAND_TIMEOUT: f"no joint_commands within "
            f"{s.first_command_timeout:g} s of a publisher appearing (sim time {t:.3f} s): "
            "stepping without waiting until the first command arrives",
            Event.LOCK_TIMEOUT: f"joint_commands for sim time {t:.3f} s not in within "
            f"sim.lock_timeout = {s.lock_timeout:g} s (latest stamped "
            f"{self.command_stamp!r}, sim time {t!r}): stepping without them "
            "(this run is not lockstep)",
            Event.CONSUMER_TIMEOUT: f"a {CONSUMED} consumer has not taken sim time {t:.3f} s "
            f"within sim.consumer_timeout = {s.consumer_timeout:g} s: stepping on "
            "(it may lose messages)",
        }[event]

    @property
    def clock_sent_at(self) -> float:
        """Wall time of the last /clock the node published."""
        return self._clock_sent

    def clock_sent(self, now: float) -> None:
        """The node has published /clock = self.time at wall time `now`."""
        self._clock_sent = now

    def advance(self) -> float:
        """One step taken: the new sim time."""
        self.steps += 1
        self.time += self.settings.dt
        return self.time

    # the decision ---------------------------------------------------------------------
    def poll(self, now: float, commanders: int, consumers: int) -> Verdict:
        """Whether to step at wall time `now`, given the graph's commanders and consumers."""
        self._unready = False
        stalled = now - self._last_poll - self.settings.max_poll_gap
        if stalled > 0:
            # We were not running: a command that came meanwhile is still queued behind
            # this poll (rclpy runs timers before subscriptions). A gap counts as waiting
            # up to max_poll_gap only, so a node that is merely slow still times out.
            self._commands.shift(stalled)
            self._consumers.shift(stalled)
        self._last_poll = now
        ready, event = self._commands_ready(now, commanders)
        if ready:
            ready, consumer_event = self._consumers_ready(now, consumers)
            event = event or consumer_event
        if event is not None:
            self.counts[event] += 1
        if not ready:
            repeat = now - self._clock_sent >= self.settings.clock_repeat
            return Verdict(
                repeat_clock=repeat, repeat_outputs=repeat and self._unready, event=event
            )
        cap = self.settings.real_time_factor
        if cap > 0 and self.time + self.settings.dt > cap * (now - self._wall_start):
            return Verdict(paced=True, event=event)
        return Verdict(step=True, event=event)

    def _commands_ready(self, now: float, commanders: int) -> tuple[bool, Event | None]:
        s = self.settings
        wait = self._commands
        if commanders == 0:
            self.commander_since = None
            self._heard = False
            # Before any commander appears, time waits for the graph (sim.wait_for_commands).
            if self.steps == 0 and s.wait_for_commands:
                wait.expired(now, math.inf)
                return False, None
            wait.clear()
            return True, None
        if self.commander_since is None:
            self.commander_since = self.time
            # Its first command may be in before we noticed the commander: not awaited then.
            self.first_pending = s.wait_for_commands and not self._heard
            self.silent = False
            wait.clear()
        if self.first_pending:
            # A commander answering /clock sends at once; one on a sim-time timer first
            # fires one period after it appeared. Past that, nothing but its command moves time.
            if self.time < self.commander_since + s.command_period - EPS:
                return wait.expired(now, s.lock_timeout), None
            if wait.expired(now, s.first_command_timeout):
                self.first_pending, self.silent = False, True
                return True, Event.FIRST_COMMAND_TIMEOUT
            return False, None
        if self.command_stamp is None or self.silent:
            wait.clear()
            return True, None  # a commander that does not command: nothing to wait for
        due = self.time >= self.command_stamp + s.command_period - 0.5 * s.dt
        fresh = self.command_stamp >= self.time - EPS
        if fresh or not due:
            wait.clear()
            return True, None
        if wait.expired(now, s.lock_timeout):
            return True, Event.LOCK_TIMEOUT
        return False, None

    def _consumers_ready(self, now: float, consumers: int) -> tuple[bool, Event | None]:
        wait = self._consumers
        expected = self.settings.consumers
        if self.steps == 0 and (consumers < expected or len(self.acks) < expected):
            # Time starts with its expected consumers, each ready, unbounded: a recorder
            # reports only once every topic it records has a publisher (slow to start).
            self._unready = True
            wait.expired(now, math.inf)
            return False, None
        if consumers <= 0:
            wait.clear()
            return True, None
        # A consumer that left keeps its last (old) report: count the freshest ones.
        latest = sorted(self.acks.values(), reverse=True)[:consumers]
        if len(latest) < consumers:
            self._unready = True
            bound = self.settings.first_command_timeout  # a consumer still getting ready
        elif self.steps == 0 or latest[-1] >= self.time - EPS:
            wait.clear()  # every consumer is ready, or has taken the current step
            return True, None
        else:
            bound = self.settings.consumer_timeout
        if wait.expired(now, bound):
            return True, Event.CONSUMER_TIMEOUT
        return False, None

    def real_time_factor(self, now: float) -> float:
        """Sim time per wall time since the lock was made."""
        wall = now - self._wall_start
        return self.time / wall if wall > 0 else 0.0
