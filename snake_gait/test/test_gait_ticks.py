"""snake_gait.ticks: the command stream's ticks on a jumping sim clock."""

import pytest
from hypothesis import given
from hypothesis import strategies as st
from snake_gait.ticks import StartHold, TickSchedule

P = 10_000_000  # 100 Hz in ns


def test_a_step_locked_clock_ticks_once_per_period_from_one_period_after_the_start():
    s = TickSchedule(P, 0)
    assert not s.step(0)  # the start itself: the timer first fires one period later
    assert [s.step(k * P) for k in range(1, 6)] == [True] * 5


def test_a_clock_twice_as_fine_ticks_every_other_step():
    s = TickSchedule(P, 0)
    assert [s.step(k * P // 2) for k in range(1, 9)] == [False, True] * 4


def test_a_jump_over_several_periods_ticks_once_and_keeps_the_grid():
    s = TickSchedule(P, 3)  # started at 3 ns: grid 3 + k P
    assert s.step(5 * P + 7)
    assert not s.step(5 * P + 8) and not s.step(6 * P + 2)
    assert s.step(6 * P + 3)


def test_repeats_of_one_time_tick_once():
    s = TickSchedule(P, 0)
    assert s.step(P) and not s.step(P) and not s.step(P)


def test_a_jump_back_starts_the_period_again():
    s = TickSchedule(P, 0)
    assert s.step(10 * P)
    assert not s.step(2 * P)
    assert not s.step(3 * P - 1) and s.step(3 * P)


def test_a_period_must_be_positive():
    with pytest.raises(ValueError, match="positive"):
        TickSchedule(0, 0)


@given(
    start=st.integers(0, 10**12),
    period=st.integers(1, 10**9),
    jumps=st.lists(st.integers(0, 3 * 10**9), min_size=1, max_size=60),
)
def test_a_tick_is_due_exactly_when_a_grid_point_passed_since_the_last(start, period, jumps):
    s = TickSchedule(period, start)
    last_tick, now = start, start
    for jump in jumps:
        now += jump
        # independent: is there a k >= 1 with last_tick < start + k period <= now?
        k = (now - start) // period
        expected = k >= 1 and start + k * period > last_tick
        assert s.step(now) is expected, (now, last_tick)
        if expected:
            last_tick = now


def test_the_start_holds_while_the_first_time_repeats_and_is_over_once_it_moves():
    h = StartHold()
    assert h.holding(5 * P) and h.holding(5 * P) and h.holding(5 * P)
    assert not h.holding(6 * P)
    # over for good: a later hold (a run's end, a reset) is no start
    assert not h.holding(6 * P) and not h.holding(5 * P) and h.over


@given(st.lists(st.integers(0, 10**12), min_size=1, max_size=30))
def test_the_start_holds_exactly_for_the_leading_repeats_of_the_first_time(times):
    h = StartHold()
    got = [h.holding(t) for t in times]
    lead = next((i for i, t in enumerate(times) if t != times[0]), len(times))
    assert got == [True] * lead + [False] * (len(times) - lead)
