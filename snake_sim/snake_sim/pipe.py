"""Pipe cross-sections: lateral clearance of the module centreline and contact normals.

Both pipes confine the centreline points of the link model (the joint points)
laterally to |y| <= D/2. The floor and wall normal forces that friction acts on
follow from the shape (docs/kinematic_sim.md, "Pipe models"):

rectangular (width d): flat floor and vertical side walls. D = d - w (eq. 3).
  Floor normal = weight * cos(slope); wall normal = the lateral force lambda.

circular (diameter d = 2R): the flat-bottomed module (width w) rests on its two
  lower edges in the tube, at height e0 = R - sqrt(R^2 - (w/2)^2) above the
  lowest line; each edge normal is inclined by gamma = asin(w/d) from vertical,
  so the support normals sum to weight cos(slope) / cos(gamma) (V-groove wedge).
  Pushed sideways, the module meets the curved wall with its side at mid-height
  h_c = e0 + h/2, where the half-chord is c = sqrt(h_c (d - h_c)): D = 2c - w.
  There the wall normal points to the axis, inclined by beta from horizontal
  with sin(beta) = (R - h_c)/R. A lateral push lambda needs a wall normal
  lambda/cos(beta) (wedge effect) whose vertical part lambda tan(beta) lifts the
  module (beta > 0, contact below the axis) and unloads the support. If the lift
  exceeds the weight, the module rides up the wall until the contact normal
  carries both: wall normal = sqrt(lambda^2 + W^2), support normal = 0.
  A module fits when its top corners stay inside the tube as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from snake_common.params import PipeShape, names

from snake_common import pipe_geometry
from snake_sim.errors import ConfigError
from snake_sim.tube import Section, TubeModel

SHAPES = pipe_geometry.SHAPES


@dataclass(frozen=True)
class Pipe:
    """The pipe's shape, size and slope, and how a module sits in it."""

    shape: str
    diameter: float
    slope_deg: float
    module_width: float
    module_height: float
    tube_model: str = TubeModel.WEDGE.value  # how the circular tube holds a module

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ConfigError(f"pipe.shape {self.shape!r} is not one of {', '.join(SHAPES)}")
        if self.tube_model not in names(TubeModel):
            raise ConfigError(
                f"sim.tube_model {self.tube_model!r} is not one of {', '.join(names(TubeModel))}"
            )
        if not (self.fits and self.clearance > 0):
            raise ConfigError(
                f"a module of width {self.module_width} m does not fit a {self.shape} pipe of "
                f"{self.diameter} m (lateral clearance {self.clearance:.4f} m)"
            )
        if self.rolls:
            self.section  # noqa: B018 - validates that the section can roll

    @property
    def rolls(self) -> bool:
        """The modules roll on their lower corners (tube.py) instead of the wedge below."""
        return self.shape == PipeShape.CIRCULAR and self.tube_model == TubeModel.ROLL

    @property
    def section(self) -> Section:
        """The module's cross-section in the tube (ConfigError if it cannot roll)."""
        return Section.of(self.diameter, self.module_width, self.module_height)

    @property
    def slope(self) -> float:
        """The pipe's slope, rad."""
        return math.radians(self.slope_deg)

    @property
    def radius(self) -> float:
        """Half the diameter, m."""
        return 0.5 * self.diameter

    @property
    def support_height(self) -> float:
        """e0: height of the module's bottom above the pipe's lowest line."""
        return pipe_geometry.support_height(self.shape, self.diameter, self.module_width)

    @property
    def contact_height(self) -> float:
        """Height of the lateral wall contact above the lowest line (at most the axis,
        where the tube is widest)."""
        return pipe_geometry.contact_height(
            self.shape, self.diameter, self.module_width, self.module_height
        )

    @property
    def fits(self) -> bool:
        """Whether a module fits the cross-section."""
        if self.shape == PipeShape.RECTANGULAR:
            return self.module_width < self.diameter
        r, half_w = self.radius, 0.5 * self.module_width
        top = self.support_height + self.module_height - r  # top corners above the axis
        return half_w < r and half_w**2 + top**2 <= r * r

    @property
    def clearance(self) -> float:
        """D: lateral range of the centreline (the link model's pipe width)."""
        return pipe_geometry.lateral_clearance(
            self.shape, self.diameter, self.module_width, self.module_height
        )

    @property
    def wall_incline(self) -> float:
        """beta: wall normal above horizontal at the contact (0 for flat walls)."""
        if self.shape == PipeShape.RECTANGULAR:
            return 0.0
        return math.asin(max(-1.0, min(1.0, (self.radius - self.contact_height) / self.radius)))

    @property
    def support_factor(self) -> float:
        """Sum of support normals per unit of supported load (1/cos gamma in the tube)."""
        if self.shape == PipeShape.RECTANGULAR:
            return 1.0
        return 1.0 / math.cos(math.asin(min(1.0, self.module_width / self.diameter)))

    def normal_forces(
        self, weight_normal: np.ndarray, wall_lateral: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(support normal, wall normal) per module from the weight component
        normal to the floor and the lateral wall force lambda taken by the module."""
        weight_normal = np.asarray(weight_normal, dtype=float)
        wall_lateral = np.asarray(wall_lateral, dtype=float)
        beta = self.wall_incline
        lift = wall_lateral * math.tan(beta)
        support = np.maximum(weight_normal - lift, 0.0) * self.support_factor
        wall = wall_lateral / math.cos(beta)
        riding = lift > weight_normal
        wall = np.where(riding, np.hypot(wall_lateral, weight_normal), wall)
        return support, wall
