"""Anchor stability measured as the paper did: an anchored module's axial displacement.

The paper follows one anchored module with 3D digital image correlation at
6 px/mm while the free front pushes forward (docs/experiments.md). Here the
same quantity comes from body_state (in simulation; a camera or any tracker on
the robot gives the same series): for every anchored module, its displacement
along the pipe axis from where it was when it became anchored, over its whole
anchored run, every phase of every push included (the anchor_test pattern
anchors the rear f modules from its first phase to its last). The tracked
module is the one that moved most.

Resolution: DIC_RESOLUTION_M = 1/6 mm (one pixel at 6 px/mm) is the noise floor.
A displacement below it is reported but marked unresolved, and a phase counts
as a slip when the tracked module moves by more than the floor within it, so
slips in any phase (push or return, each push) are counted.

Verdict: stable when the tracked module's largest displacement stays within the
threshold, a parameter (snake-experiment/snake-analyze --threshold; default 5 %
of the linear protrusion l: 2.5 mm for l = 50 mm, the loss of stroke that
bounds the loss of travel per push at 5 %). A threshold below the noise floor
is refused. The axial component is used because sliding down a slope and being
pushed back by the front are both axial; a module pressing into the wall moves
laterally, which is not a loss of anchorage.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from snake_common.params import GaitPattern, names
from snake_gait.anchor_test import Phase as AnchorTestPhase
from snake_gait.concertina import Phase as ConcertinaPhase
from snake_gait.roles import AnchorRole

from snake_analysis.recording import Recording, RecordingError

THRESHOLD_FRACTION = 0.05  # of gait.linear_protrusion
DIC_RESOLUTION_M = 1.0 / 6000.0  # one pixel of the paper's 6 px/mm correlation
PHASE_NAMES = {
    GaitPattern.ANCHOR_TEST: names(AnchorTestPhase),
    GaitPattern.CONCERTINA: names(ConcertinaPhase),
}


def default_threshold(linear_protrusion: float) -> float:
    """The slip threshold: THRESHOLD_FRACTION of gait.linear_protrusion."""
    return THRESHOLD_FRACTION * linear_protrusion


@dataclass(frozen=True)
class Slip:
    """A phase of a cycle and the anchor's largest motion within it."""

    cycle: int
    phase: int
    name: str
    displacement_m: float  # largest axial motion within the phase, from its start

    def to_dict(self) -> dict:
        """The slip as the summary's JSON entry (displacement in mm)."""
        return {
            "cycle": self.cycle,
            "phase": self.phase,
            "name": self.name,
            "displacement_mm": 1e3 * self.displacement_m,
        }


@dataclass(frozen=True)
class AnchorTrace:
    """One anchoring module's displacement along the pipe over the run, per phase."""

    module: int  # 1 = head
    t: np.ndarray  # s, from the start of the anchored run
    displacement: np.ndarray  # m along the pipe axis, x(t) - x(t0)
    phases: list[Slip] = field(default_factory=list)  # every phase of the run

    @property
    def max_abs(self) -> float:
        """The largest absolute displacement, m."""
        return float(np.max(np.abs(self.displacement))) if self.displacement.size else 0.0


@dataclass(frozen=True)
class StabilityResult:
    """Whether the anchor held: its largest displacement against the threshold."""

    stable: bool
    max_anchor_displacement_m: float
    threshold_m: float
    tracked: AnchorTrace | None
    traces: list[AnchorTrace]
    noise_floor_m: float = DIC_RESOLUTION_M

    @property
    def slips(self) -> list[Slip]:
        """The tracked module's phases that moved beyond the noise floor."""
        if self.tracked is None:
            return []
        return [p for p in self.tracked.phases if p.displacement_m > self.noise_floor_m]

    def to_dict(self) -> dict:
        """The result as the summary's JSON entry."""
        per_module: dict[str, float] = {}
        for tr in self.traces:
            key = str(tr.module)
            per_module[key] = max(per_module.get(key, 0.0), 1e3 * tr.max_abs)
        by_phase: dict[str, int] = {}
        for s in self.slips:
            by_phase[s.name] = by_phase.get(s.name, 0) + 1
        return {
            "stable": self.stable,
            "max_anchor_displacement_m": self.max_anchor_displacement_m,
            "max_anchor_displacement_mm": 1e3 * self.max_anchor_displacement_m,
            "displacement_resolved": self.max_anchor_displacement_m > self.noise_floor_m,
            "noise_floor_mm": 1e3 * self.noise_floor_m,
            "threshold_m": self.threshold_m,
            "tracked_module": self.tracked.module if self.tracked else None,
            "module_displacement_mm": per_module,
            "anchored_runs": len(self.traces),
            "phases_observed": len(self.tracked.phases) if self.tracked else 0,
            "slip_count": len(self.slips),
            "slips_by_phase": by_phase,
            "slips": [s.to_dict() for s in self.slips],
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


def anchored_runs(t: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    """(t0, t1) of every run of consecutive samples in which one module is anchored."""
    flags = np.asarray(flags, dtype=bool)
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True) if b > a]


def rear_modules(rec: Recording) -> tuple[set[int], str]:
    """The rear anchoring group (1-based): the anchor the front pushes off, and "".

    The gait says which modules it is (gait_state's anchor_role). A bag recorded
    before gait_state carried it has none: then the rear half of the body is
    taken, and the second value is the warning that says so."""
    rec.require("gait")
    gait = rec.gait
    roles = gait.anchor_role
    if roles is not None and roles.size and (roles != "").any():
        return {int(m) + 1 for m in np.flatnonzero((roles == AnchorRole.REAR).any(axis=0))}, ""
    n = gait.anchored.shape[1]
    guess = set(range(n // 2 + 1, n + 1))
    return guess, (
        f"gait_state has no anchor_role (a bag older than the field): the rear anchor "
        f"is taken to be the rear half, modules {min(guess)}..{max(guess)}"
    )


def _phase_name(pattern: str, phase: int) -> str:
    phases = PHASE_NAMES.get(pattern, ())
    return phases[phase - 1] if 1 <= phase <= len(phases) else f"phase_{phase}"


def _phases(rec: Recording, t0: float, t1: float, tb: np.ndarray, x: np.ndarray) -> list[Slip]:
    """Per (cycle, phase) of gait_state within [t0, t1]: the module's largest motion."""
    gait = rec.gait
    pattern = next((p for p in gait.pattern if p), "")
    inside = np.flatnonzero((gait.t >= t0) & (gait.t <= t1))
    out = []
    if inside.size == 0:
        return out
    keys = list(zip(gait.cycle[inside], gait.phase[inside], strict=True))
    start = 0
    for i in range(1, len(keys) + 1):
        if i < len(keys) and keys[i] == keys[start]:
            continue
        a = float(gait.t[inside[start]])
        b = float(gait.t[inside[i]]) if i < len(keys) else t1
        sel = (tb >= a) & (tb <= b)
        if sel.sum() >= 2:
            seg = x[sel]
            cycle, phase = (int(k) for k in keys[start])
            moved = float(np.max(np.abs(seg - seg[0])))
            out.append(Slip(cycle, phase, _phase_name(pattern, phase), moved))
        start = i
    return out


def traces(rec: Recording, modules: set[int] | None = None) -> list[AnchorTrace]:
    """One trace per anchored run of every (allowed) module, over the whole run."""
    rec.require("gait", "body")
    body, gait = rec.body, rec.gait
    if gait.anchored.size == 0:
        raise RecordingError(f"{rec.name or 'recording'}: gait_state has no anchored flags")
    if body.positions.shape[1] < gait.anchored.shape[1]:
        raise RecordingError("body_state has fewer modules than gait_state")
    out = []
    for index in range(gait.anchored.shape[1]):
        module = index + 1
        if modules is not None and module not in modules:
            continue
        for t0, t1 in anchored_runs(gait.t, gait.anchored[:, index]):
            inside = (body.t >= t0) & (body.t <= t1)
            if inside.sum() < 2:
                continue
            tb = body.t[inside]
            x = body.positions[inside, index, 0]
            out.append(AnchorTrace(module, tb - t0, x - x[0], _phases(rec, t0, t1, tb, x)))
    return out


def analyse(
    rec: Recording,
    threshold_m: float,
    modules: set[int] | None = None,
    noise_floor_m: float = DIC_RESOLUTION_M,
) -> StabilityResult:
    """Whether the rear anchor of an anchored run held within threshold_m."""
    if not (threshold_m > 0):
        raise ValueError(f"threshold must be positive, got {threshold_m}")
    if threshold_m < noise_floor_m:
        raise ValueError(
            f"threshold {1e3 * threshold_m:.3g} mm is below the measurement's resolution "
            f"{1e3 * noise_floor_m:.3g} mm"
        )
    found = traces(rec, modules)
    if not found:
        raise RecordingError(f"{rec.name or 'recording'}: no anchored interval with body data")
    tracked = max(found, key=lambda tr: tr.max_abs)
    worst = tracked.max_abs
    return StabilityResult(worst <= threshold_m, worst, threshold_m, tracked, found, noise_floor_m)
