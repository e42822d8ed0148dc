"""The exceptions snake_gait raises; GaitError is the root."""

from __future__ import annotations


class GaitError(ValueError):
    """Root of every snake_gait error (a ValueError: the input was unusable)."""


class GeometryError(GaitError):
    """Geometry that cannot anchor or that a gait cannot use; the message names the values."""


class LimitError(GaitError):
    """A keyframe or a requested phase duration that would exceed a joint or speed limit."""
