"""Anchor test: the paper's stability set-up as a gait pattern (docs/gait.md).

Body, head first: [free: N - f][anchor: f]. The rear f modules anchor: the foot
(module N - f + 1, next to the free part) lies flat on the wall y = -D/2 and
the f - 1 modules behind it are fitted to gait.anchor_curve (least squares,
curves.fit_modules), scaled to span the pipe and pressed into the walls by
gait.anchor_preload (every curve module turns, the first included: an anchor
whose only far-wall contact is the first module's end presses there). The free
modules lie straight on the foot's wall.

One cycle is one push, so the number of pushes is the Locomote goal's cycles:

- push: every linear joint from the head to the foot (N - f of them) protrudes
  by l = gait.linear_protrusion; the free part moves forward by (N - f) l and the
  anchor takes the reaction of its floor friction (and, on a slope, its weight);
- return: they retract; the anchor takes the opposite load.

The anchor is pressed through both phases; plan.transition (the approach)
forms it from whatever pose the robot is in, with no module counted as anchored.
The head ends each cycle where it began, so the predicted advance is 0.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from snake_common.params import join_joints, names

from snake_gait.concertina import AnchorShape, Grip, fit_anchor
from snake_gait.errors import GeometryError
from snake_gait.geometry import Geometry
from snake_gait.params import GaitSettings


class Phase(StrEnum):
    """The anchor test's phases, in order (gait_state's phase names)."""

    PUSH = "push"
    RETURN = "return"


class AnchorTestShapes:
    """Joint vectors of the anchor test for one geometry and settings."""

    def __init__(self, geometry: Geometry, settings: GaitSettings):
        geometry.check_fits_pipe()
        f, n = geometry.anchor_modules, geometry.module_count
        if f < 2:
            raise GeometryError(
                f"f = {f}: the anchor needs a foot on the wall and at least one module "
                "reaching the opposite wall"
            )
        if n - f < 1:
            raise GeometryError(f"N = {n} modules leave no free module in front of f = {f}")
        self.geometry = geometry
        self.settings = settings
        self.width = geometry.effective_width()
        self.foot = n - f  # 0-based module index
        self.anchor: AnchorShape = fit_anchor(geometry, settings, self.width, turn_first=True)

    def level(self, state: Grip) -> float:
        """The extra tilt (rad) of the anchor's curve modules: pressed or touching."""
        return self.settings.anchor_preload if state == Grip.PRESS else 0.0

    def headings(self, state: Grip) -> np.ndarray:
        """phi_k of every module (0-based, head first): the free part straight."""
        phi = np.zeros(self.geometry.module_count)
        for j, slope in enumerate(self.anchor.slopes(self.level(state))):
            phi[self.foot + 1 + j] = -slope  # mirrored as the concertina's rear anchor
        return phi

    def q(self, protruded: bool, state: Grip = Grip.PRESS) -> np.ndarray:
        """[rev_1..rev_{N-1}, lin_1..lin_{N-1}] with the free part protruded or not."""
        phi = self.headings(state)
        lin = np.zeros(self.geometry.module_count - 1)
        if protruded:
            lin[: self.foot] = self.geometry.linear_protrusion
        return np.array(join_joints(phi[1:] - phi[:-1], lin))

    @property
    def rear(self) -> range:
        """0-based indices of the anchoring rear modules (the foot first)."""
        return range(self.foot, self.geometry.module_count)

    def anchored(self) -> tuple[bool, ...]:
        """Per module (head first): whether it anchors (the rear f)."""
        return tuple(i in self.rear for i in range(self.geometry.module_count))


def keyframes(shapes: AnchorTestShapes):
    """(joint vectors at the phase boundaries, names, anchored masks, the same at the
    touch level (plain), where pressing joints stop at the walls (reach))."""
    ends = (False, True, False)
    frames = [shapes.q(p) for p in ends]
    touch = [shapes.q(p, Grip.TOUCH) for p in ends]
    mask = shapes.anchored()
    return frames, list(names(Phase)), [mask] * len(Phase), touch, touch
