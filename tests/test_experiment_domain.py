"""snake-experiment refuses a ROS domain that already runs a graph of the stack."""

from __future__ import annotations

import subprocess


def test_a_domain_with_another_sim_is_refused_and_that_graph_left_alone(graph, tmp_path):
    # A hand-started sim in the stack's namespace, on the domain this test gives the
    # experiment (ROS_DOMAIN_ID): what a second snake-experiment would meet too.
    other = graph.start("kinematic_sim", namespace="/snake")
    graph.wait_for_topic("/snake/joint_states")
    out = tmp_path / "out"
    res = subprocess.run(
        ["snake-experiment", "stability", "--out", str(out), "--workers", "1",
         "--curves", "cycloid", "--slopes", "0", "--pipes", "rectangular", "--voltages", "8"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 1, res.stderr[-3000:]
    assert "has another graph's /snake/kinematic_sim" in res.stderr
    assert "unset ROS_DOMAIN_ID" in res.stderr
    assert not list(out.glob("*/metadata.yaml"))  # no run was recorded
    assert graph.node.count_publishers("/snake/joint_commands") == 0  # no gait started
    other.check_running()  # the other graph was left alone
