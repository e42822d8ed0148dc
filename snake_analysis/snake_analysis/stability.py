"""Anchor stability: does an anchored module stay put while the front pushes?

The paper follows one anchored module with image correlation while the front
pushes forward. Here the same quantity comes from body_state, over every
*holding interval*: a run of gait_state samples in which the set of anchored
modules stays the same and lies entirely in the rear half of the body (the
concertina's "push" phase: the rear holds, the front moves). For each anchored
module, its displacement along the pipe axis from where it was when the
interval began; the tracked module is the one that moved most. Phases in which
the front is anchored too (handover, pressing or releasing an anchor) are left
out: there the gait deliberately turns anchor modules further into or away
from the walls, which moves their centres by a few mm along the axis without
any slip.

Threshold (documented in docs/experiments.md): an anchor fails when an anchored
module slides by more than 5 % of the linear protrusion l (2.5 mm for l = 50 mm).
The anchor is the abutment the front pushes off; what it gives way is lost from
the stroke l, so 5 % of l bounds the loss of travel per push at 5 %, about the
agreement the paper's experiment 1 can claim between prediction and
measurement; 2.5 mm is also 15 pixels of the paper's 6 px/mm correlation, far
above its resolution. The axial component is used because sliding down a slope
and being pushed back by the front are both axial; the lateral motion of a
module pressing into the wall is not a loss of anchorage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snake_analysis.recording import Recording, RecordingError

THRESHOLD_FRACTION = 0.05  # of gait.linear_protrusion


def default_threshold(linear_protrusion: float) -> float:
    return THRESHOLD_FRACTION * linear_protrusion


@dataclass(frozen=True)
class AnchorTrace:
    module: int  # 1 = head
    t: np.ndarray  # s, from the start of the anchored interval
    displacement: np.ndarray  # m along the pipe axis, x(t) - x(t0)

    @property
    def max_abs(self) -> float:
        return float(np.max(np.abs(self.displacement))) if self.displacement.size else 0.0


@dataclass(frozen=True)
class StabilityResult:
    stable: bool
    max_anchor_displacement_m: float
    threshold_m: float
    tracked: AnchorTrace | None
    traces: list[AnchorTrace]

    def to_dict(self) -> dict:
        return {
            "stable": self.stable,
            "max_anchor_displacement_m": self.max_anchor_displacement_m,
            "threshold_m": self.threshold_m,
            "tracked_module": self.tracked.module if self.tracked else None,
            "anchored_intervals": len(self.traces),
        }


def holding_intervals(
    t: np.ndarray, anchored: np.ndarray, allowed: set[int] | None = None
) -> list[tuple[tuple[int, ...], float, float]]:
    """(anchored modules, t0, t1) of every run of samples with one unchanged anchored set.

    Modules are 1-based; with `allowed`, only sets within it count.
    """
    anchored = np.asarray(anchored, dtype=bool)
    out = []
    start = 0
    n = anchored.shape[0]
    for i in range(1, n + 1):
        if i < n and np.array_equal(anchored[i], anchored[start]):
            continue
        modules = tuple(int(m) + 1 for m in np.flatnonzero(anchored[start]))
        if modules and (allowed is None or set(modules) <= allowed) and i - 1 > start:
            out.append((modules, float(t[start]), float(t[i - 1])))
        start = i
    return out


def rear_modules(rec: Recording) -> set[int]:
    """The rear half of the body (1-based): the anchor the front pushes off."""
    rec.require("gait")
    n = rec.gait.anchored.shape[1]
    return set(range(n // 2 + 1, n + 1))


def traces(rec: Recording, modules: set[int] | None = None) -> list[AnchorTrace]:
    rec.require("gait", "body")
    body, gait = rec.body, rec.gait
    if gait.anchored.size == 0:
        raise RecordingError(f"{rec.name or 'recording'}: gait_state has no anchored flags")
    if body.positions.shape[1] < gait.anchored.shape[1]:
        raise RecordingError("body_state has fewer modules than gait_state")
    out = []
    for group, t0, t1 in holding_intervals(gait.t, gait.anchored, modules):
        inside = (body.t >= t0) & (body.t <= t1)
        if inside.sum() < 2:
            continue
        for module in group:
            x = body.positions[inside, module - 1, 0]
            out.append(AnchorTrace(module, body.t[inside] - t0, x - x[0]))
    return out


def analyse(rec: Recording, threshold_m: float, modules: set[int] | None = None) -> StabilityResult:
    if not (threshold_m > 0):
        raise ValueError(f"threshold must be positive, got {threshold_m}")
    found = traces(rec, modules)
    if not found:
        raise RecordingError(f"{rec.name or 'recording'}: no anchored interval with body data")
    tracked = max(found, key=lambda tr: tr.max_abs)
    worst = tracked.max_abs
    return StabilityResult(worst <= threshold_m, worst, threshold_m, tracked, found)
