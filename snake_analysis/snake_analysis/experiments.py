"""The paper's four experiments as runs of the graph (what to set, what to drive).

Pure plan: parameters and drive profiles as data and small functions; the
rclpy side (experiment_node) and the processes (runner) execute them.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from snake_common.params import AnchorCurve, PipeShape, Surface, names

# The paper's friction and stability experiments run every surface, curve and pipe.
SURFACES = names(Surface)
STABILITY_CURVES = names(AnchorCurve)
STABILITY_SLOPES = (0.0, 10.0, 20.0, 30.0, 40.0)
STABILITY_PIPES = names(PipeShape)
STABILITY_VOLTAGES = (4.0, 8.0)
# The paper's stability set-up: eight modules, the rear four anchoring
# (snake_gait anchor_test pattern, docs/gait.md); one push by default.
STABILITY_MODULES = 8
STABILITY_ANCHOR_MODULES = 4
STABILITY_PUSHES = 1
# The extended protocol: 0.01-0.5 mm/s for the low-speed regime, then up to just
# below the L12's 13 mm/s; none at the stiction band's edge v_b = 1 mm/s, where a
# level's measured speed would fall on either side of it (friction.py).
FRICTION_SPEEDS_MM_S = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 2.0, 3.0, 4.5, 6.0, 8.0, 10.0, 12.0)
# The calibration run: the same profile without contact load (on the robot: the
# head module lifted), so the current is the actuator's no-load current.
NO_LOAD = {
    "pipe.surface": "dry",
    "friction.model": "coulomb",
    "friction.mu_coulomb": 0.0,
    "friction.mu_static": 0.0,
    "friction.mu_viscous": 0.0,
}
FRICTION_MODULES = 4
# The creep test (snake_analysis.creep): the robot held on a slope below break-away.
# 3 deg: tan = 0.052, below every preset's mu_c (0.08 the lowest), so no preset slides.
CREEP_SLOPE_DEG = 3.0
# The protocol's duration: 60 s at the head sensor's 2 mm noise give the creep speed to
# about 2 % for w = 0.2 mm/s; 0 (the default of snake-experiment) runs no creep test.
CREEP_PROTOCOL_S = 60.0
# Where the simulated pipe's end is for the creep run: within the head sensor's range
# (sim.range_min 0.1 to sim.range_max 0.8 m) of the head's front at sim.start_x 0.
CREEP_PIPE_END_M = 0.4


def creep_params(params: dict, slope_deg: float) -> dict:
    """The creep run's parameters: the friction run's, tilted; the sim's pipe end in
    the head sensor's range unless the user placed it."""
    if not (math.isfinite(slope_deg) and 0.0 < slope_deg < 90.0):
        raise ValueError(f"the creep test's slope must be in (0, 90) deg, got {slope_deg}")
    return {"sim.obstacle_x": CREEP_PIPE_END_M, **params, "pipe.slope_deg": float(slope_deg)}


RECTILINEAR_PROTRUSION = 0.04  # m, the paper's 40 mm


@dataclass(frozen=True)
class Segment:
    """The head's linear joint from start to end at constant speed (m, m/s)."""

    start: float
    end: float
    speed: float

    @property
    def duration(self) -> float:
        """Seconds the segment takes at its speed."""
        return abs(self.end - self.start) / self.speed


@dataclass(frozen=True)
class FrictionProfile:
    """Out and back at every speed, with a short rest between segments."""

    segments: tuple[Segment, ...]
    rest_s: float = 0.2

    @classmethod
    def build(
        cls,
        speeds_m_s: Sequence[float],
        stroke: float,
        rest_s: float = 0.2,
        max_segment_s: float = 4.0,
    ):
        """Segments sweeping the stroke at each speed, rests between them."""
        if not speeds_m_s:
            raise ValueError("no friction speeds")
        if any(not (s > 0 and math.isfinite(s)) for s in speeds_m_s):
            raise ValueError("friction speeds must be positive and finite")
        low, high = 0.1 * stroke, 0.9 * stroke
        segs = []
        for v in speeds_m_s:
            # Slow speeds use a shorter travel so that a segment takes at most max_segment_s.
            travel = min(high - low, max_segment_s * v)
            segs.append(Segment(low, low + travel, v))
            segs.append(Segment(low + travel, low, v))
        return cls(tuple(segs), rest_s)

    @property
    def duration(self) -> float:
        """Seconds the whole profile takes, rests included."""
        return self.rest_s + sum(s.duration + self.rest_s for s in self.segments)

    def position(self, t: float) -> float:
        """Setpoint of the head's linear joint t seconds after the start."""
        if not self.segments:
            return 0.0
        t -= self.rest_s
        pos = self.segments[0].start
        for seg in self.segments:
            if t <= 0:
                return pos
            if t < seg.duration:
                direction = 1.0 if seg.end > seg.start else -1.0
                return seg.start + direction * seg.speed * t
            t -= seg.duration
            pos = seg.end
            if t < self.rest_s:
                return pos
            t -= self.rest_s
        return pos

    def positions(self, t: np.ndarray) -> np.ndarray:
        """The profile's position at each time of t."""
        return np.array([self.position(float(x)) for x in np.asarray(t).ravel()])


@dataclass(frozen=True)
class Condition:
    """One condition of the stability sweep: pipe shape, slope, supply voltage, anchoring curve."""

    pipe: str
    slope_deg: float
    voltage: float
    curve: str

    @property
    def name(self) -> str:
        """The condition's bag name: pipe, slope, voltage, curve."""
        return f"{self.pipe}_{self.slope_deg:g}deg_{self.voltage:g}V_{self.curve}"

    def params(self) -> dict:
        """The parameters that set this condition for every node."""
        return {
            "pipe.shape": self.pipe,
            "pipe.slope_deg": float(self.slope_deg),
            "supply_voltage": float(self.voltage),
            "gait.anchor_curve": self.curve,
            "gait.pattern": "anchor_test",
            "robot.module_count": STABILITY_MODULES,
            "gait.anchor_modules": STABILITY_ANCHOR_MODULES,
        }

    def to_dict(self) -> dict:
        """The condition as the summary's JSON entry."""
        return {
            "pipe": self.pipe,
            "slope_deg": float(self.slope_deg),
            "voltage": float(self.voltage),
            "curve": self.curve,
        }


def stability_conditions(
    curves: Sequence[str] = STABILITY_CURVES,
    slopes: Sequence[float] = STABILITY_SLOPES,
    pipes: Sequence[str] = STABILITY_PIPES,
    voltages: Sequence[float] = STABILITY_VOLTAGES,
) -> list[Condition]:
    """The sweep in the order of the figure: pipe, slope, voltage, curve."""
    return [
        Condition(p, float(s), float(v), c)
        for p, s, v, c in itertools.product(pipes, slopes, voltages, curves)
    ]
