"""docs/figures/anchor_curves.png: the three anchoring curves at f = 4 in the default
pipe with the modules fitted to them (docs/gait.md). Run: python tools/plot_anchor_curves.py"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from snake_gait.params import resolve_gait
from snake_gait.plan import build_plan


def main(out: Path) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for ax, curve in zip(axes, ("triangular", "cycloid", "gaussian"), strict=True):
        plan = build_plan(
            resolve_gait({"gait.pattern": "anchor_test", "gait.anchor_modules": 4,
                          "gait.anchor_curve": curve})
        )  # fmt: skip
        anchor = plan.anchor
        half = anchor.curve.width / 2
        u = np.linspace(0.0, anchor.curve.parameter_span(0.45), 2000)
        pts = anchor.curve.points(u)
        keep = pts[:, 0] <= 0.4
        ax.plot(pts[keep, 0] * 1e3, pts[keep, 1] * 1e3, color="0.6", lw=1, label=f"{curve} curve")
        j = anchor.fit.joints
        ax.plot(j[:, 0] * 1e3, j[:, 1] * 1e3, "o-", color="C0", lw=2, label="fitted modules")
        for y in (-half, half):
            ax.axhline(y * 1e3, color="k", lw=1.5)
        errors = ", ".join(f"{e * 1e3:.1f}" for e in anchor.fit.module_errors)
        rev = plan.phases[0].shape_end[4:7]
        ax.set_title(f"{curve}: joint angles {np.round(np.degrees(rev), 1)} deg, "
                     f"fit error per module {errors} mm, stretch {anchor.fit.stretch:.2f}",
                     fontsize=8)  # fmt: skip
        ax.set_ylabel("y, mm")
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("s along the pipe from the foot, mm")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/figures/anchor_curves.png"))
