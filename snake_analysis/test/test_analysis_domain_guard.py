"""domain_guard: which discovered nodes are another graph of the stack."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from snake_analysis.domain_guard import STACK_NODES, DomainInUse, foreign_nodes, refusal
from snake_common.processes import ProcessError

NS = "/snake"
OURS = ("recorder", "kinematic_sim", "gait_planner")


def test_our_own_graph_and_observers_are_no_conflict():
    discovered = [(n, NS) for n in OURS] + [
        ("snake_experiment", NS),  # the runner's own client
        ("test_probe_12", "/"),  # a test's probe, the ros2 CLI, Foxglove: elsewhere
        ("_ros2cli_daemon_0", "/"),
        ("kinematic_sim", "/other_robot"),  # the stack in another namespace
        ("snake_view", NS),  # an observer of the stack, not one of its graph nodes
    ]
    assert foreign_nodes(discovered, NS, OURS) == []


def test_a_second_of_our_nodes_or_any_stack_node_before_the_start_is_foreign():
    assert foreign_nodes([("kinematic_sim", NS)], NS, ()) == ["/snake/kinematic_sim"]
    twice = [(n, NS) for n in OURS] + [("gait_planner", NS)]
    assert foreign_nodes(twice, NS, OURS) == ["/snake/gait_planner"]
    robot = [(n, NS) for n in OURS] + [("bus_driver", NS)]
    assert foreign_nodes(robot, NS, OURS) == ["/snake/bus_driver"]


@given(st.lists(st.sampled_from(STACK_NODES), max_size=12),
       st.sets(st.sampled_from(STACK_NODES)))  # fmt: skip
def test_foreign_is_what_exceeds_one_of_each_of_ours(names, ours):
    found = foreign_nodes([(n, NS) for n in names], NS, ours)
    for n in STACK_NODES:
        expected = names.count(n) > (1 if n in ours else 0)
        assert (f"{NS}/{n}" in found) == expected


def test_the_refusal_names_the_domain_the_nodes_and_the_way_out():
    err = refusal(42, ["/snake/kinematic_sim"], "before this graph started")
    assert isinstance(err, DomainInUse) and isinstance(err, ProcessError)
    text = str(err)
    assert "ROS domain 42" in text and "/snake/kinematic_sim" in text
    assert "unset ROS_DOMAIN_ID" in text
