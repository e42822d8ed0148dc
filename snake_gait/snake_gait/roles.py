"""Anchor roles: which anchoring group of a pattern a module belongs to.

gait_state publishes them (GaitState.anchor_role) so that an analysis reads
which modules anchor instead of guessing it from the body's halves.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import StrEnum


class AnchorRole(StrEnum):
    """gait_state's anchor_role of a module: the anchoring group it belongs to."""

    NONE = "none"  # in no anchoring group (rectilinear, a concertina's middle)
    FRONT = "front"  # the front group (concertina)
    REAR = "rear"  # the rear group: the anchor the front pushes off


def roles(module_count: int, front: Iterable[int] = (), rear: Iterable[int] = ()):
    """Per module (0-based, head first) its role, from the groups' module indices."""
    out = [AnchorRole.NONE] * module_count
    for index in front:
        out[index] = AnchorRole.FRONT
    for index in rear:
        out[index] = AnchorRole.REAR
    return tuple(out)
