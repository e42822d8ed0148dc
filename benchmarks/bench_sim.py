"""snake_sim: real-time factor of the core for N = 8..64 (and its growth exponent),
and of the kinematic_sim node in fast mode through the graph.

Core: snake_gait's concertina plan (the gait the simulator runs in use),
sampled every step as gait_planner streams it, on the default dry
rectangular pipe, 100 Hz steps; real-time factor = simulated / wall seconds;
the coupled statics with each solver backend (sim.solver, snake_sim.step_solvers)
against the reference backend (a new Clarabel solver per program) and the v1
decoupled statics at N = 8 in the same run, the growth exponent of the default
backend, and the coupled step's time split between Clarabel and the program's
assembly in Python (CPU time).
Node: kinematic_sim with use_sim_time (fast mode, owns /clock), step-locked to
gait_planner's 100 Hz command stream (both separate processes), against the
same node running alone (nobody to wait for) in the same run; and both again
with sim.statics = decoupled (the cheaper rigid-limit core), so that the node's
and the lock's own cost per step shows beside a smaller physics share.
"""

from __future__ import annotations

import math
import time

import numpy as np
from benchlib import cpu_seconds, probe_graph
from benchlib import row as _row
from snake_common.stamps import NS_PER_S, nanoseconds
from snake_gait.params import resolve_gait
from snake_gait.plan import build_plan
from snake_sim.blas import limit_threads
from snake_sim.model import SimConfig, SnakeSim
from snake_sim.step_solvers import Backend

SIZES = (8, 16, 32, 64)
DT = 0.01
CORE_SIM_S = 6.0
WINDOW_S = 6.0
OIL = {"pipe.surface": "oil"}
CREEP_WIDTH = 2e-4  # m/s, the creep test's integration case
START_S = 0.2  # s of sim time: past gait_planner's first command


def core_rtf(
    n: int, statics: str = "coupled", solver: str = "clarabel_reuse", extra: dict | None = None
) -> float:
    return core_run(n, statics, solver, extra)[0]


def core_run(
    n: int, statics: str = "coupled", solver: str = "clarabel_reuse", extra: dict | None = None
) -> tuple[float, SnakeSim]:
    """(real-time factor, the simulation after the run: its backend's counters)."""
    cfg = SimConfig.from_params(
        {"robot.module_count": n, "sim.statics": statics, "sim.solver": solver, **(extra or {})}
    )
    sim = SnakeSim(cfg)
    plan = build_plan(resolve_gait({"robot.module_count": n}))
    names = cfg.joint_names
    steps = round(CORE_SIM_S / DT)
    start = time.perf_counter()
    for i in range(steps):
        q, _, _ = plan.sample((i * DT) % plan.cycle_duration)
        sim.set_command(names, list(q))
        sim.step(DT)
    return CORE_SIM_S / (time.perf_counter() - start), sim


def solver_share(n: int, solver: str) -> float:
    """Fraction of the coupled step's CPU time spent inside Clarabel (building a
    solver, updating its data, solving)."""
    import clarabel

    inner = [0.0]
    original = clarabel.DefaultSolver

    def timed(call):
        t = time.process_time()
        try:
            return call()
        finally:
            inner[0] += time.process_time() - t

    class Timed:
        def __init__(self, *args):
            self.solver = timed(lambda: original(*args))

        def solve(self):
            return timed(self.solver.solve)

        def update(self, **data):
            return timed(lambda: self.solver.update(**data))

    clarabel.DefaultSolver = Timed
    try:
        start = time.process_time()
        core_rtf(n, solver=solver)
        return inner[0] / (time.process_time() - start)
    finally:
        clarabel.DefaultSolver = original


def node_rtf(with_planner: bool, statics: str = "coupled") -> float:
    return node_run(with_planner, statics)[0]


def node_run(with_planner: bool, statics: str = "coupled") -> tuple[float, float]:
    """(real-time factor, CPU seconds of the node processes per second of sim time)
    over the window; CPU time, unlike the factor, hardly depends on the machine's load."""
    from rosgraph_msgs.msg import Clock
    from snake_common.graph import wait_until

    graph = probe_graph("bench_sim_probe")
    try:
        params = {
            "use_sim_time": True,
            "sim.wait_for_commands": with_planner,
            "sim.statics": statics,
        }
        procs = [graph.start("kinematic_sim", params=params)]
        procs[0].wait_for_output("ready", timeout=30)
        if with_planner:
            procs.append(graph.start("gait_planner", params={"use_sim_time": True}))
        clock = graph.subscribe("/clock", Clock)

        def sim_time():
            return nanoseconds(clock[-1].clock) / NS_PER_S

        # Sim time, not /clock messages: the /clock the sim repeats while it waits for
        # gait_planner's first command (it can take 10 s to start on a loaded machine)
        # would start the window with the sim standing still.
        wait_until(lambda: len(clock) and sim_time() >= START_S, 90, "the sim clock to run")
        c0 = sum(cpu_seconds(p.pid) for p in procs)
        t0, w0 = sim_time(), time.monotonic()
        time.sleep(WINDOW_S)  # the measurement window, not a synchronisation
        t1, w1 = sim_time(), time.monotonic()
        cpu = sum(cpu_seconds(p.pid) for p in procs) - c0
        return (t1 - t0) / (w1 - w0), cpu / max(t1 - t0, 1e-9)
    finally:
        graph.finish()


def run() -> list[dict]:
    limit_threads(1)  # as the node does (snake_sim.blas)
    rows = []
    default = Backend(SimConfig.from_params().solver)
    # interleaved so that a change of the machine's load hits every candidate alike
    at8 = {b: [] for b in Backend}
    for _ in range(2):
        for b in Backend:
            at8[b].append(core_rtf(8, solver=b.value))
    at8 = {b: max(v) for b, v in at8.items()}
    reference = at8[Backend.CLARABEL]
    for b in Backend:
        rows.append(
            _row("sim core", f"real-time factor N=8, solver {b.value}", at8[b], "x",
                 "solver clarabel (new solver per program), this run", at8[b] / reference)
        )  # fmt: skip
    rtf = {8: at8[default], **{n: core_rtf(n, solver=default.value) for n in SIZES[1:]}}
    for n in SIZES:
        rows.append(
            _row("sim core", f"real-time factor N={n}", rtf[n], "x", "real time (1.0)", rtf[n])
        )
    # cost per simulated second ~ N^p
    p = np.polyfit(np.log(SIZES), np.log([1.0 / rtf[n] for n in SIZES]), 1)[0]
    rows.append(_row("sim core", "cost growth exponent p (cost ~ N^p)", p, "", "linear (p=1)", p))
    # the active-set fast path at every N against the default, and how often it hits
    fast, hits = {}, {}
    for n in SIZES:
        fast[n], sim = core_run(n, solver=Backend.ACTIVE_SET.value)
        hits[n] = sim._solve.hits / max(sim._solve.hits + sim._solve.fallbacks, 1)
        rows.append(
            _row("sim core", f"real-time factor N={n}, solver active_set", fast[n], "x",
                 f"solver {default.value} at N={n}, this run", fast[n] / rtf[n])
        )  # fmt: skip
        rows.append(
            _row("sim core", f"active_set fast-path hit rate N={n}", hits[n], "",
                 "every program", hits[n])
        )  # fmt: skip
    p = np.polyfit(np.log(SIZES), np.log([1.0 / fast[n] for n in SIZES]), 1)[0]
    rows.append(
        _row("sim core", "cost growth exponent p, solver active_set", p, "", "linear (p=1)", p)
    )
    v1 = core_rtf(8, "decoupled")
    rows.append(
        _row("sim core", "real-time factor N=8, v1 decoupled", v1, "x", "coupled N=8", rtf[8] / v1)
    )
    # the creep regime's Huber springs (two per floor contact) against the same surface
    # without them, in this run (docs/sim.md, "Creep")
    oil = core_rtf(8, extra=OIL)
    creep = core_rtf(8, extra={**OIL, "friction.creep_width": CREEP_WIDTH})
    rows.append(
        _row("sim core", "real-time factor N=8, oil with creep regime", creep, "x",
             "oil without creep, this run", creep / oil)
    )  # fmt: skip
    for b in Backend:
        share = solver_share(8, b.value)
        rows.append(
            _row("sim core", f"coupled N=8, solver {b.value}: Clarabel share of step CPU",
                 share, "", "whole step", share)
        )  # fmt: skip
    for statics, label in (("coupled", ""), ("decoupled", ", decoupled statics")):
        alone, alone_cpu = node_run(with_planner=False, statics=statics)
        locked, locked_cpu = node_run(with_planner=True, statics=statics)
        rows.append(
            _row(
                "kinematic_sim fast",
                f"real-time factor, alone{label}",
                alone,
                "x",
                "real time",
                alone,
            )
        )
        rows.append(
            _row(
                "kinematic_sim fast",
                f"real-time factor, step-locked to gait_planner{label}",
                locked,
                "x",
                "the node alone, this run",
                locked / alone if alone > 0 and math.isfinite(alone) else None,
            )
        )
        # CPU per 10 ms step (sim.rate_hz 100): both processes step-locked, the sim alone
        rows.append(
            _row(
                "kinematic_sim fast",
                f"CPU per step, sim + gait_planner step-locked{label}",
                locked_cpu * DT * 1e6,
                "us",
                "the sim alone, this run",
                locked_cpu / alone_cpu if alone_cpu > 0 else None,
            )
        )
    return rows


if __name__ == "__main__":
    for row in run():
        print(row)
