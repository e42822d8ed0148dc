"""gait_planner: command stream rate and jitter at a subscriber in another process,
and the planner's CPU time per gait cycle (the node during a goal, and the core alone).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

WINDOW_S = 5.0
# A fast robot (a cycle takes about a second) so a goal of several cycles fits the budget.
FAST = {"robot.revolute_speed": 20.0, "robot.linear_speed": 0.5, "gait.min_phase_s": 0.1}


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _start_planner(env: dict, params: dict) -> subprocess.Popen:
    argv = [shutil.which("gait_planner"), "--ros-args"]
    for name, value in params.items():
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        argv += ["-p", f"{name}:={text}"]
    return subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


class Probe:
    """An rclpy node in this process on a fresh context."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("bench_gait_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def stream(env: dict, rate_hz: float) -> list[dict]:
    from sensor_msgs.msg import JointState

    proc = _start_planner(env, {"gait.rate_hz": rate_hz})
    probe = Probe()
    arrivals: list[float] = []
    try:
        probe.node.create_subscription(
            JointState,
            "/snake/joint_commands",
            lambda _m: arrivals.append(time.monotonic()),
            100,
            raw=True,
        )
        if not probe.spin_until(lambda: len(arrivals) > 50, 30.0):
            raise RuntimeError("no joint_commands from gait_planner")
        arrivals.clear()
        cpu0 = _cpu_seconds(proc.pid)
        probe.spin_until(lambda: False, WINDOW_S)
        cpu = _cpu_seconds(proc.pid) - cpu0
    finally:
        probe.close()
        _stop(proc)
    t = np.array(arrivals)
    gaps = np.diff(t)
    period = 1.0 / rate_hz
    rate = (len(t) - 1) / (t[-1] - t[0])
    label = f"{rate_hz:g} Hz"
    name = "gait_planner stream"
    ref = f"target period {period * 1e3:g} ms"
    return [
        {
            "benchmark": name,
            "metric": f"received rate, {label}",
            "value": rate,
            "unit": "Hz",
            "reference": f"target {rate_hz:g} Hz",
            "ratio": rate / rate_hz,
        },
        {
            "benchmark": name,
            "metric": f"inter-arrival p50, {label}",
            "value": float(np.percentile(gaps, 50)) * 1e3,
            "unit": "ms",
            "reference": ref,
            "ratio": float(np.percentile(gaps, 50)) / period,
        },
        {
            "benchmark": name,
            "metric": f"inter-arrival p99, {label}",
            "value": float(np.percentile(gaps, 99)) * 1e3,
            "unit": "ms",
            "reference": ref,
            "ratio": float(np.percentile(gaps, 99)) / period,
        },
        {
            "benchmark": name,
            "metric": f"node CPU while idle-streaming, {label}",
            "value": cpu / WINDOW_S * 100,
            "unit": "% of a core",
            "reference": "one core",
            "ratio": cpu / WINDOW_S,
        },
    ]


def goal_cpu(env: dict, rate_hz: float = 500.0, cycles: int = 5) -> list[dict]:
    from rclpy.action import ActionClient
    from snake_gait.params import resolve_gait
    from snake_gait.plan import build_plan

    from snake_msgs.action import Locomote

    params = dict(FAST, **{"gait.rate_hz": rate_hz, "gait.closed_loop": False})
    plan = build_plan(resolve_gait(params))
    proc = _start_planner(env, params)
    probe = Probe()
    try:
        client = ActionClient(probe.node, Locomote, "/snake/locomote")
        if not probe.spin_until(client.server_is_ready, 30.0):
            raise RuntimeError("no locomote action server")
        sent = client.send_goal_async(Locomote.Goal(cycles=cycles))
        probe.spin_until(sent.done, 10.0)
        handle = sent.result()
        wall0, cpu0 = time.monotonic(), _cpu_seconds(proc.pid)
        result = handle.get_result_async()
        probe.spin_until(result.done, 60.0)
        wall, cpu = time.monotonic() - wall0, _cpu_seconds(proc.pid) - cpu0
        if not result.done() or not result.result().result.success:
            raise RuntimeError("the locomote goal did not succeed")
        client.destroy()
    finally:
        probe.close()
        _stop(proc)
    per_cycle = cpu / cycles
    cycle_s = wall / cycles
    return [
        {
            "benchmark": "gait_planner goal",
            "metric": f"node CPU per cycle, {rate_hz:g} Hz stream",
            "value": per_cycle * 1e3,
            "unit": "ms",
            "reference": f"cycle duration {cycle_s:.2f} s (planned {plan.cycle_duration:.2f} s)",
            "ratio": per_cycle / cycle_s,
        },
    ]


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
    ref = f"paper robot's cycle {plan.cycle_duration:.2f} s"
    return [
        {
            "benchmark": "gait core",
            "metric": "build_plan (concertina, triangular)",
            "value": build * 1e3,
            "unit": "ms",
            "reference": ref,
            "ratio": build / plan.cycle_duration,
        },
        {
            "benchmark": "gait core",
            "metric": f"sample one cycle at {rate_hz:g} Hz (vectorised)",
            "value": sample * 1e3,
            "unit": "ms",
            "reference": ref,
            "ratio": sample / plan.cycle_duration,
        },
    ]


def run() -> list[dict]:
    from harness import claim_domain_id

    env = dict(
        os.environ, ROS_DOMAIN_ID=str(claim_domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    os.environ.update(env)
    rows = stream(env, 100.0) + stream(env, 500.0)
    rows += goal_cpu(env)
    rows += core_cpu()
    return rows
