"""gait_planner driving bus_driver and the emulated bus: the command stream in use.

The graph of the robot PC: bus_emulator on a pseudo-terminal, bus_driver
publishing joint_states at driver.cycle_rate_hz, gait_planner running a
locomote goal from them. While the goal runs the driver's command watchdog
(driver.command_timeout_s, its default) must never trip: a planner whose stream
stalls with joint_states flowing (issue 15: gaps of 0.4 s) makes the robot stutter
between commands and held positions. The bound is the watchdog's, a functional
property, not a speed figure (those are bench_gait's).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from harness import wait_until
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from snake_driver.driver_params import DRIVER
from test_driver_graph import Rig
from test_gait_planner_node import Goal

pytestmark = pytest.mark.integration

COMMAND_TIMEOUT_S = next(s.default for s in DRIVER if s.name == "driver.command_timeout_s")


def bus_values(msg) -> dict | None:
    for status in msg.status:
        if status.name == "bus_driver: bus":
            return {kv.key: kv.value for kv in status.values}
    return None


def test_a_goal_never_trips_the_driver_command_watchdog(graph, tmp_path):
    rig = Rig(graph, tmp_path, driver_params={"driver.command_timeout_s": COMMAND_TIMEOUT_S})
    try:
        rig.activate()
        graph.collect("/snake/joint_states", JointState, 20, timeout=15.0)
        planner = graph.start("gait_planner", params={"gait.phase_timeout_s": 60.0})
        planner.wait_for_output("streaming joint_commands", timeout=20.0)
        arrivals: list[float] = []
        graph._subscriptions.append(
            graph.subscription(
                JointState,
                "/snake/joint_commands",
                lambda _m: arrivals.append(time.monotonic()),
                QoSProfile(depth=1000),
                raw=True,
            )
        )
        # The driver is commanded (not holding) by the planner's idle stream first.
        rig.bus_diagnostics(lambda v: v["holding"] == "False", timeout=20.0)
        diagnostics = graph.subscribe("/diagnostics", DiagnosticArray, QoSProfile(depth=100))
        start = len(arrivals)
        goal = Goal(graph, cycles=1)  # closed loop on the driver's joint_states
        result = goal.result(timeout=120.0).result
        end = len(arrivals)
        assert result.success and result.cycles_completed == 1, result.message
        goal.destroy()
        seen = len(diagnostics)
        wait_until(lambda: len(diagnostics) > seen, 5.0, "the driver's diagnostics after the goal")

        gaps = np.diff(arrivals[start:end])
        assert gaps.size > 100 and gaps.max() < COMMAND_TIMEOUT_S, (
            f"longest gap between joint_commands {gaps.max():.3f} s"
        )
        trips = [int(v["command_timeouts"]) for v in map(bus_values, diagnostics) if v]
        assert trips and trips[-1] == 0, f"command watchdog trips: {trips}"
        assert all(v["holding"] == "False" for v in map(bus_values, diagnostics) if v)
    finally:
        rig.close()
