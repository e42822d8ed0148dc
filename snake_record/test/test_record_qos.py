"""QoS profiles as rosbag2 stores them and its adaptation rules; topic selection."""

from __future__ import annotations

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.rosbag2.metadata import parse_qos
from snake_record.errors import BagConfigError, BagReadError
from snake_record.qos import (
    DURABILITY,
    HISTORY,
    INFINITE_NS,
    LIVELINESS,
    RELIABILITY,
    Qos,
    adapt_offer_to_recorded_offers,
    adapt_request_to_offers,
    dump_profiles,
    load_profiles,
)
from snake_record.selection import TopicSelection, is_hidden

NS = st.one_of(st.just(0), st.just(INFINITE_NS), st.integers(0, 10**12))
PROFILES = st.builds(
    Qos,
    history=st.sampled_from(HISTORY),
    depth=st.integers(0, 10000),
    reliability=st.sampled_from(RELIABILITY),
    durability=st.sampled_from(DURABILITY),
    deadline_ns=NS,
    lifespan_ns=NS,
    liveliness=st.sampled_from(LIVELINESS),
    liveliness_lease_duration_ns=NS,
    avoid_ros_namespace_conventions=st.booleans(),
)


def test_no_selection_means_the_stack_topic_table():
    from snake_record.selection import STACK_TOPICS, named_topics

    nothing = {"recorder.topics": [], "recorder.regex": "", "recorder.all": False}
    assert named_topics(nothing) == list(STACK_TOPICS)
    assert "joint_commands" in STACK_TOPICS and "/clock" in STACK_TOPICS
    # any selection of the user's replaces the default, it is never added to it
    assert named_topics({**nothing, "recorder.regex": "/snake/.*"}) == []
    assert named_topics({**nothing, "recorder.all": True}) == []
    assert named_topics({**nothing, "recorder.topics": ["/a"]}) == ["/a"]


@settings(deadline=None)  # the machine is shared: no per-example deadline
@given(st.lists(PROFILES, max_size=4))
def test_profiles_survive_the_channel_metadata_string(profiles):
    assert load_profiles(dump_profiles(profiles)) == profiles


def test_the_yaml_has_rosbag2_v9_field_names_and_infinite_durations():
    (entry,) = yaml.safe_load(dump_profiles([Qos(deadline_ns=INFINITE_NS)]))
    assert list(entry) == [
        "history", "depth", "reliability", "durability", "deadline", "lifespan",
        "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
    ]  # fmt: skip
    # RMW_DURATION_INFINITE is {sec: 9223372036, nsec: 854775807}.
    assert entry["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert entry["history"] == "keep_last" and entry["reliability"] == "reliable"


def test_rosbags_reads_the_profiles_we_write():
    text = dump_profiles([Qos(reliability="best_effort", durability="transient_local", depth=3)])
    (parsed,) = parse_qos(text)
    assert parsed.reliability.name == "BEST_EFFORT"
    assert parsed.durability.name == "TRANSIENT_LOCAL"
    assert parsed.depth == 3


def test_version_8_integer_policies_and_foxy_infinity_are_understood():
    old = [
        {
            "history": 1, "depth": 5, "reliability": 2, "durability": 1,
            "deadline": {"sec": 2147483647, "nsec": 4294967295},
            "lifespan": {"sec": 0, "nsec": 0}, "liveliness": 1,
            "liveliness_lease_duration": {"sec": 0, "nsec": 0},
            "avoid_ros_namespace_conventions": False,
        }
    ]  # fmt: skip
    (qos,) = load_profiles(yaml.safe_dump(old))
    assert (qos.history, qos.reliability, qos.durability) == (
        "keep_last",
        "best_effort",
        "transient_local",
    )
    assert qos.deadline_ns == INFINITE_NS


@pytest.mark.parametrize("text", ["- {history: keep_last}", "not: [a list", "- 3"])
def test_bad_profiles_raise_bag_read_error(text):
    with pytest.raises(BagReadError):
        load_profiles(text)


def test_bad_policy_names_are_refused():
    with pytest.raises(ValueError, match="sometimes"):
        Qos(reliability="sometimes")


REL, BE = "reliable", "best_effort"
TL, VOL = "transient_local", "volatile"


@pytest.mark.parametrize(
    ("offers", "expected"),
    [
        ([], (REL, VOL)),  # rosbag2's default request
        ([(REL, VOL)], (REL, VOL)),
        ([(BE, VOL)], (BE, VOL)),
        ([(REL, TL)], (REL, TL)),
        ([(REL, TL), (REL, TL)], (REL, TL)),
        ([(REL, TL), (REL, VOL)], (REL, VOL)),  # latched only when all are
        ([(REL, VOL), (BE, VOL)], (BE, VOL)),  # reliable only when all are
        ([(BE, TL), (REL, TL)], (BE, TL)),
    ],
)
def test_request_is_adapted_to_all_publishers(offers, expected):
    request = adapt_request_to_offers([Qos(reliability=r, durability=d) for r, d in offers])
    assert (request.reliability, request.durability) == expected
    assert request.deadline_ns == 0 and request.liveliness == "system_default"


def test_player_offers_the_recorded_profile_when_all_agree():
    a = Qos(reliability=BE, durability=TL, depth=1, history="keep_last")
    b = Qos(reliability=BE, durability=TL, depth=7, history="keep_all", lifespan_ns=5)
    offer = adapt_offer_to_recorded_offers([a, b])
    assert (offer.reliability, offer.durability, offer.history, offer.depth) == (
        BE,
        TL,
        "keep_last",
        10,
    )
    assert adapt_offer_to_recorded_offers([a, Qos()]) == Qos()  # mixed: the default
    assert adapt_offer_to_recorded_offers([]) == Qos()


def test_selection_by_list_regex_all_and_excludes():
    by_list = TopicSelection(topics=("/snake/joint_states",))
    assert by_list.wants("/snake/joint_states") and not by_list.wants("/snake/gait_state")
    by_regex = TopicSelection(regex="/snake/.*_state", exclude=("/snake/body_state",))
    assert by_regex.wants("/snake/gait_state")
    assert not by_regex.wants("/snake/body_state")
    assert not by_regex.wants("/x/snake/gait_state")  # the regex must match the whole name
    everything = TopicSelection(all=True, exclude_regex="/rosout|/parameter_events")
    assert everything.wants("/diagnostics") and not everything.wants("/rosout")


def test_hidden_topics_only_when_named_or_asked_for():
    feedback = "/snake/locomote/_action/feedback"
    assert is_hidden(feedback) and not is_hidden("/snake/joint_states")
    assert not TopicSelection(all=True).wants(feedback)
    assert TopicSelection(all=True, include_hidden=True).wants(feedback)
    assert TopicSelection(topics=(feedback,)).wants(feedback)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({}, "nothing to record"),
        ({"topics": ("joint_states",)}, "absolute"),
        ({"regex": "(unclosed"}, "regular expression"),
        ({"all": True, "exclude_regex": "*"}, "regular expression"),
    ],
)
def test_bad_selections_are_refused(kwargs, match):
    with pytest.raises(BagConfigError, match=match):
        TopicSelection(**kwargs)


@settings(deadline=None)  # the machine is shared: no per-example deadline
@given(st.lists(st.integers(1, 10_000), min_size=1, max_size=200, unique=True))
def test_sequence_gaps_count_the_numbers_never_seen(numbers):
    from snake_record.loss import SequenceGaps

    received = sorted(numbers)
    gaps = SequenceGaps()
    for n in received:
        gaps.observe(n)
    assert gaps.lost == (received[-1] - received[0] + 1) - len(received)


def test_sequence_gaps_restart_with_a_new_publisher():
    from snake_record.loss import SequenceGaps

    gaps = SequenceGaps()
    for n in (1, 2, 5):
        gaps.observe(n)
    assert gaps.lost == 2
    assert gaps.observe(1) == 0  # numbers went back: another writer, counting starts again
    assert gaps.observe(3) == 1 and gaps.lost == 3
    gaps.restart()
    assert gaps.observe(10) == 0 and gaps.lost == 3


@pytest.mark.parametrize(
    ("request_policies", "offer_policies", "matches"),
    [
        (("reliable", "volatile"), ("reliable", "volatile"), True),
        (("best_effort", "volatile"), ("reliable", "transient_local"), True),  # offer stricter
        (("reliable", "volatile"), ("best_effort", "volatile"), False),
        (("best_effort", "transient_local"), ("best_effort", "volatile"), False),
    ],
)
def test_an_offer_reaches_a_request_unless_it_is_less_strict(
    request_policies, offer_policies, matches
):
    from snake_record.qos import compatible

    request = Qos(reliability=request_policies[0], durability=request_policies[1])
    offer = Qos(reliability=offer_policies[0], durability=offer_policies[1])
    assert compatible(request, offer) is matches


def test_policies_given_as_names_are_held_as_members_and_written_as_plain_strings():
    from snake_record.qos import Reliability

    qos = Qos(reliability="best_effort")
    assert qos.reliability is Reliability.BEST_EFFORT and qos == Qos(
        reliability=Reliability.BEST_EFFORT
    )
    assert type(qos.to_dict()["reliability"]) is str  # yaml.safe_dump refuses str subclasses
