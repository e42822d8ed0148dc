"""Ctrl-C (SIGINT) of every node while it works exits 0 and prints no error.

Each node is stopped in the middle of what it does in use: its timer or thread
running and its input topic flowing at the rate a robot sends it. Its whole output
must be free of a traceback and of rclpy's "The following exception was never
retrieved" (what the multi-threaded gait_planner printed at every Ctrl-C: its pool
ran a queued callback after the executor had been shut down). The harness checks
the same for every process of every test (harness.NodeProcess.assert_clean_exit);
here each node is stopped on purpose in those conditions.
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import pytest
from harness import wait_until
from sensor_msgs.msg import JointState

pytestmark = pytest.mark.integration

SOURCE = str(Path(__file__).resolve().parent / "tools" / "joint_states_source.py")
FAST = {"robot.revolute_speed": 20.0, "robot.linear_speed": 0.5, "gait.min_phase_s": 0.1}


def joint_states_at(graph, rate_hz: float):
    """A stand-in robot publishing /snake/joint_states, seen flowing before returning."""
    source = graph.start(sys.executable, SOURCE, f"{rate_hz:g}", ros=False)
    graph.collect("/snake/joint_states", JointState, 20, timeout=30.0)
    return source


def stop_cleanly(graph, proc) -> None:
    assert proc.stop(sig=signal.SIGINT) == 0, proc.output()
    text = proc.output()
    assert "Traceback" not in text, text
    assert "never retrieved" not in text, text
    graph.processes.remove(proc)


def test_gait_planner_idle_with_joint_states_flowing(graph):
    joint_states_at(graph, 500.0)
    planner = graph.start("gait_planner")
    planner.wait_for_output("streaming joint_commands", timeout=20.0)
    graph.collect("/snake/joint_commands", JointState, 20, timeout=10.0)
    stop_cleanly(graph, planner)


def test_gait_planner_during_a_goal(graph):
    from test_gait_planner_node import Goal

    joint_states_at(graph, 100.0)
    planner = graph.start("gait_planner", params={**FAST, "gait.closed_loop": False})
    planner.wait_for_output("streaming joint_commands", timeout=20.0)
    goal = Goal(graph, cycles=50)
    wait_until(lambda: goal.feedback, 20.0, "feedback from the goal")
    stop_cleanly(graph, planner)
    # The goal was reported before the node went: aborted, with the reason.
    wrapped = goal.result(timeout=10.0)
    assert wrapped.status == 6 and "gait_planner shut down" in wrapped.result.message
    goal.destroy()


def test_kinematic_sim_with_joint_commands_flowing(graph):
    sim = graph.start("kinematic_sim")
    sim.wait_for_output("kinematic_sim ready", timeout=20.0)
    graph.start("gait_planner", params={"gait.rate_hz": 500.0})
    graph.collect("/snake/joint_commands", JointState, 50, timeout=20.0)
    graph.collect("/snake/joint_states", JointState, 20, timeout=10.0)
    stop_cleanly(graph, sim)


def test_bus_driver_with_commands_flowing(graph, tmp_path):
    from test_driver_graph import N, Rig

    rig = Rig(graph, tmp_path)
    try:
        rig.activate()
        rig.commander.target = ([0.05] * (N - 1), [0.002] * (N - 1))
        graph.collect("/snake/joint_states", JointState, 20, timeout=15.0)
        stop_cleanly(graph, rig.driver)
    finally:
        rig.close()


def test_recorder_while_recording_a_500_hz_topic(graph, tmp_path):
    from test_record_nodes import start_recorder, wait_subscribed

    joint_states_at(graph, 500.0)
    recorder = start_recorder(graph, tmp_path / "bag", ["/snake/joint_states"])
    wait_subscribed(recorder, ["/snake/joint_states"])
    stop_cleanly(graph, recorder)
    assert (tmp_path / "bag" / "metadata.yaml").exists()  # the bag was finished


def test_player_while_playing(graph, tmp_path):
    from test_record_nodes import make_bag

    bag = tmp_path / "play"
    make_bag(bag, n=200, dt_ns=2_000_000)  # 500 Hz
    player = graph.start("player", params={"player.bag": str(bag), "player.loop": True})
    graph.collect("/p/a", JointState, 50, timeout=20.0)
    stop_cleanly(graph, player)
