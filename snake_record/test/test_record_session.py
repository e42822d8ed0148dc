"""snake_record.session: the recorder's state, per-topic losses, /clock buffer, step ack."""

import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from snake_common.stamps import cdr_stamp_ns as stamp_ns
from snake_record.session import RecordingSession, State, TopicRecord


def cdr(sec: int, nanosec: int, rest: bytes = b"", little: bool = True) -> bytes:
    """A CDR message that starts with a builtin_interfaces/Time (a Header, or a Clock)."""
    head = b"\x00\x01\x00\x00" if little else b"\x00\x00\x00\x00"
    return head + struct.pack("<iI" if little else ">iI", sec, nanosec) + rest


def info(seq=0, received=0, source=0):
    return {
        "publication_sequence_number": seq,
        "received_timestamp": received,
        "source_timestamp": source,
    }


def session(sim_time=False, steps=(), topics=("/a",), **kw):
    s = RecordingSession(sim_time, steps, **kw)
    for t in topics:
        s.add(t, TopicRecord("std_msgs/msg/Header", publishers=1))
    s.started()
    return s


@given(st.integers(-(2**31), 2**31 - 1), st.integers(0, 999_999_999), st.booleans())
def test_stamp_is_read_in_either_byte_order(sec, nanosec, little):
    assert stamp_ns(cdr(sec, nanosec, b"frame", little)) == sec * 10**9 + nanosec


def test_wall_time_uses_the_middlewares_receive_time_and_keeps_the_sequence():
    s = session()
    (w,) = s.receive("/a", b"x", info(seq=7, received=123, source=100), now_ns=999)
    assert (w.log_time, w.publish_time, w.sequence) == (123, 100, 7)
    (w,) = s.receive("/a", b"x", info(seq=8), now_ns=999)
    assert w.log_time == 999  # no receive stamp from the middleware: the node's time


def test_a_sequence_gap_is_counted_per_topic_as_lost():
    s = session(topics=("/a", "/b"))
    for seq in (1, 2, 5, 6):
        s.receive("/a", b"x", info(seq), 1)
    s.receive("/b", b"x", info(1), 1)
    assert s.lost() == {"/a": 2, "/b": 0}
    level, message, values = s.status({})
    assert level == "warn" and "2 message(s) lost" in message
    assert values["/a lost"] == 2 and values["lost"] == 2


def test_lost_events_and_gaps_of_the_same_loss_count_once_and_failed_writes_add():
    s = session()
    for seq in (1, 4):
        s.receive("/a", b"x", info(seq), 1)
    s.lost_event("/a", 2)  # the middleware saw the same two
    s.write_failed("/a")
    assert s.lost() == {"/a": 3}


def test_with_several_publishers_gaps_are_not_guessed_and_a_change_restarts_counting():
    s = session()
    assert s.publishers_changed("/a", 2)
    for seq in (1, 9, 2, 10):  # two writers interleaved
        s.receive("/a", b"x", info(seq), 1)
    assert s.lost() == {"/a": 0}
    assert s.publishers_changed("/a", 1)
    assert not s.publishers_changed("/a", 1)
    for seq in (1, 2, 3):
        s.receive("/a", b"x", info(seq), 1)
    assert s.lost() == {"/a": 0}


def test_before_the_first_clock_messages_wait_and_are_stamped_with_it_in_order():
    s = session(sim_time=True)
    assert s.receive("/a", b"1", info(1), now_ns=0) == []
    assert s.receive("/a", b"2", info(2), now_ns=0) == []
    writes = s.receive("/a", b"3", info(3), now_ns=5_000)
    assert [(w.data, w.log_time) for w in writes] == [(b"1", 5_000), (b"2", 5_000), (b"3", 5_000)]
    assert s.before_clock == []


def test_the_clock_buffer_is_bounded_then_writes_at_zero():
    s = session(sim_time=True, max_before_clock=2)
    s.receive("/a", b"1", info(1), 0)
    s.receive("/a", b"2", info(2), 0)
    writes = s.receive("/a", b"3", info(3), 0)
    assert [w.data for w in writes] == [b"1", b"2", b"3"]


def test_paused_messages_are_not_recorded_and_not_lost():
    s = session()
    assert s.pause() is None
    assert s.receive("/a", b"x", info(1), 1) == []
    assert s.receive("/a", b"x", info(2), 1) == []
    assert s.not_recorded == 2 and s.lost() == {"/a": 0}
    assert s.resume() is None
    assert len(s.receive("/a", b"x", info(3), 1)) == 1


def test_state_machine_refuses_what_does_not_apply():
    s = session()
    assert s.resume() == "cannot resume: recording"
    assert s.can_start() == "already recording"
    s.stopped()
    assert s.state is State.STOPPED and s.can_start() is None
    assert s.pause() == "cannot pause: stopped"
    assert s.fail("disk full") and not s.fail("again")
    s.stopped()  # a failure stays a failure
    assert s.state is State.FAILED
    assert s.can_start() == "recording failed: again"
    level, message, _ = s.status({})
    assert (level, message) == ("error", "failed: again")


def test_the_step_ack_is_the_oldest_latest_stamp_of_the_step_topics():
    s = session(steps=("/clock", "/js"), topics=("/clock", "/js", "/other"))
    s.receive("/clock", cdr(0, 10), info(1), 1)
    assert s.acknowledge() is None  # /js not taken yet
    s.receive("/js", cdr(0, 10), info(1), 1)
    assert s.acknowledge() == 10
    assert s.acknowledge() is None  # nothing new
    s.receive("/js", cdr(0, 20), info(2), 1)
    assert s.acknowledge() is None  # /clock still at 10
    s.receive("/other", cdr(5, 0), info(1), 1)  # not a step topic
    assert s.acknowledge() is None
    s.receive("/clock", cdr(0, 20), info(2), 1)
    assert s.acknowledge() == 20


def test_lagging_while_a_step_topic_is_behind_another_and_not_before_every_named_topic():
    s = session(steps=("/clock", "/js"), topics=("/clock", "/js", "/named"),
                required=("/named",))  # fmt: skip
    s.receive("/clock", cdr(0, 10), info(1), 1)
    assert not s.lagging()  # a named topic not heard yet: nothing to acknowledge anyway
    s.receive("/named", cdr(0, 0), info(1), 1)
    s.acknowledge()  # complete now: counting starts again from here
    assert not s.lagging()  # nothing taken since
    s.receive("/clock", cdr(0, 20), info(2), 1)
    assert s.lagging()  # /js of that step has not come
    s.receive("/js", cdr(0, 10), info(1), 1)
    assert s.lagging()  # /js at 10, /clock at 20
    s.receive("/js", cdr(0, 20), info(2), 1)
    assert not s.lagging() and s.acknowledge() == 20
    assert not session(steps=()).lagging()


def test_a_step_message_without_a_stamp_acknowledges_nothing_and_is_still_written():
    s = session(steps=("/a",))
    s.receive("/a", cdr(0, 10), info(1), 1)
    assert s.acknowledge() == 10
    (w,) = s.receive("/a", b"\x00\x03\x00\x00junk", info(2), 1)  # no plain CDR stamp
    assert w.data == b"\x00\x03\x00\x00junk"
    assert s.acknowledge() is None  # still at 10: nothing new


@pytest.mark.parametrize("state", ["pause", "stopped"])
def test_steps_are_acknowledged_while_not_recording(state):
    s = session(steps=("/a",))
    getattr(s, state)()
    s.receive("/a", cdr(1, 0), info(1), 1)
    assert s.acknowledge() == 10**9


def test_no_step_is_acknowledged_before_a_message_of_every_named_topic_has_come():
    s = RecordingSession(True, ("/clock",), required=("/clock", "/cmd"))
    s.add("/clock", TopicRecord("rosgraph_msgs/msg/Clock", publishers=1))
    s.started()
    s.receive("/clock", cdr(0, 0), info(1), 0)
    assert s.acknowledge() is None  # /cmd not subscribed
    s.add("/cmd", TopicRecord("sensor_msgs/msg/JointState", publishers=1))
    s.receive("/clock", cdr(0, 0), info(2), 0)
    # Subscribed, and its publisher may be met (that count is not consulted): the
    # publisher need not have met us, so nothing says its next message reaches us.
    assert s.acknowledge() is None
    s.receive("/cmd", cdr(0, 0), info(1), 0)
    assert s.acknowledge() is None  # the /clock before that is forgotten: it may predate /cmd
    s.receive("/clock", cdr(0, 0), info(3), 0)
    assert s.acknowledge() == 0


def test_a_new_bag_counts_its_own_losses_and_no_gap_spans_the_stop_between_bags():
    s = session()
    for seq in (1, 2, 5):  # two lost in the first bag
        s.receive("/a", b"x", info(seq), 1)
    s.lost_event("/a", 1)
    s.write_failed("/a")
    s.stopped()
    for seq in (6, 7):  # between the bags: seen, not recorded, not lost
        assert s.receive("/a", b"x", info(seq), 1) == []
    s.new_bag()
    s.started()
    assert s.lost() == {"/a": 0} and s.status({})[2]["not recorded (paused or stopped)"] == 0
    s.receive("/a", b"x", info(8), 1)
    assert s.lost() == {"/a": 0}  # 8 follows 7: the stop made no gap
    s.receive("/a", b"x", info(10), 1)
    assert s.lost() == {"/a": 1}


def test_next_bag_dir_numbers_the_bags_after_a_stop_and_skips_taken_names():
    from pathlib import Path

    from snake_record.recorder_settings import next_bag_dir

    out = Path("/bags/run")
    nowhere = lambda _path: False  # noqa: E731 - a filesystem where nothing exists
    assert next_bag_dir(out, [], nowhere) == out
    # the second bag is _2 (the first is the plain name), the third _3
    assert next_bag_dir(out, [out], nowhere) == Path("/bags/run_2")
    assert next_bag_dir(out, [out, Path("/bags/run_2")], nowhere) == Path("/bags/run_3")
    # made by someone else meanwhile: skipped
    taken = {Path("/bags/run_2"), Path("/bags/run_3")}
    assert next_bag_dir(out, [out], taken.__contains__) == Path("/bags/run_4")
    # recorder.output set since the last bag: taken as it is
    assert next_bag_dir(Path("/bags/other"), [out], nowhere) == Path("/bags/other")
