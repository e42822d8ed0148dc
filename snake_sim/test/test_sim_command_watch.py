"""CommandWatch: the stale-command rule and the rejected-command counts, without a node."""

from hypothesis import given
from hypothesis import strategies as st
from snake_sim.command_watch import CommandWatch
from snake_sim.step_lock import Event, LockSettings, StepLock


def test_fast_mode_ages_a_command_by_sim_time_from_its_stamp():
    watch = CommandWatch(0.5, fast=True, now=100.0)
    watch.accept(now=100.0)
    assert not watch.goes_stale(2.0, 2.5, now=1e6)  # 0.5 s old: not older than the timeout
    assert watch.goes_stale(2.0, 2.51, now=100.0)  # wall time does not matter in fast mode
    assert watch.holding


def test_real_time_ages_a_command_by_wall_time_since_it_arrived():
    watch = CommandWatch(0.5, fast=False, now=0.0)
    watch.accept(now=10.0)
    assert not watch.goes_stale(0.0, 99.0, now=10.5)  # sim time does not matter here
    assert watch.goes_stale(0.0, 0.0, now=10.51)


def test_stale_once_per_spell_and_a_new_command_ends_it():
    watch = CommandWatch(0.1, fast=True, now=0.0)
    watch.accept(now=0.0)
    assert watch.goes_stale(0.0, 0.2, 0.0)
    assert not watch.goes_stale(0.0, 0.3, 0.0)  # already holding: no second warning
    assert watch.holding
    watch.accept(now=0.0)
    assert not watch.holding
    assert not watch.goes_stale(0.3, 0.35, 0.0)
    assert watch.goes_stale(0.3, 0.45, 0.0)


def test_no_timeout_or_no_command_yet_never_goes_stale():
    assert not CommandWatch(0.0, fast=True, now=0.0).goes_stale(0.0, 1e9, 1e9)
    assert not CommandWatch(0.1, fast=True, now=0.0).goes_stale(None, 1e9, 1e9)


def test_rejections_are_counted_per_kind_and_a_restart_clears_them_and_the_hold():
    watch = CommandWatch(0.1, fast=True, now=0.0)
    for kind in ("nan", "nan", "unknown_joint"):
        watch.reject(kind)
    assert watch.rejected == {"nan": 2, "unknown_joint": 1}
    watch.accept(0.0)
    assert watch.goes_stale(0.0, 1.0, 0.0)
    watch.restart(2.0)
    assert (watch.rejected, watch.holding, watch.timeout) == ({}, False, 2.0)
    assert "2.0 s" in watch.stale_text()


@given(
    st.floats(0.001, 10.0),
    st.lists(st.tuples(st.booleans(), st.floats(0.0, 1.0)), min_size=1, max_size=40),
)
def test_holding_exactly_when_the_latest_command_is_older_than_the_timeout(timeout, events):
    """A sequence of steps (dt each, sim time) and commands: after every step the watch
    holds iff the latest command's age exceeds the timeout, and goes_stale was True
    exactly at the steps where that began."""
    watch = CommandWatch(timeout, fast=True, now=0.0)
    t, stamp, was = 0.0, None, False
    for command, dt in events:
        if command:
            stamp = t
            watch.accept(now=0.0)
            was = False
        t += dt
        began = watch.goes_stale(stamp, t, 0.0)
        expected = stamp is not None and t - stamp > timeout
        assert watch.holding == expected
        assert began == (expected and not was)
        was = expected


def test_step_lock_events_are_described_with_their_timeouts_and_the_sim_time():
    settings = LockSettings(dt=0.01, command_period=0.01, lock_timeout=0.25,
                            first_command_timeout=7.0, consumer_timeout=3.5)  # fmt: skip
    lock = StepLock(settings, 0.0)
    lock.time = 1.25
    lock.command(1.24)
    first, late, consumer = (lock.describe(e) for e in Event)
    assert "7 s" in first and "1.250 s" in first
    assert "sim.lock_timeout = 0.25 s" in late and "1.24" in late
    assert "step_received" in consumer and "sim.consumer_timeout = 3.5 s" in consumer
