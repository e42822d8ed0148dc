"""Cross-section geometry of a module in a pipe: the one lateral clearance.

D, the lateral range of the module centreline (eq. (3) of docs/gait.md for a
rectangular pipe), is what the gait plans its anchor angles for, what the
simulator confines the body to and what the analyses predict eq. (1) with.
It is computed here and nowhere else (docs/sim.md, "Pipes").

rectangular (width d): flat floor, vertical walls, D = d - w.
circular (diameter d = 2R): the flat-bottomed module (width w, height h)
  rests on its two lower edges at e0 = R - sqrt(R^2 - (w/2)^2) above the
  lowest line and meets the curved wall with its side at mid-height
  h_c = min(e0 + h/2, R), where the half-chord is sqrt(h_c (d - h_c)):
  D = 2 sqrt(h_c (d - h_c)) - w.
"""

from __future__ import annotations

import math

from snake_common.params import PipeShape, names

SHAPES = names(PipeShape)


def support_height(shape: str, diameter: float, module_width: float) -> float:
    """e0: height of the module's bottom above the pipe's lowest line."""
    _check_shape(shape)
    if shape == PipeShape.RECTANGULAR:
        return 0.0
    r, half_w = 0.5 * diameter, 0.5 * module_width
    return r - math.sqrt(max(r * r - half_w * half_w, 0.0))


def contact_height(shape: str, diameter: float, module_width: float, module_height: float) -> float:
    """Height of the side contact above the lowest line (at most the axis, where a
    tube is widest); mid-height of the module in a rectangular pipe."""
    e0 = support_height(shape, diameter, module_width)
    if shape == PipeShape.RECTANGULAR:
        return 0.5 * module_height
    return min(e0 + 0.5 * module_height, 0.5 * diameter)


def lateral_clearance(
    shape: str, diameter: float, module_width: float, module_height: float
) -> float:
    """D, m: lateral range of the module centreline; <= 0 when the module does not fit."""
    _check_shape(shape)
    if module_width >= diameter:
        return diameter - module_width
    if shape == PipeShape.RECTANGULAR:
        return diameter - module_width
    h = contact_height(shape, diameter, module_width, module_height)
    return 2.0 * math.sqrt(h * (diameter - h)) - module_width


def _check_shape(shape: str) -> None:
    if shape not in SHAPES:
        raise ValueError(f"pipe.shape {shape!r} is not one of {', '.join(SHAPES)}")
