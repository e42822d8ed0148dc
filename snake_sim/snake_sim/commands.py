"""Validation of joint commands: a refused command changes nothing."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from snake_sim.errors import CommandError

LIMIT_TOLERANCE = 1e-9  # rad or m


def validate(
    names: Sequence[str],
    positions: Sequence[float],
    joint_names: Sequence[str],
    revolute_limit: float,
    stroke: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(revolute, linear) setpoints in joint order, or CommandError with the reason.

    Every joint must be named exactly once (a partial command would leave the
    robot's shape half old, half new), every position finite and within its
    limits.
    """
    names = list(names)
    positions = list(positions)
    if len(names) != len(positions):
        raise CommandError("length_mismatch", f"{len(names)} names but {len(positions)} positions")
    known = set(joint_names)
    unknown = [n for n in names if n not in known]
    if unknown:
        raise CommandError("unknown_joint", f"unknown joint(s): {', '.join(unknown[:5])}")
    if len(set(names)) != len(names):
        raise CommandError("duplicate_joint", "a joint is named more than once")
    missing = [n for n in joint_names if n not in set(names)]
    if missing:
        raise CommandError("missing_joint", f"missing joint(s): {', '.join(missing[:5])}")
    by_name = dict(zip(names, positions, strict=True))
    values = np.array([float(by_name[n]) for n in joint_names])
    if not all(math.isfinite(v) for v in values):
        raise CommandError("not_finite", "a position is NaN or infinite")
    half = len(joint_names) // 2
    rev, lin = values[:half], values[half:]
    # A setpoint on a limit computed in floating point may exceed it by rounding.
    tol = LIMIT_TOLERANCE
    if np.any(np.abs(rev) > revolute_limit + tol):
        raise CommandError("beyond_limits", f"revolute setpoint beyond +-{revolute_limit:.4f} rad")
    if np.any(lin < -tol) or np.any(lin > stroke + tol):
        raise CommandError("beyond_limits", f"linear setpoint outside [0, {stroke}] m")
    return np.clip(rev, -revolute_limit, revolute_limit), np.clip(lin, 0.0, stroke)
