"""Validation of joint commands: a refused command changes nothing.

The check itself is snake_common.joint_commands (shared with the bus driver);
this module turns its verdict into the simulator's arrays or CommandError.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from snake_common.joint_commands import JointBounds, check

from snake_sim.errors import CommandError


def validate(
    names: Sequence[str],
    positions: Sequence[float],
    joint_names: Sequence[str],
    revolute_limit: float,
    stroke: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(revolute, linear) setpoints in joint order, or CommandError with the reason.

    CommandError.kind is the joint_commands.Reason (a str) the simulator
    counts in its diagnostics.
    """
    verdict = check(names, positions, (), joint_names, JointBounds(revolute_limit, stroke))
    if not verdict.accepted:
        raise CommandError(verdict.reason, verdict.message)
    return np.array(verdict.revolute), np.array(verdict.linear)
