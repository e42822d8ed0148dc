"""The command stream: the hold and its latch, a goal's end, stop, reset, the gait_state throttle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from snake_gait.changes import read_durations
from snake_gait.errors import GaitError
from snake_gait.params import resolve_gait
from snake_gait.plan import PATTERNS, build_plan
from snake_gait.sequencer import ABORTED, SUCCEEDED, Sequencer, Sequencing
from snake_gait.stream import (
    STATE_RATE_HZ,
    CommandStream,
    GoalProgress,
    StateThrottle,
    goal_pattern,
)

PLAN = build_plan(resolve_gait({}))
PERIOD = 1.0 / STATE_RATE_HZ
OPEN = Sequencing(closed_loop=False)


def stream() -> CommandStream:
    s = CommandStream()
    s.replan(PLAN)
    return s


def inside(plan=PLAN) -> np.ndarray:
    """A pose strictly within every joint's limits (the middle of each range)."""
    return (plan.lower + plan.upper) / 2.0


def ns(t: float) -> int:
    """Seconds as the node clock's integer nanoseconds."""
    return round(t * 1e9)


def start(s: CommandStream, now: float, cycles: int = 1) -> Sequencer:
    return s.begin(Sequencer(PLAN, cycles, s.hold, 0.0, OPEN), PLAN.pattern, ns(now))


def commands(begin_ns: int, ticks: int, period_ns: int = 10_000_000) -> np.ndarray:
    """A goal's first commands when it begins at begin_ns on the node clock."""
    s = stream()
    s.begin(Sequencer(PLAN, 1, s.hold, 0.0, OPEN), PLAN.pattern, begin_ns)
    return np.array([s.tick(begin_ns + k * period_ns).q for k in range(ticks)])


@given(st.integers(1, 10**13))
def test_a_goal_commands_the_same_whenever_it_begins(begin_ns):
    """The run's time is counted from its start in integers: a goal begun at any clock
    time commands bit for bit what one begun at 0 does (in float seconds of the absolute
    clock, a reused graph's goal at 31 s differed by 4e-15 rad from a fresh one's)."""
    np.testing.assert_array_equal(commands(begin_ns, 300), commands(0, 300))


def test_starts_straight_and_idle():
    s = stream()
    tick = s.tick(ns(0.0))
    straight = np.clip(np.zeros(len(PLAN.joint_names)), PLAN.lower, PLAN.upper)
    np.testing.assert_array_equal(tick.q, straight)
    np.testing.assert_array_equal(tick.qd, 0.0)
    assert tick.state.pattern == "" and tick.state.phase == 0 and tick.state.cycle == 0
    assert tick.state.anchored == (False,) * PLAN.geometry.module_count
    assert not s.running and not tick.changed and not tick.cycle_one_started


def test_before_the_first_goal_the_hold_follows_fully_measured_joints_within_limits():
    s = stream()
    q = inside()
    s.on_measured(q)
    np.testing.assert_array_equal(s.tick(ns(0.0)).q, q)
    # a joint not measured: the hold stays where it was
    partial = q + 0.01
    partial[0] = math.nan
    s.on_measured(partial)
    np.testing.assert_array_equal(s.tick(ns(0.1)).q, q)
    # beyond the limits: held at them
    s.on_measured(PLAN.upper + 1.0)
    np.testing.assert_array_equal(s.tick(ns(0.2)).q, PLAN.upper)


def test_at_start_sends_the_measured_hold_and_the_idle_state_unthrottled():
    s = stream()
    assert s.at_start() is None  # no measured pose yet: nothing a command could hold
    partial = inside()
    partial[0] = math.nan
    s.on_measured(partial)
    assert s.at_start() is None
    q = inside()
    s.on_measured(q)
    for _ in range(3):  # every repeat of the start's /clock, whatever the throttle
        tick = s.at_start()
        np.testing.assert_array_equal(tick.q, q)
        np.testing.assert_array_equal(tick.qd, 0.0)
        assert tick.state.pattern == "" and tick.state.phase == 0 and tick.state.cycle == 0
        assert not tick.changed and not tick.cycle_one_started
    # It steps nothing: a goal begun at the start runs from the same hold.
    start(s, 0.0)
    np.testing.assert_array_equal(s.at_start().q, q)
    assert s.running
    # The first tick is unaffected: its state is due as it would be without them.
    assert s.tick(ns(0.01)).state is not None


def test_at_start_of_a_latched_stream_sends_its_hold_without_a_measurement():
    s = stream()
    s.stop(ns(0.0))
    np.testing.assert_array_equal(s.at_start().q, s.hold)


def test_a_goal_latches_the_hold_and_its_end_hands_its_last_pose_back():
    s = stream()
    s.on_measured(PLAN.start.copy())
    run = start(s, 0.0)
    assert s.running and s.latched and s.run_pattern == PLAN.pattern
    end = PLAN.transition(PLAN.start).duration + PLAN.cycle_duration
    t, cycle_one, changes = 0.0, 0, 0
    while s.run is not None:
        tick = s.tick(ns(t))
        cycle_one += tick.cycle_one_started
        changes += tick.changed
        t += 0.01
        assert t < end + 1.0
    assert run.status == SUCCEEDED and t == pytest.approx(end, abs=0.02)
    # cycle 1 begins once; every phase start (approach + 5 phases) and the end are reported
    assert cycle_one == 1 and changes == 1 + len(PLAN.phases) + 1
    np.testing.assert_array_equal(s.hold, run.hold)
    # latched: measured joints elsewhere no longer move the hold
    s.on_measured(inside())
    np.testing.assert_array_equal(s.tick(ns(t)).q, np.clip(run.hold, PLAN.lower, PLAN.upper))


def test_stop_aborts_the_goal_where_it_is_and_holds_that_pose():
    s = stream()
    run = start(s, 0.0)
    commanded = s.tick(ns(0.5)).q
    stopped, message = s.stop(ns(0.5))
    assert stopped and message == "stopped; holding the last commanded pose"
    assert run.status == ABORTED and run.message == "stopped by the stop service"
    np.testing.assert_array_equal(s.hold, commanded)
    tick = s.tick(ns(0.6))
    assert tick.changed and s.run is None
    np.testing.assert_array_equal(tick.q, commanded)
    np.testing.assert_array_equal(tick.qd, 0.0)


def test_stop_while_idle_latches_the_hold():
    s = stream()
    assert s.stop(ns(0.0)) == (False, "idle; holding the current pose")
    s.on_measured(inside())
    np.testing.assert_array_equal(s.hold, np.clip(0.0, PLAN.lower, PLAN.upper))


def test_reset_is_refused_during_a_goal_and_changes_nothing():
    s = stream()
    run = start(s, 0.0)
    s.tick(ns(0.5))
    hold = s.hold.copy()
    assert s.reset() == (False, "a goal is running: cancel it or call stop first")
    assert s.run is run and s.running
    np.testing.assert_array_equal(s.hold, hold)


def test_reset_holds_straight_latched_and_sends_the_state_at_once():
    s = stream()
    s.on_measured(inside())
    s.tick(ns(1.0))
    assert s.reset() == (True, f"reset: holding straight, {PLAN.pattern} planned")
    straight = np.clip(np.zeros(len(PLAN.joint_names)), PLAN.lower, PLAN.upper)
    np.testing.assert_array_equal(s.hold, straight)
    assert s.measured is None and s.latched
    s.on_measured(inside())  # the last run's pose, still reported: not followed
    tick = s.tick(ns(1.0 + PERIOD / 2))  # within the period, same key: due after a reset
    assert tick.state is not None
    np.testing.assert_array_equal(tick.q, straight)


def test_a_new_module_count_holds_straight():
    s = stream()
    s.on_measured(inside())
    bigger = build_plan(resolve_gait({"robot.module_count": PLAN.geometry.module_count + 2}))
    s.replan(bigger)
    assert s.hold.shape == (len(bigger.joint_names),)
    np.testing.assert_array_equal(s.hold, np.clip(0.0, bigger.lower, bigger.upper))


def test_throttle_sends_at_most_once_per_period_and_at_once_on_a_new_key():
    throttle = StateThrottle(ns(0.02))
    assert throttle.due(("", 0, 0), ns(0.0))
    assert not throttle.due(("", 0, 0), ns(0.019))
    assert throttle.due(("", 0, 0), ns(0.02))
    assert throttle.due(("g", 1, 1), ns(0.021))  # new key: at once
    assert throttle.due(("g", 1, 1), ns(0.0))  # time ran backwards (a reset clock)


def test_a_100_hz_stream_sends_its_50_hz_state_every_other_tick():
    """On the stream's grid of 10 ms ticks a 20 ms period is met exactly every other
    tick (in float seconds 0.03 - 0.01 < 0.02 skipped one now and then)."""
    s = stream()
    sent = [k for k in range(1, 200) if s.tick(k * 10_000_000).state is not None]
    assert sent == list(range(1, 200, 2))


@given(
    st.lists(
        st.tuples(st.integers(0, 50_000_000), st.integers(0, 2)),
        min_size=1,
        max_size=60,
    )
)
def test_throttle_property(events):
    """Two states with the same key are never closer than the period; a new key always goes."""
    period = ns(PERIOD)
    throttle, now, sent, last_key = StateThrottle(period), 0, [], None
    for dt, key in events:
        now += dt
        due = throttle.due((key,), now)
        if key != last_key:
            assert due
        if due:
            if sent and sent[-1][1] == key:
                assert now - sent[-1][0] >= period
            sent.append((now, key))
        else:
            assert sent[-1][1] == key and now - sent[-1][0] < period
        last_key = key


def test_read_durations():
    assert read_durations(None) is None and read_durations([]) is None
    assert read_durations([1, 2.5]) == [1.0, 2.5]
    with pytest.raises(GaitError, match="finite"):
        read_durations([1.0, math.inf])
    with pytest.raises(ValueError):
        read_durations(["x"])


def test_goal_pattern():
    assert goal_pattern("", PLAN.pattern, 1) == PLAN.pattern
    other = next(p for p in PATTERNS if p != PLAN.pattern)
    assert goal_pattern(other, PLAN.pattern, 3) == other
    with pytest.raises(GaitError, match="'crawl' is not one of"):
        goal_pattern("crawl", PLAN.pattern, 1)
    with pytest.raises(GaitError, match="cycles must be at least 1"):
        goal_pattern("", PLAN.pattern, 0)


def test_goal_progress_is_due_once_per_new_step_of_the_goal_and_never_in_its_approach():
    progress = GoalProgress()
    assert progress.due(0, 1, 0.0) is None  # the approach to the first cycle's pose
    assert progress.due(1, 0, 0.0) == (1, 0, 0.0)
    assert progress.due(1, 0, 0.0) is None  # told already
    assert progress.due(1, 1, 0.0) == (1, 1, 0.0)
    assert progress.due(1, 1, 0.004) == (1, 1, 0.004)  # the distance moved on
    assert progress.due(2, 0, 0.004) == (2, 0, 0.004)
