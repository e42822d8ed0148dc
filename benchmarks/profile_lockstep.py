"""Where a step-locked step's time goes: kinematic_sim (fast mode) and gait_planner,
each its own process under cProfile, over real DDS, for a window of sim time.

Not a bench_* module (make bench does not run it): a profiler slows Python code
by roughly 1.5-2x, so its figures are shares of each process's CPU per step,
not speeds. Usage (after `. ros2_ws/setup.sh`):

    python benchmarks/profile_lockstep.py [--statics decoupled] [--seconds 20] [--top 25]

Prints, per process, CPU microseconds per sim step of the functions that take
the most (own time and cumulative), and the steps run.
"""

from __future__ import annotations

import argparse
import pstats
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

from benchlib import cpu_seconds, probe_graph
from rosgraph_msgs.msg import Clock
from snake_common.graph import wait_until

NODES = ("kinematic_sim", "gait_planner")
WRAPPER = Path(__file__).resolve().parent / "profiled.py"


def _seconds(msg: Clock) -> float:
    return msg.clock.sec + 1e-9 * msg.clock.nanosec


def profile(statics: str, window: float, out: Path) -> tuple[float, float, dict]:
    """Run the pair for `window` wall seconds; return the window's sim and wall seconds
    and each process's CPU seconds (all threads) in it."""
    graph = probe_graph("profile_lockstep_probe")
    cpu = {}
    try:
        procs = {}
        for name in NODES:
            params = {"use_sim_time": True}
            if name == "kinematic_sim":
                params["sim.statics"] = statics
            script = shutil.which(name)
            procs[name] = graph.start(
                sys.executable,
                str(WRAPPER),
                str(out / f"{name}.prof"),
                script,
                params=params,
                name=name,
            )
        procs["kinematic_sim"].wait_for_output("ready", timeout=60)
        clock = graph.subscribe("/clock", Clock)
        wait_until(lambda: len(clock) and _seconds(clock[-1]) > 1.0, 60, "the sim clock to run")
        for p in procs.values():
            p.send_signal(signal.SIGUSR1)  # profiling starts
        t0, w0 = _seconds(clock[-1]), time.monotonic()
        c0 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        time.sleep(window)  # the measurement window, not a synchronisation
        for p in procs.values():
            p.send_signal(signal.SIGUSR2)
        t1, w1 = _seconds(clock[-1]), time.monotonic()
        cpu = {n: cpu_seconds(p.pid) - c0[n] for n, p in procs.items()}
    finally:
        graph.finish()
    return t1 - t0, w1 - w0, cpu


def report(path: Path, steps: int, top: int) -> None:
    stats = pstats.Stats(str(path))
    total = stats.total_tt
    print(f"\n== {path.stem}: {1e6 * total / steps:.0f} us of main-thread CPU per step")
    rows = []
    for (file, line, func), (_cc, calls, tt, ct, _callers) in stats.stats.items():
        rows.append((tt, ct, calls, f"{Path(file).name}:{line}({func})"))
    for label, key in (("own time", 0), ("cumulative", 1)):
        print(f"-- top {top} by {label}: main-thread CPU us per step, calls per step")
        for r in sorted(rows, key=lambda r: -r[key])[:top]:
            print(f"{1e6 * r[key] / steps:9.1f} us  {r[2] / steps:7.2f}/step  {r[3]}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--statics", default="coupled", choices=("coupled", "decoupled"))
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--top", type=int, default=25)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="profile_lockstep-") as tmp:
        out = Path(tmp)
        sim, wall, cpu = profile(args.statics, args.seconds, out)
        print(
            f"sim.statics = {args.statics}: {sim:.2f} s of sim time in {wall:.2f} s of wall "
            f"time = {sim / wall:.3f}x real time (under cProfile)"
        )
        for name, seconds in cpu.items():
            print(
                f"  {name}: {seconds:.2f} s CPU in the window, "
                f"{1e6 * seconds / max(sim * 100, 1):.0f} us per 10 ms step"
            )
        steps = max(1, round(sim * 100))  # the window's steps (sim.rate_hz 100)
        for name in NODES:
            report(out / f"{name}.prof", steps, args.top)
    return 0


if __name__ == "__main__":
    sys.exit(main())
