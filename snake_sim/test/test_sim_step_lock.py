"""snake_sim.step_lock: the fast-mode handshake, driven directly with wall times."""

import pytest
from snake_sim.step_lock import Event, LockSettings, StepLock

DT = 0.01  # 100 Hz steps
PERIOD = 0.02  # 50 Hz commands


def lock(**overrides):
    settings = dict(
        dt=DT,
        command_period=PERIOD,
        lock_timeout=0.2,
        first_command_timeout=10.0,
        consumer_timeout=1.0,
        wait_for_commands=True,
    )
    settings.update(overrides)
    return StepLock(LockSettings(**settings), now=0.0)


def step(lk, now, commanders=1, consumers=0):
    v = lk.poll(now, commanders, consumers)
    if v.step:
        lk.advance()
    return v


def test_time_stands_still_until_a_commander_appears_and_repeats_its_clock():
    lk = lock()
    lk.clock_sent(0.0)
    assert not lk.poll(0.01, 0, 0).step
    v = lk.poll(100.0, 0, 0)  # no commander, ever: no bound
    assert not v.step and v.repeat_clock
    lk.clock_sent(100.0)
    assert not lk.poll(100.01, 0, 0).repeat_clock  # 10 ms < the 50 ms repeat period


def test_a_sim_time_commander_gets_one_period_then_its_first_command_is_awaited():
    lk = lock()
    # Within the period after it appeared, each step waits sim.lock_timeout for a
    # commander that answers /clock at once, then steps: a sim-time timer fires later.
    assert not step(lk, 0.0).step
    assert step(lk, 0.2).step
    assert not step(lk, 0.2).step
    assert step(lk, 0.4).step
    assert lk.time == pytest.approx(PERIOD)
    assert not step(lk, 5.0).step  # now only its first command moves time
    lk.command(PERIOD)
    assert step(lk, 5.0).step


def test_a_commander_that_answers_the_clock_is_not_waited_out():
    lk = lock()
    assert not step(lk, 0.0).step
    lk.command(0.0)
    assert step(lk, 0.001).step


def test_a_first_command_that_came_before_the_commander_was_noticed_counts():
    lk = lock()
    lk.command(0.0)
    assert step(lk, 0.0).step


def test_a_due_command_is_awaited_and_a_fresh_one_releases():
    lk = lock()
    lk.command(0.0)
    assert step(lk, 0.0).step  # t = 0.01: the next command is due at 0.02
    assert step(lk, 0.0).step  # t = 0.02
    assert not step(lk, 0.05).step
    lk.command(lk.time)
    assert step(lk, 0.06).step


def test_a_command_that_does_not_come_is_stepped_past_after_lock_timeout_and_counted():
    lk = lock()
    lk.command(0.0)
    step(lk, 0.0)
    step(lk, 0.0)
    assert not step(lk, 1.0).step
    assert not step(lk, 1.19).step
    v = step(lk, 1.25)
    assert v.step and v.event is Event.LOCK_TIMEOUT
    assert lk.counts[Event.LOCK_TIMEOUT] == 1
    lk.restart()  # a new run (a reused graph's next bag) counts its own
    assert lk.counts[Event.LOCK_TIMEOUT] == 0


def test_a_silent_commander_is_stepped_past_once_and_then_not_awaited():
    lk = lock(first_command_timeout=0.5, lock_timeout=0.0)
    step(lk, 0.0)
    step(lk, 0.0)
    assert lk.time == pytest.approx(PERIOD)
    assert not step(lk, 0.0).step
    v = step(lk, 0.5)
    assert v.step and v.event is Event.FIRST_COMMAND_TIMEOUT
    assert all(step(lk, 0.5).step for _ in range(10))


def test_a_consumer_is_awaited_until_it_has_taken_the_current_step():
    lk = lock()
    lk.command(0.0)
    assert not step(lk, 0.0, consumers=1).step  # registered, not ready yet
    lk.consumed("/snake/recorder", 0.0)
    assert step(lk, 0.0, consumers=1).step  # t = 0.01
    assert not step(lk, 0.0, consumers=1).step  # the step at 0.01 is not taken yet
    lk.consumed("/snake/recorder", 0.01)
    assert step(lk, 0.0, consumers=1).step


def test_the_slowest_of_several_consumers_sets_the_pace():
    lk = lock(wait_for_commands=False)
    lk.consumed("a", 0.0)
    lk.consumed("b", 0.0)
    assert step(lk, 0.0, commanders=0, consumers=2).step
    lk.consumed("a", 0.01)
    assert not step(lk, 0.0, commanders=0, consumers=2).step
    lk.consumed("b", 0.01)
    assert step(lk, 0.0, commanders=0, consumers=2).step


def test_a_consumer_that_left_does_not_hold_time():
    lk = lock(wait_for_commands=False)
    lk.consumed("gone", 0.0)
    lk.consumed("stays", 0.0)
    step(lk, 0.0, commanders=0, consumers=2)
    lk.consumed("stays", 0.01)
    assert step(lk, 0.0, commanders=0, consumers=1).step  # "gone" unpublished


def test_a_stalled_consumer_is_stepped_past_after_consumer_timeout_and_counted():
    lk = lock(wait_for_commands=False, consumer_timeout=0.3)
    lk.consumed("slow", 0.0)
    step(lk, 0.0, commanders=0, consumers=1)
    assert not step(lk, 1.0, commanders=0, consumers=1).step
    v = step(lk, 1.3, commanders=0, consumers=1)
    assert v.step and v.event is Event.CONSUMER_TIMEOUT
    assert lk.counts[Event.CONSUMER_TIMEOUT] == 1
    assert not step(lk, 1.3, commanders=0, consumers=1).step  # each step is awaited again


def test_commands_and_consumers_are_both_needed():
    lk = lock()
    lk.command(0.0)
    lk.consumed("rec", 0.0)
    assert step(lk, 0.0, consumers=1).step  # t = 0.01
    lk.consumed("rec", lk.time)
    assert step(lk, 0.0, consumers=1).step  # t = 0.02
    lk.consumed("rec", lk.time)
    assert not step(lk, 0.05, consumers=1).step  # consumer done, the command is due
    lk.command(lk.time)
    assert step(lk, 0.05, consumers=1).step


def test_the_real_time_factor_caps_the_pace():
    lk = lock(wait_for_commands=False, real_time_factor=1.0)
    v = lk.poll(0.005, 0, 0)  # 10 ms of sim time after 5 ms of wall time
    assert not v.step and v.paced  # ... ready soon by itself: the node polls on
    assert lk.poll(0.01, 0, 0).step


def test_only_the_pace_cap_is_a_wait_that_no_message_ends():
    # Waits for a command or a consumer end with that message (the node polls again on
    # it) or a timeout: the node may poll rarely then, and often only while paced.
    lk = lock(real_time_factor=1.0)
    assert not lk.poll(0.0, 0, 0).paced  # no commander yet
    lk.command(0.0)
    assert lk.poll(0.001, 1, 0).paced  # ready, but 10 ms of sim time after 1 ms of wall
    assert step(lk, 0.01).step
    assert step(lk, 0.02).step
    v = lk.poll(0.03, 1, 0)  # at sim time 0.02 the next command is due
    assert not v.step and not v.paced
    lk.command(lk.time)
    lk.consumed("rec", 0.0)
    v = lk.poll(0.04, 1, 1)  # the consumer has not taken t = 0.02
    assert not v.step and not v.paced


def test_restart_waits_for_the_commanders_first_command_again():
    lk = lock()
    lk.command(0.0)
    for _ in range(3):
        step(lk, 0.0)
    lk.command(lk.time)
    lk.restart()
    assert lk.command_stamp is None
    assert not step(lk, 0.0).step  # the period after a restart: lock_timeout per step
    assert step(lk, 0.2).step
    assert step(lk, 0.2).event is None  # ... not counted as a lock timeout
    assert lk.counts[Event.LOCK_TIMEOUT] == 0


def test_outputs_are_repeated_only_while_a_consumer_has_not_reported_at_all():
    lk = lock(wait_for_commands=False)
    v = lk.poll(0.0, 0, 1)
    assert not v.step and v.repeat_clock and v.repeat_outputs
    lk.clock_sent(0.0)
    lk.consumed("rec", 0.0)
    assert step(lk, 0.01, commanders=0, consumers=1).step
    v = lk.poll(0.1, 0, 1)  # waits for the step at 0.01 to be taken: /clock only
    assert not v.step and v.repeat_clock and not v.repeat_outputs


def test_time_starts_only_with_the_expected_consumers():
    lk = lock(wait_for_commands=False, consumers=1)
    assert not lk.poll(1000.0, 0, 0).step  # no bound: the graph is not complete
    v = lk.poll(1000.0, 0, 1)
    assert not v.step and v.repeat_outputs
    assert not lk.poll(5000.0, 0, 1).step  # no first_command_timeout for the expected one
    lk.consumed("rec", 0.0)
    assert lk.poll(5000.0, 0, 1).step


def test_time_the_node_itself_was_stalled_is_not_counted_as_waiting():
    lk = StepLock(LockSettings(DT, PERIOD, 0.2, 10.0, 1.0, max_poll_gap=0.02), now=0.0)
    lk.command(0.0)
    step(lk, 0.0)
    step(lk, 0.001)
    assert not step(lk, 0.002).step  # t = 0.02: waits for its command
    # Descheduled for 0.3 s: more than lock_timeout, but the command may be queued.
    v = step(lk, 0.302)
    assert not v.step and v.event is None
    lk.command(lk.time)  # ... and here it is, taken right after that poll
    assert step(lk, 0.303).step
    assert lk.counts[Event.LOCK_TIMEOUT] == 0


def _poll_until_step(poll_every: float, give_up: float):
    """A lock (0.2 s timeout, polls more than 20 ms apart count 20 ms) whose first step
    was taken and whose next command never comes, polled every poll_every seconds:
    (the verdict that stepped, its time)."""
    lk = StepLock(LockSettings(DT, PERIOD, 0.2, 10.0, 1.0, max_poll_gap=0.02), now=0.0)
    lk.command(0.0)
    step(lk, 0.0)
    step(lk, 0.0)
    t, v = 0.0, None
    while t < give_up and not (v and v.step):
        t += poll_every
        v = step(lk, t)
    return v, t


def test_a_command_missing_while_the_node_runs_still_times_out():
    v, t = _poll_until_step(0.01, give_up=0.25)
    assert v.step and v.event is Event.LOCK_TIMEOUT and t == pytest.approx(0.2, abs=0.011)


def test_a_node_polling_slowly_still_times_out():
    v, t = _poll_until_step(0.03, give_up=1.0)  # 30 ms between polls: 20 ms of each count
    assert v.step and v.event is Event.LOCK_TIMEOUT and t == pytest.approx(0.33, abs=0.031)


@pytest.mark.parametrize(
    ("mode", "use_sim_time", "runs"),
    [
        ("auto", True, "fast"),
        ("auto", False, "realtime"),
        ("fast", False, "fast"),
        ("realtime", True, "realtime"),
    ],
)
def test_sim_mode_auto_follows_use_sim_time_and_the_others_stand(mode, use_sim_time, runs):
    from snake_sim.settings import Mode

    assert Mode(mode).resolve(use_sim_time) == runs
