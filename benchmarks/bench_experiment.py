"""snake-experiment stability: the sweep's wall time on reused graphs, against fresh ones.

Measured as used: the snake-experiment command, its default workers (one per
core), recording and analysis included. The default sweep has 60 conditions;
run in full it takes longer than a bench can, so subsets run instead (the first
pipe, one curve, both voltages: every condition takes the same anchor_test
drive): SMALL and LARGE conditions on reused graphs (the default), and LARGE
with --fresh-graphs (new processes per condition, the reference). A sweep's
wall time is a fixed part (the workers' start, the domain check, their stop,
the analysis) plus a part per condition and worker; the two reused sizes give
both (a straight line through them), and the default sweep's wall time is
projected from that line, and its CPU seconds likewise. A projection from one
size alone, which counted the fixed part once per four conditions, gave
617-741 s for a sweep measured at 382 s (2026-12-24); the line gave 339 s the
same afternoon (it errs low by what the analysis of 60 conditions adds to the
fixed part: ten displacement figures instead of one or two). SNAKE_BENCH_SWEEP=full
runs the 60 conditions instead of projecting. Wall time depends on what else
runs on the machine; the CPU seconds of every process of the sweep (the
children's rusage) do much less, so they are reported too, and spread over
the workers' cores they give the sweep's wall time on an otherwise idle
machine.

The physics core's share: the first reused bag's recorded joint_commands
replayed into snake_sim's core (SnakeSim.step, no ROS) over the same sim time,
its CPU seconds against the sweep's CPU seconds per condition.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from benchlib import row

DEFAULT_CONDITIONS = 60  # 3 curves x 5 slopes x 2 pipes x 2 voltages (docs/experiments.md)
LIMIT_S = 180.0  # issue 12: the default sweep in at most 3 minutes
SUBSET = ["--pipes", "rectangular", "--voltages", "4,8", "--curves", "cycloid", "--slopes"]
SMALL = ("0", 2)  # (slopes, conditions): one per worker on two cores
LARGE = ("0,10,20", 6)  # three per worker


def children_cpu() -> float:
    """CPU s of the finished children so far (snake-experiment and the nodes it waited for)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def sweep(out: Path, *extra: str) -> tuple[float, float]:
    """(wall s, CPU s of every process of the sweep)."""
    cpu = children_cpu()
    started = time.monotonic()
    res = subprocess.run(
        ["snake-experiment", "stability", "--out", str(out), *extra],
        capture_output=True,
        text=True,
        timeout=3600,
    )
    wall = time.monotonic() - started
    if res.returncode != 0:
        raise RuntimeError(f"snake-experiment failed: {res.stderr[-2000:]}")
    return wall, children_cpu() - cpu


def core_seconds(bag: Path) -> tuple[float, float]:
    """(CPU s, sim s): the bag's joint_commands replayed through the core at sim.rate_hz."""
    from snake_analysis.conversions import read_recording
    from snake_sim.blas import limit_threads
    from snake_sim.model import SimConfig, SnakeSim

    limit_threads(1)  # as kinematic_sim runs it
    rec = read_recording(bag, {"joint_commands"})
    from snake_common.params import SHARED
    from snake_sim.settings import SIM

    names = {s.name for s in (*SHARED, *SIM)}
    params = {k: v for k, v in rec.parameters.items() if k in names}
    sim = SnakeSim(SimConfig.from_params(params))
    cmd = rec.joint_commands
    dt = 1.0 / params.get("sim.rate_hz", 100.0)
    t = cmd.t - cmd.t[0]
    steps = int(t[-1] / dt)
    # The command in force at each step: the latest stamped at or before it.
    index = np.searchsorted(t, np.arange(steps) * dt + 1e-9, side="right") - 1
    names = list(cmd.names)
    started = time.process_time()
    for i in index:
        sim.set_command(names, cmd.position[i])
        sim.step(dt)
    return time.process_time() - started, steps * dt


def per_worker(conditions: int, workers: int) -> int:
    return -(-conditions // workers)


def line(small: tuple[int, float], large: tuple[int, float]) -> tuple[float, float]:
    """(fixed, per unit) of the straight line through two (count, value) points."""
    (n0, v0), (n1, v1) = small, large
    slope = (v1 - v0) / (n1 - n0)
    return v0 - n0 * slope, slope


def run() -> list[dict]:
    workers = max(1, os.cpu_count() or 1)  # snake-experiment's default
    name = "experiment_sweep"
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    try:
        if os.environ.get("SNAKE_BENCH_SWEEP") == "full":
            wall, cpu = sweep(tmp / "full")
            return [
                row(name, f"default 60-condition sweep wall time, reused graphs (measured, "
                    f"{workers} workers)", wall, "s", "3 min limit (issue 12)", wall / LIMIT_S),
                row(name, "CPU per condition (all processes), reused", cpu / DEFAULT_CONDITIONS,
                    "CPU-s", "3 min limit x workers / 60",
                    cpu / DEFAULT_CONDITIONS / (LIMIT_S * workers / DEFAULT_CONDITIONS)),
            ]  # fmt: skip
        (small_slopes, small_n), (large_slopes, large_n) = SMALL, LARGE
        small, small_cpu = sweep(tmp / "small", *SUBSET, small_slopes)
        reused, reused_cpu = sweep(tmp / "reused", *SUBSET, large_slopes)
        fresh, fresh_cpu = sweep(tmp / "fresh", *SUBSET, large_slopes, "--fresh-graphs")
        summary = json.loads((tmp / "reused" / "summary.json").read_text())
        first = tmp / "reused" / summary["conditions"][0]["bag"]
        core_cpu, sim_s = core_seconds(first)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    ns, nl = per_worker(small_n, workers), per_worker(large_n, workers)
    if nl > ns:
        fixed, per_condition = line((ns, small), (nl, reused))
    else:  # as many workers as conditions: no line, the fixed part stays in
        fixed, per_condition = 0.0, reused / nl
    projected = fixed + per_worker(DEFAULT_CONDITIONS, workers) * per_condition
    fixed_cpu, cpu_per_condition = line((small_n, small_cpu), (large_n, reused_cpu))
    fresh_per_condition = fresh / nl
    # On `workers` otherwise idle cores, the sweep's CPU s spread over them: the floor.
    cpu_bound = (fixed_cpu + DEFAULT_CONDITIONS * cpu_per_condition) / workers
    core_bound = core_cpu * DEFAULT_CONDITIONS / workers
    what = f"projected from {small_n} and {large_n} conditions"
    return [
        row(name, f"default 60-condition sweep wall time, reused graphs ({what}, "
            f"{workers} workers)", projected, "s", "3 min limit (issue 12)",
            projected / LIMIT_S),
        row(name, f"{large_n}-condition sweep wall time, reused graphs", reused, "s",
            f"fresh processes: {fresh:.1f} s", reused / fresh),
        row(name, "sweep's fixed wall time (start, stop, analysis), reused", fixed, "s",
            f"{small_n} conditions: {small:.1f} s", fixed / small),
        row(name, "wall time per condition per worker, reused, beyond the fixed part",
            per_condition, "s", f"fresh, all in: {fresh_per_condition:.1f} s",
            per_condition / fresh_per_condition),
        row(name, "CPU per condition (all processes), reused, beyond the fixed part",
            cpu_per_condition, "CPU-s", f"fresh, all in: {fresh_cpu / large_n:.1f} CPU-s",
            cpu_per_condition / (fresh_cpu / large_n)),
        row(name, "sweep's fixed CPU (start, stop, analysis), reused", fixed_cpu, "CPU-s",
            f"{small_n} conditions: {small_cpu:.1f} CPU-s", fixed_cpu / small_cpu),
        row(name, "60 conditions' CPU spread over the workers' cores (idle machine)",
            cpu_bound, "s", "3 min limit", cpu_bound / LIMIT_S),
        row(name, "physics core CPU per condition (replayed commands)", core_cpu, "CPU-s",
            f"{sim_s:.1f} s sim time; ratio: share of the reused CPU per condition",
            core_cpu / cpu_per_condition),
        row(name, "60 conditions of the core alone over the workers' cores", core_bound, "s",
            "3 min limit", core_bound / LIMIT_S),
    ]  # fmt: skip
