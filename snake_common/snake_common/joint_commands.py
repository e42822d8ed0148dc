"""The one check of a joint command, shared by the simulator and the bus driver.

A command names every joint exactly once (a partial command would leave the
robot's shape half old, half new), in any order, with finite positions inside
the joint limits and, where velocities are given, speeds within the speed
limits. check() returns the positions in joint order, or the reason it refused
them; each package raises its own exception from that reason.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from snake_common.params import split_joints

# A setpoint on a limit computed in floating point may exceed it by rounding
# (a planner's 0.05 computed as 0.05000000000000001): clamped, not refused.
LIMIT_SLACK = 1e-9  # rad or m
SPEED_SLACK = 1e-6  # relative


class Reason(StrEnum):
    """Why a command was refused (the names kinematic_sim counts in its diagnostics)."""

    LENGTH_MISMATCH = "length_mismatch"
    UNKNOWN_JOINT = "unknown_joint"
    DUPLICATE_JOINT = "duplicate_joint"
    MISSING_JOINT = "missing_joint"
    NOT_FINITE = "not_finite"
    BEYOND_LIMITS = "beyond_limits"
    BEYOND_SPEED = "beyond_speed"


@dataclass(frozen=True)
class JointBounds:
    """Position limits (revolute |q| <= revolute_limit, linear 0..stroke) and speed limits."""

    revolute_limit: float
    stroke: float
    revolute_speed: float = math.inf
    linear_speed: float = math.inf


@dataclass(frozen=True)
class Verdict:
    """Accepted positions (revolute, linear blocks, clamped onto the limits), or why not."""

    revolute: tuple[float, ...] = ()
    linear: tuple[float, ...] = ()
    reason: Reason | None = None
    message: str = ""

    @property
    def accepted(self) -> bool:
        """Whether the command passed (no reason to reject it)."""
        return self.reason is None


def _refuse(reason: Reason, message: str) -> Verdict:
    return Verdict(reason=reason, message=message)


def check(
    names: Sequence[str],
    positions: Sequence[float],
    velocities: Sequence[float],
    joint_names: Sequence[str],
    bounds: JointBounds,
) -> Verdict:
    """Check one command against the joints joint_names lists; velocities may be empty."""
    names, positions, velocities = list(names), list(positions), list(velocities)
    if len(names) != len(positions):
        return _refuse(Reason.LENGTH_MISMATCH, f"{len(names)} names but {len(positions)} positions")
    if velocities and len(velocities) != len(names):
        return _refuse(
            Reason.LENGTH_MISMATCH, f"{len(names)} names but {len(velocities)} velocities"
        )
    known = set(joint_names)
    unknown = [n for n in names if n not in known]
    if unknown:
        return _refuse(Reason.UNKNOWN_JOINT, f"unknown joint(s) {', '.join(unknown[:5])}")
    if len(set(names)) != len(names):
        return _refuse(Reason.DUPLICATE_JOINT, "a joint is named twice")
    given = set(names)
    missing = [n for n in joint_names if n not in given]
    if missing:
        return _refuse(Reason.MISSING_JOINT, f"missing joint(s) {', '.join(missing[:5])}")
    by_name = dict(zip(names, positions, strict=True))
    speeds = dict(zip(names, velocities, strict=True)) if velocities else {}
    revolute_names, _ = split_joints(list(joint_names))
    revolute_set = set(revolute_names)
    values = []
    for name in joint_names:
        q = float(by_name[name])
        is_rev = name in revolute_set
        lo, hi = (-bounds.revolute_limit, bounds.revolute_limit) if is_rev else (0.0, bounds.stroke)
        if not math.isfinite(q):
            return _refuse(Reason.NOT_FINITE, f"{name}: position {q} is not finite")
        if not lo - LIMIT_SLACK <= q <= hi + LIMIT_SLACK:
            return _refuse(Reason.BEYOND_LIMITS, f"{name}: position {q} outside [{lo}, {hi}]")
        if name in speeds:
            v = float(speeds[name])
            vmax = bounds.revolute_speed if is_rev else bounds.linear_speed
            if not math.isfinite(v):
                return _refuse(Reason.NOT_FINITE, f"{name}: velocity {v} is not finite")
            if abs(v) > vmax * (1 + SPEED_SLACK):
                return _refuse(
                    Reason.BEYOND_SPEED, f"{name}: velocity {v} beyond the speed limit {vmax}"
                )
        values.append(min(max(q, lo), hi))
    revolute, linear = split_joints(values)
    return Verdict(tuple(revolute), tuple(linear))
