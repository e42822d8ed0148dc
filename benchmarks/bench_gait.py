"""gait_planner: command stream rate and jitter at a subscriber in another process,
and the planner's CPU time per gait cycle (the node during a goal, and the core alone).

Processes and the probe node come from snake_common.graph (the tests' harness):
the planner runs as its own process, the probe in this one.
"""

from __future__ import annotations

import os
import time

import numpy as np
from benchlib import cpu_seconds as _cpu_seconds
from benchlib import row as _row

WINDOW_S = 5.0
# A fast robot (a cycle takes about a second) so a goal of several cycles fits the budget.
FAST = {"robot.revolute_speed": 20.0, "robot.linear_speed": 0.5, "gait.min_phase_s": 0.1}


def _graph():
    from snake_common.graph import Graph

    return Graph(node_name="bench_gait_probe")


def _close(graph) -> None:
    problems = graph.stop_all()
    graph.shutdown()
    if problems:
        raise RuntimeError("\n".join(problems))


def stream(rate_hz: float) -> list[dict]:
    from sensor_msgs.msg import JointState
    from snake_common.graph import wait_until

    graph = _graph()
    arrivals: list[float] = []
    try:
        proc = graph.start("gait_planner", params={"gait.rate_hz": rate_hz})
        graph.subscription(
            JointState,
            "/snake/joint_commands",
            lambda _m: arrivals.append(time.monotonic()),
            100,
            raw=True,
        )
        wait_until(lambda: len(arrivals) > 50, 30.0, "joint_commands from gait_planner")
        arrivals.clear()
        cpu0 = _cpu_seconds(proc.pid)
        time.sleep(WINDOW_S)  # the measurement window, not a synchronisation
        cpu = _cpu_seconds(proc.pid) - cpu0
        t = np.array(arrivals)
    finally:
        _close(graph)
    gaps = np.diff(t)
    period = 1.0 / rate_hz
    rate = (len(t) - 1) / (t[-1] - t[0])
    label, name, ref = (
        f"{rate_hz:g} Hz",
        "gait_planner stream",
        f"target period {period * 1e3:g} ms",
    )
    p50, p99 = np.percentile(gaps, 50), np.percentile(gaps, 99)
    return [
        _row(name, f"received rate, {label}", rate, "Hz", f"target {rate_hz:g} Hz", rate / rate_hz),
        _row(name, f"inter-arrival p50, {label}", p50 * 1e3, "ms", ref, p50 / period),
        _row(name, f"inter-arrival p99, {label}", p99 * 1e3, "ms", ref, p99 / period),
        _row(name, f"node CPU streaming idle, {label}", cpu / WINDOW_S * 100, "% of a core",
             "one core", cpu / WINDOW_S),
    ]  # fmt: skip


def goal_cpu(rate_hz: float = 500.0, cycles: int = 5) -> list[dict]:
    from snake_common.graph import wait_until
    from snake_gait.params import resolve_gait
    from snake_gait.plan import build_plan

    from snake_msgs.action import Locomote

    params = dict(FAST, **{"gait.rate_hz": rate_hz, "gait.closed_loop": False})
    plan = build_plan(resolve_gait(params))
    graph = _graph()
    try:
        proc = graph.start("gait_planner", params=params)
        client = graph.action_client(Locomote, "/snake/locomote")
        if not client.wait_for_server(timeout_sec=30.0):
            raise RuntimeError("no locomote action server")
        # rclpy#1123 (see tests/test_gait_planner_node.py)
        with graph.paused():
            sent = client.send_goal_async(Locomote.Goal(cycles=cycles))
        wait_until(sent.done, 10.0, "the goal to be accepted")
        wall0, cpu0 = time.monotonic(), _cpu_seconds(proc.pid)
        with graph.paused():
            result = sent.result().get_result_async()
        wait_until(result.done, 60.0, "the locomote result")
        wall, cpu = time.monotonic() - wall0, _cpu_seconds(proc.pid) - cpu0
        if not result.result().result.success:
            raise RuntimeError(f"locomote failed: {result.result().result.message}")
        graph.destroy(client)
    finally:
        _close(graph)
    per_cycle, cycle_s = cpu / cycles, wall / cycles
    reference = f"cycle duration {cycle_s:.2f} s (planned {plan.cycle_duration:.2f} s)"
    return [
        _row("gait_planner goal", f"node CPU per cycle, {rate_hz:g} Hz stream",
             per_cycle * 1e3, "ms", reference, per_cycle / cycle_s),
    ]  # fmt: skip


def core_cpu(rate_hz: float = 500.0, repeats: int = 20) -> list[dict]:
    from snake_gait.params import resolve_gait
    from snake_gait.plan import build_plan

    values = resolve_gait({})
    start = time.process_time()
    for _ in range(repeats):
        plan = build_plan(values)
    build = (time.process_time() - start) / repeats
    start = time.process_time()
    for _ in range(repeats):
        plan.sample_cycle(rate_hz)
    sample = (time.process_time() - start) / repeats
    ref, cycle = f"paper robot's cycle {plan.cycle_duration:.2f} s", plan.cycle_duration
    return [
        _row("gait core", "build_plan (concertina, triangular)", build * 1e3, "ms", ref,
             build / cycle),
        _row("gait core", f"sample one cycle at {rate_hz:g} Hz (vectorised)", sample * 1e3,
             "ms", ref, sample / cycle),
    ]  # fmt: skip


def run() -> list[dict]:
    from snake_common.domains import claim_domain_id

    os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return stream(100.0) + stream(500.0) + goal_cpu() + core_cpu()
