"""gait_planner drives kinematic_sim over DDS in fast mode: a locomote goal moves the
simulated robot by eq. (1) per cycle (ideal anchoring), stamped on the sim's /clock."""

import itertools
import math
import threading

import pytest
from harness import wait_until
from rclpy.action import ActionClient
from rosgraph_msgs.msg import Clock

from snake_msgs.action import Locomote
from snake_msgs.msg import BodyState, GaitState

pytestmark = pytest.mark.integration

NS = "/snake"
IDEAL = {"robot.servo_torque": 20.0, "friction.mu_coulomb": 1.0}


def eq1(d=0.12, w=0.08, length=0.13, protrusion=0.05):
    return 2 * length * (1 - math.cos(math.asin((d - w) / length))) + 2 * protrusion


def test_locomote_goal_moves_the_simulated_robot_by_eq1(graph):
    params = {"use_sim_time": True, **IDEAL}
    bodies: list = []
    lock = threading.Lock()

    def on_body(msg):
        with lock:
            bodies.append(msg)

    graph.node.create_subscription(BodyState, f"{NS}/body_state", on_body, 100)
    clock = graph.subscribe("/clock", Clock)
    gait = graph.subscribe(f"{NS}/gait_state", GaitState, qos=100)
    graph.start("kinematic_sim", params=params).wait_for_output("ready", timeout=30)
    # Closed loop (gait_planner's default): each phase starts when joint_states show
    # the previous one done, so the sim's measured joints pace the gait.
    graph.start("gait_planner", params=params)
    wait_until(lambda: len(clock) > 20, 30, "the sim clock to run")
    client = ActionClient(graph.node, Locomote, f"{NS}/locomote")
    assert client.wait_for_server(timeout_sec=20)
    goal = client.send_goal_async(Locomote.Goal(pattern="concertina", cycles=2))
    wait_until(goal.done, 20, "the goal to be accepted")
    handle = goal.result()
    assert handle.accepted
    result = handle.get_result_async()
    wait_until(result.done, 240, "the locomote goal to finish")
    outcome = result.result().result
    assert outcome.success, outcome.message
    assert outcome.cycles_completed == 2
    # Head position at each cycle start (gait_state's cycle counter) and at the end.
    starts = {}
    for g in list(gait):
        if g.cycle >= 1 and g.cycle not in starts:
            starts[g.cycle] = g.header.stamp
    with lock:
        by_stamp = {(b.header.stamp.sec, b.header.stamp.nanosec): b.head_x for b in bodies}
        end = bodies[-1].head_x
    marks = [by_stamp[(s.sec, s.nanosec)] for _, s in sorted(starts.items())] + [end]
    assert len(marks) == 3
    for a, b in itertools.pairwise(marks):
        assert b - a == pytest.approx(eq1(), rel=0.02)
    # Every body_state carries the sim's time, not the wall clock.
    assert bodies[-1].header.stamp.sec < 1000
