"""Per-cycle head advance against the prediction of eq. (1)/(2).

Cycle boundaries come from gait_state: cycle k runs from its first gait_state
sample with cycle == k to the first later sample that shows another cycle (the
next one, or idle). A last cycle without such a sample counts only when its
final phase reported progress 1.

Head travel comes from body_state.head_x (simulation, ground truth) or, on the
real robot, from head_range: the sensor looks forward at a target ahead, so the
advance is the decrease of the range. That estimate is averaged over a short
window around each boundary (sensor noise) and assumes the sensor axis stays
parallel to the pipe axis; a head heading theta shortens a true advance by the
factor cos(theta) (1.5 % at 10 deg). docs/experiments.md lists the error terms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from snake_common.params import GaitPattern

from snake_analysis.recording import GaitSeries, RangeSeries, Recording, RecordingError
from snake_analysis.run_parameters import parameter

RANGE_WINDOW_S = 0.1  # half width of the averaging window on head_range
MERGE_GAP_S = 0.5


@dataclass(frozen=True)
class CycleWindow:
    """The time span of one gait cycle and its predicted advance."""

    cycle: int
    t_start: float
    t_end: float
    predicted_m: float


@dataclass(frozen=True)
class CycleResult:
    """One cycle's measured head advance against its prediction."""

    cycle: int
    t_start: float
    t_end: float
    head_advance_m: float
    predicted_m: float
    backslide_m: float  # largest backward excursion of the head within the cycle
    source: str  # "body_state" or "head_range"
    backward_m: float = 0.0  # the head's backward travel within the cycle, summed
    eq1_m: float | None = None  # eq. (1) for the run's geometry (concertina only)

    @property
    def ratio(self) -> float | None:
        """Measured over predicted advance; None without a prediction."""
        return self.head_advance_m / self.predicted_m if self.predicted_m > 0 else None

    @property
    def loss_m(self) -> float:
        """What the cycle fell short of its prediction (eq. 1/2, or l for rectilinear)."""
        return self.predicted_m - self.head_advance_m

    def to_dict(self) -> dict:
        """The cycle as the summary's JSON entry."""
        return {
            "cycle": self.cycle,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "head_advance_m": self.head_advance_m,
            "predicted_m": self.predicted_m,
            "ratio": self.ratio,
            "backslide_m": self.backslide_m,
            "backward_m": self.backward_m,
            "loss_m": self.loss_m,
            "loss_fraction": self.loss_m / self.predicted_m if self.predicted_m > 0 else None,
            "eq1_m": self.eq1_m,
            "loss_eq1_m": None if self.eq1_m is None else self.eq1_m - self.head_advance_m,
            "source": self.source,
        }


def cycle_windows(gait: GaitSeries, merge_gap_s: float = MERGE_GAP_S) -> list[CycleWindow]:
    """The completed cycles of a run, in order.

    A cycle number that reappears within merge_gap_s after a run of other samples
    (a stray idle or reordered message) continues that cycle.
    """
    cycle = np.asarray(gait.cycle, dtype=np.int64)
    t = np.asarray(gait.t, dtype=float)
    n = cycle.size
    runs: list[list[int]] = []  # [cycle, first index, last index]
    i = 0
    while i < n:
        j = i
        while j < n and cycle[j] == cycle[i]:
            j += 1
        c = int(cycle[i])
        if c != 0:
            last = runs[-1] if runs else None
            if last is not None and last[0] == c and t[i] - t[last[2]] <= merge_gap_s:
                last[2] = j - 1
            else:
                runs.append([c, i, j - 1])
        i = j
    windows = []
    for c, first, last in runs:
        predicted = float(np.nanmedian(gait.predicted[first : last + 1]))
        if last + 1 < n:
            windows.append(CycleWindow(c, float(t[first]), float(t[last + 1]), predicted))
        elif gait.phase[last] == gait.phase_count[last] and gait.phase_progress[last] >= 1.0:
            windows.append(CycleWindow(c, float(t[first]), float(t[last]), predicted))
    return windows


def _sample(t: np.ndarray, x: np.ndarray, at: float) -> float:
    if at < t[0] or at > t[-1]:
        raise RecordingError(f"no head data at t = {at:.3f} s (data {t[0]:.3f}..{t[-1]:.3f} s)")
    return float(np.interp(at, t, x))


def _range_at(r: RangeSeries, at: float, window: float) -> float:
    ok = r.valid()
    t, x = r.t[ok], r.range[ok]
    if t.size == 0:
        raise RecordingError("head_range has no valid reading")
    near = np.abs(t - at) <= window
    if near.any():
        return float(np.median(x[near]))
    return _sample(t, x, at)


def _backslide(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """(largest backward excursion from the running maximum, summed backward steps)."""
    inside = (t >= t0) & (t <= t1)
    seg = x[inside]
    if seg.size < 2:
        return 0.0, 0.0
    steps = np.diff(seg)
    return float(np.max(np.maximum.accumulate(seg) - seg)), float(-np.sum(steps[steps < 0]))


def eq1_distance(rec: Recording) -> float | None:
    """Eq. (1), delta = 2 L (1 - cos asin(D/L)) + 2 l, for the run's robot and pipe
    (D: the one lateral clearance, snake_common.pipe_geometry); None for another
    pattern than the concertina or a pipe eq. (1) has no anchor in. A parameter
    the bag lacks is the table's default, noted on rec (run_parameters.py)."""
    if parameter(rec, "gait.pattern") != GaitPattern.CONCERTINA:
        return None
    from snake_common.pipe_geometry import lateral_clearance
    from snake_gait.errors import GeometryError
    from snake_gait.geometry import predicted_cycle_distance_eq1

    width = lateral_clearance(
        parameter(rec, "pipe.shape"), float(parameter(rec, "pipe.diameter")),
        float(parameter(rec, "robot.module_width")), float(parameter(rec, "robot.module_height")),
    )  # fmt: skip
    try:
        return predicted_cycle_distance_eq1(
            float(parameter(rec, "robot.module_length")),
            width,
            float(parameter(rec, "gait.linear_protrusion")),
        )
    except GeometryError:  # a pipe in which eq. (1) has no anchor (D >= L)
        return None


def analyse(rec: Recording, window: float = RANGE_WINDOW_S) -> list[CycleResult]:
    """Advance per completed cycle, from body_state if recorded, else head_range."""
    rec.require("gait")
    windows = cycle_windows(rec.gait)
    if not windows:
        raise RecordingError(f"{rec.name or 'recording'}: no completed gait cycle")
    results = []
    eq1 = eq1_distance(rec)
    if rec.body is not None:
        t, x = rec.body.t, rec.body.head_x
        for w in windows:
            adv = _sample(t, x, w.t_end) - _sample(t, x, w.t_start)
            back, backward = _backslide(t, x, w.t_start, w.t_end)
            results.append(
                CycleResult(
                    w.cycle,
                    w.t_start,
                    w.t_end,
                    adv,
                    w.predicted_m,
                    back,
                    "body_state",
                    backward,
                    eq1,
                )
            )
        return results
    if rec.head_range is None:
        raise RecordingError(f"{rec.name or 'recording'}: neither body_state nor head_range")
    r = rec.head_range
    ok = r.valid()
    for w in windows:
        adv = _range_at(r, w.t_start, window) - _range_at(r, w.t_end, window)
        back, backward = _backslide(r.t[ok], -r.range[ok], w.t_start, w.t_end)
        results.append(
            CycleResult(
                w.cycle, w.t_start, w.t_end, adv, w.predicted_m, back, "head_range", backward, eq1
            )
        )
    return results


def head_travel(rec: Recording) -> tuple[np.ndarray, np.ndarray, str]:
    """Head travel since the start of the recording: (t, travel, source)."""
    if rec.body is not None:
        return rec.body.t, rec.body.head_x - rec.body.head_x[0], "body_state"
    if rec.head_range is not None:
        ok = rec.head_range.valid()
        t, r = rec.head_range.t[ok], rec.head_range.range[ok]
        if t.size:
            return t, r[0] - r, "head_range"
    raise RecordingError(f"{rec.name or 'recording'}: neither body_state nor head_range")


def summarise(results: list[CycleResult]) -> dict:
    """Totals and the ratio over the cycles, with each cycle's entry."""
    measured = sum(r.head_advance_m for r in results)
    predicted = sum(r.predicted_m for r in results)
    return {
        "cycles": [r.to_dict() for r in results],
        "total_advance_m": measured,
        "total_predicted_m": predicted,
        "total_loss_m": predicted - measured,
        "total_backward_m": sum(r.backward_m for r in results),
        "ratio": measured / predicted if predicted > 0 else None,
        "source": results[0].source if results else None,
    }
