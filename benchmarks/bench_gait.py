"""gait_planner: command stream rate and jitter at a subscriber in another process,
in the conditions it runs in (alone, beside kinematic_sim in real time, with joint_states
at 100 and 500 Hz, the whole graph on one CPU), the CPU of every node of the graph, and
the planner's CPU time per gait cycle (the node during a goal, and the core alone).

Processes and the probe node come from snake_common.graph (the tests' harness):
the planner runs as its own process, the probe in this one.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from pathlib import Path

import numpy as np
from benchlib import cpu_seconds as _cpu_seconds
from benchlib import probe_graph
from benchlib import row as _row

WINDOW_S = 5.0
# A fast robot (a cycle takes about a second) so a goal of several cycles fits the budget.
FAST = {"robot.revolute_speed": 20.0, "robot.linear_speed": 0.5, "gait.min_phase_s": 0.1}


# The conditions the stream runs in (issue 15): what else publishes joint_states, and
# how many CPUs the graph has. Each row's ratio is against the target rate or period
# (or one core); the node alone is measured in the same run beside them.
SOURCE = str(Path(__file__).resolve().parent.parent / "tests" / "tools" / "joint_states_source.py")
CASES = {
    "alone": {},
    "kinematic_sim in real time": {"sim": True},
    "joint_states at 100 Hz": {"source_hz": 100.0},
    "joint_states at 500 Hz": {"source_hz": 500.0},
    "one CPU, kinematic_sim in real time": {"sim": True, "cpu": 0},
}


def _pin(cpus: set[int]) -> None:
    """Pin every thread of this process (the probe's DDS and spin threads too)."""
    for tid in os.listdir("/proc/self/task"):
        with contextlib.suppress(OSError):  # a thread that ended meanwhile
            os.sched_setaffinity(int(tid), cpus)


def stream(rate_hz: float, case: str = "alone") -> list[dict]:
    from sensor_msgs.msg import JointState
    from snake_common.graph import wait_until

    setup = CASES[case]
    cpu = setup.get("cpu")
    prefix = () if cpu is None else ("taskset", "-c", str(cpu))
    graph = probe_graph("bench_gait_probe")
    arrivals: list[float] = []
    states: list[float] = []
    allowed = os.sched_getaffinity(0)
    if cpu is not None:
        _pin({cpu})
    try:
        procs = {}

        def start(executable, *args, **kw):
            if prefix:
                return graph.start(prefix[0], *prefix[1:], executable, *args, **kw)
            return graph.start(executable, *args, **kw)

        if setup.get("sim"):
            procs["kinematic_sim"] = start("kinematic_sim")
        if "source_hz" in setup:
            procs["joint_states source"] = start(
                sys.executable, SOURCE, f"{setup['source_hz']:g}", ros=False
            )
        procs["gait_planner"] = start("gait_planner", params={"gait.rate_hz": rate_hz})
        graph.subscription(
            JointState,
            "/snake/joint_commands",
            lambda _m: arrivals.append(time.monotonic()),
            100,
            raw=True,
        )
        if len(procs) > 1:
            graph.subscription(
                JointState, "/snake/joint_states", lambda _m: states.append(0.0), 100, raw=True
            )
        wait_until(lambda: len(arrivals) > 50, 60.0, "joint_commands from gait_planner")
        if len(procs) > 1:
            wait_until(lambda: len(states) > 50, 60.0, "joint_states flowing")
        arrivals.clear()
        cpu0 = {name: _cpu_seconds(proc.pid) for name, proc in procs.items()}
        wall0 = time.monotonic()
        time.sleep(WINDOW_S)  # the measurement window, not a synchronisation
        wall = time.monotonic() - wall0
        used = {name: (_cpu_seconds(proc.pid) - cpu0[name]) / wall for name, proc in procs.items()}
        t = np.array(arrivals)
    finally:
        if cpu is not None:
            _pin(allowed)
        graph.finish()
    gaps = np.diff(t)
    period = 1.0 / rate_hz
    rate = (len(t) - 1) / (t[-1] - t[0])
    p50, p99 = np.percentile(gaps, 50), np.percentile(gaps, 99)
    name, ref = f"gait_planner stream, {case}", f"target period {period * 1e3:g} ms"
    rows = [
        _row(name, f"received rate, {rate_hz:g} Hz", rate, "Hz", f"target {rate_hz:g} Hz",
             rate / rate_hz),
        _row(name, f"inter-arrival p50, {rate_hz:g} Hz", p50 * 1e3, "ms", ref, p50 / period),
        _row(name, f"inter-arrival p99, {rate_hz:g} Hz", p99 * 1e3, "ms", ref, p99 / period),
        _row(name, f"longest gap, {rate_hz:g} Hz", gaps.max() * 1e3, "ms", ref,
             gaps.max() / period),
    ]  # fmt: skip
    rows += [
        _row(name, f"CPU of {node}", fraction * 100, "% of a core", "one core", fraction)
        for node, fraction in used.items()
    ]
    return rows


def goal_cpu(rate_hz: float = 500.0, cycles: int = 5) -> list[dict]:
    from snake_common.graph import wait_until
    from snake_gait.params import resolve_gait
    from snake_gait.plan import build_plan

    from snake_msgs.action import Locomote

    params = dict(FAST, **{"gait.rate_hz": rate_hz, "gait.closed_loop": False})
    plan = build_plan(resolve_gait(params))
    graph = probe_graph("bench_gait_probe")
    try:
        proc = graph.start("gait_planner", params=params)
        client = graph.action_client(Locomote, "/snake/locomote")
        if not client.wait_for_server(timeout_sec=30.0):
            raise RuntimeError("no locomote action server")
        sent = graph.send_goal(client, Locomote.Goal(cycles=cycles))
        try:
            # As long as snake-experiment gives it: 10 s once ran out on a loaded machine.
            wait_until(sent.done, 30.0, "the goal to be accepted")
        except Exception as exc:
            # Was the goal lost, or its answer ("Failed to send goal response")? The log says.
            raise RuntimeError(f"{exc}; gait_planner's log ends: {proc.tail(20)}") from exc
        wall0, cpu0 = time.monotonic(), _cpu_seconds(proc.pid)
        result = graph.get_result(sent.result())
        wait_until(result.done, 60.0, "the locomote result")
        wall, cpu = time.monotonic() - wall0, _cpu_seconds(proc.pid) - cpu0
        if not result.result().result.success:
            raise RuntimeError(f"locomote failed: {result.result().result.message}")
        graph.destroy(client)
    finally:
        graph.finish()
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
    rows = [row for case in CASES for row in stream(100.0, case)]
    return rows + stream(500.0) + goal_cpu() + core_cpu()
