"""Time series of one recorded run, as numpy arrays (what the analyses consume).

conversions.py fills these from bag messages; tests build them from known laws.
Times are seconds (float) of the message header stamps (sim time in simulation).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class RecordingError(ValueError):
    """A recording that lacks what an analysis needs, or has inconsistent arrays."""


def _check_lengths(name: str, t: np.ndarray, **arrays: np.ndarray) -> None:
    if t.ndim != 1:
        raise RecordingError(f"{name}: time must be 1-D")
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise RecordingError(f"{name}: time stamps go backwards")
    for key, arr in arrays.items():
        if arr.shape[0] != t.size:
            raise RecordingError(f"{name}.{key}: {arr.shape[0]} rows for {t.size} stamps")


@dataclass
class GaitSeries:
    """gait_state: which cycle and phase runs, which modules are anchored."""

    t: np.ndarray
    cycle: np.ndarray  # 0 = idle
    phase: np.ndarray  # 0 = idle
    phase_count: np.ndarray
    phase_progress: np.ndarray
    anchored: np.ndarray  # (T, N) bool, head first
    predicted: np.ndarray  # m per cycle (eq. 1/2)
    pattern: list[str] = field(default_factory=list)
    anchor_curve: list[str] = field(default_factory=list)
    # (T, N) AnchorRole values ("none", "front", "rear"), head first; "" where a sample
    # has none (idle, or a bag recorded before gait_state carried anchor_role)
    anchor_role: np.ndarray | None = None

    def __post_init__(self):
        _check_lengths(
            "gait_state",
            self.t,
            cycle=self.cycle,
            phase=self.phase,
            phase_progress=self.phase_progress,
            anchored=self.anchored,
            predicted=self.predicted,
        )


@dataclass
class BodySeries:
    """body_state: the simulator's ground truth in the pipe frame."""

    t: np.ndarray
    positions: np.ndarray  # (T, N, 3) m
    head_x: np.ndarray  # (T,) m
    normal_force: np.ndarray  # (T, N) N, wall normal force
    friction_force: np.ndarray  # (T, N) N, along x
    velocity: np.ndarray  # (T, N) m/s along x
    headings: np.ndarray | None = None  # (T, N) rad
    support_force: np.ndarray | None = None  # (T, N) N, floor normal force

    def __post_init__(self):
        _check_lengths(
            "body_state",
            self.t,
            positions=self.positions,
            head_x=self.head_x,
            normal_force=self.normal_force,
            friction_force=self.friction_force,
            velocity=self.velocity,
            **({} if self.support_force is None else {"support_force": self.support_force}),
        )


@dataclass
class RangeSeries:
    """head_range: distance from the head's sensor to what is ahead, m."""

    t: np.ndarray
    range: np.ndarray
    min_range: float = 0.0
    max_range: float = float("inf")

    def __post_init__(self):
        _check_lengths("head_range", self.t, range=self.range)

    def valid(self) -> np.ndarray:
        """Per sample: a finite reading within the sensor's range."""
        r = self.range
        return np.isfinite(r) & (r >= self.min_range) & (r <= self.max_range)


@dataclass
class ModuleSeries:
    """module_states: the per-module bus values (what the real robot reports)."""

    t: np.ndarray
    current: np.ndarray  # (T, N) A
    supply_voltage: np.ndarray  # (T, N) V
    linear_position: np.ndarray  # (T, N) m
    revolute_position: np.ndarray  # (T, N) rad

    def __post_init__(self):
        _check_lengths(
            "module_states",
            self.t,
            current=self.current,
            supply_voltage=self.supply_voltage,
            linear_position=self.linear_position,
            revolute_position=self.revolute_position,
        )


@dataclass
class JointSeries:
    """joint_states or joint_commands by joint name."""

    t: np.ndarray
    names: list[str]
    position: np.ndarray  # (T, J)
    velocity: np.ndarray  # (T, J), NaN where not sent
    effort: np.ndarray | None = None  # (T, J): N m / N, None when never sent

    def __post_init__(self):
        extra = {} if self.effort is None else {"effort": self.effort}
        _check_lengths("joints", self.t, position=self.position, velocity=self.velocity, **extra)

    def column(self, name: str) -> int:
        """The column of a joint; RecordingError if it was not recorded."""
        try:
            return self.names.index(name)
        except ValueError:
            raise RecordingError(f"joint {name!r} not in the recording") from None


@dataclass
class Recording:
    """Everything one bag holds that the analyses use; absent topics are None."""

    name: str = ""
    gait: GaitSeries | None = None
    body: BodySeries | None = None
    head_range: RangeSeries | None = None
    modules: ModuleSeries | None = None
    joint_states: JointSeries | None = None
    joint_commands: JointSeries | None = None
    parameters: dict = field(default_factory=dict)  # what the run was started with, if known
    parameters_error: str = ""  # why the bag's stored parameters could not be read, if so
    # Table defaults the analyses took for parameters the bag does not hold (run_parameters.py).
    assumed: dict = field(default_factory=dict)
    condition: dict = field(default_factory=dict)  # the experiment's condition record, if any

    def require(self, *names: str) -> None:
        """RecordingError naming the series (attributes) the recording lacks."""
        missing = [n for n in names if getattr(self, n) is None]
        if missing:
            raise RecordingError(f"{self.name or 'recording'}: no {', '.join(missing)} data")
