"""Emergent results of the coupled simulator (docs/sim.md, "What the coupled model gives").

Reported, not asserted: nothing here is compared with a figure of the paper.

1. Level dry pipe, 8 V, snake_gait's concertina: head advance per cycle against
   eq. (1) with the pipe's clearance, and the head's motion per phase (the
   backward motion while the linear joints move).
2. The rear anchor's displacement during "push" as a function of slope, at
   4 V and 8 V (dry).

Usage: . ros2_ws/setup.sh && python tools/sim_emergent.py [--out DIR]
(writes DIR/sim_emergent.png when matplotlib is there, prints markdown tables).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from snake_common.params import resolve
from snake_gait.plan import build_plan
from snake_sim.blas import limit_threads
from snake_sim.model import SimConfig, SnakeSim

DT = 0.01


def eq1(clearance: float, length: float, protrusion: float) -> float:
    return 2 * length * (1 - math.cos(math.asin(clearance / length))) + 2 * protrusion


def run(over: dict, cycles: int = 1):
    """Per phase: (name, head displacement, least head x relative to the phase start,
    rear module displacement); and the per-cycle advances."""
    plan = build_plan(resolve(over))
    sim = SnakeSim(SimConfig.from_params(over))
    names = list(plan.joint_names)
    approach = plan.transition(np.zeros(len(names)))
    sim.follow(names, lambda t: approach.sample(t)[0], approach.duration + 0.5, DT)
    phases, advances = [], []
    for _ in range(cycles):
        start = sim.snapshot.head_x
        for phase in plan.phases:
            head0, rear0 = sim.snapshot.head_x, sim.snapshot.module_x[-1]
            low = [0.0]

            def watch(snap, head0=head0, low=low):
                low[0] = min(low[0], snap.head_x - head0)

            sim.follow(names, lambda t, p=phase: p.sample(t)[0], phase.duration, DT, watch)
            snap = sim.snapshot
            phases.append((phase.name, snap.head_x - head0, low[0], snap.module_x[-1] - rear0))
        advances.append(sim.snapshot.head_x - start)
    return phases, advances, sim.config


def level_table(shapes=("rectangular", "circular")) -> list[str]:
    lines = [
        "| pipe | eq. (1) [mm] | advance [mm] | ratio | phase: head motion [mm] (least) |",
        "|---|---|---|---|---|",
    ]
    for shape in shapes:
        over = {"pipe.shape": shape, "supply_voltage": 8.0, "pipe.surface": "dry"}
        phases, advances, cfg = run(over, cycles=2)
        ideal = eq1(cfg.pipe.clearance, cfg.module_length, resolve(over)["gait.linear_protrusion"])
        last = phases[len(phases) // 2 :]
        motion = "; ".join(f"{n}: {1e3 * d:+.2f} ({1e3 * lo:+.2f})" for n, d, lo, _ in last)
        lines.append(
            f"| {shape} | {1e3 * ideal:.2f} | {1e3 * advances[-1]:.2f} | "
            f"{advances[-1] / ideal:.4f} | {motion} |"
        )
    return lines


def slope_sweep(slopes, voltages=(4.0, 8.0)) -> dict[float, list[float]]:
    out = {}
    for volts in voltages:
        out[volts] = []
        for slope in slopes:
            over = {"pipe.slope_deg": slope, "supply_voltage": volts, "pipe.surface": "dry"}
            phases, _, _ = run(over)
            out[volts].append(next(r for n, _, _, r in phases if n == "push"))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="directory for the figure")
    args = parser.parse_args()
    limit_threads(1)
    for line in level_table():
        print(line)
    slopes = np.arange(0.0, 41.0, 5.0)
    sweep = slope_sweep(slopes)
    print()
    print(
        "| slope [deg] | " + " | ".join(f"rear anchor in push, {v:g} V [mm]" for v in sweep) + " |"
    )
    print("|---|" + "---|" * len(sweep))
    for i, s in enumerate(slopes):
        print(f"| {s:g} | " + " | ".join(f"{1e3 * sweep[v][i]:+.3f}" for v in sweep) + " |")
    if args.out is not None:
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            return
        args.out.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(5, 3.2))
        for v, disp in sweep.items():
            ax.plot(slopes, 1e3 * np.array(disp), "o-", label=f"{v:g} V")
        ax.set_xlabel("pipe slope [deg]")
        ax.set_ylabel("rear anchor displacement in push [mm]")
        # from the elastic give (33 um) to a slide down the pipe (metres), on one axis
        ax.set_yscale("symlog", linthresh=0.1)
        ax.grid(True, alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.out / "sim_emergent.png", dpi=120)


if __name__ == "__main__":
    main()
