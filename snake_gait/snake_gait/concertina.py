"""Concertina keyframes: the body shapes the 5-phase cycle moves between.

Body layout, head first (module indices 1..N):

    [head extras][front anchor: f][middle: n][rear anchor: f][tail extras]

Each anchor is a *foot* (the module next to the middle, lying flat on the wall
y = -D/2) followed by f - 1 modules laid onto the anchoring curve, which rises
to the opposite wall (see curves.py). The n middle modules are either

- tilted: a zigzag of modules at +-asin(D/L), each spanning the pipe from wall
  to wall (n even, so both feet sit on the same wall), all linear joints
  retracted; or
- straight: flat on the wall y = -D/2, with the n + 1 linear joints between
  the two feet each protruded by n l / (n + 1) (together n l).

The modules next to every protruding joint are then flat and collinear, so the
protrusion adds to the length along the pipe whichever module of the pair a
linear joint lengthens. With a foot fixed, going from tilted to straight
moves the other foot forward by n (L - L cos asin(D/L) + l): eq. (2) for
m = 2 f + n.

An anchor presses the walls when its curve modules beyond the first tilt
gait.anchor_preload further (the commanded shape would cross a wall, so the
servos push against it), and is released when they tilt
gait.release_clearance less (see AnchorShape.slopes). Neither the foot's
heading nor its joint with the first curve module changes, so pressing or
releasing one anchor does not move the rest of the body.

Heading convention (docs/gait.md, coded once in snake_sim.chain): phi_k is the direction module k points
towards the head, rev_i = phi_{i+1} - phi_i.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum, StrEnum

import numpy as np
from snake_common.params import AnchorCurve as AnchorCurveKind
from snake_common.params import join_joints

from snake_gait.curves import (
    AnchorCurve,
    CurveFit,
    anchor_curve,
    fit_modules,
    modules_per_rise,
    reach_far_wall,
)
from snake_gait.errors import GeometryError
from snake_gait.geometry import Geometry
from snake_gait.params import GaitSettings


class Grip(Enum):
    """How an anchor's curve modules meet the walls (the tilt level of AnchorShape.slopes)."""

    PRESS = "press"  # tilted gait.anchor_preload beyond the walls: the servos push
    TOUCH = "touch"  # on the walls exactly
    RELEASE = "release"  # gait.release_clearance short of them


class Phase(StrEnum):
    """The concertina cycle's phases, in order (gait_state's phase names)."""

    HANDOVER = "handover"
    PUSH = "push"
    ANCHOR_FRONT = "anchor_front"
    RELEASE_REAR = "release_rear"
    PULL = "pull"


@dataclass(frozen=True)
class Layout:
    """0-based module index ranges of the body parts."""

    module_count: int
    head_extra: int
    anchor: int  # f
    middle: int  # n

    @property
    def front(self) -> range:
        """0-based indices of the front anchor's modules."""
        return range(self.head_extra, self.head_extra + self.anchor)

    @property
    def middle_modules(self) -> range:
        """0-based indices of the middle modules."""
        start = self.head_extra + self.anchor
        return range(start, start + self.middle)

    @property
    def rear(self) -> range:
        """0-based indices of the rear anchor's modules."""
        start = self.head_extra + self.anchor + self.middle
        return range(start, start + self.anchor)

    @property
    def front_foot(self) -> int:
        """The front anchor's foot (next to the middle)."""
        return self.front[-1]

    @property
    def rear_foot(self) -> int:
        """The rear anchor's foot (next to the middle)."""
        return self.rear[0]

    @property
    def stroke_joints(self) -> range:
        """0-based joints from the front foot / middle joint to the middle / rear foot one."""
        return range(self.front_foot, self.rear_foot)

    def mask(self, front: bool, rear: bool) -> tuple[bool, ...]:
        """Per module: whether it anchors with the front and/or rear anchor."""
        out = [False] * self.module_count
        for index in self.front if front else ():
            out[index] = True
        for index in self.rear if rear else ():
            out[index] = True
        return tuple(out)


def rise_preference(curve_modules: int, paper: int) -> list[int]:
    """Modules per rise k to try, best first.

    The paper forms the amplitude with `paper` modules (two or more when the pipe
    is wider than a module). That is kept when the anchor can still make a whole
    triangle of such rises (2 k <= f - 1: three wall contacts, self-balanced when
    pressed); a single rise touches the walls twice only and, pressed, levers its
    foot off the wall (in snake_sim it cost up to 2 % of the advance), so then the
    fewest modules that fit the joint limits are tried first.
    """
    whole = [k for k in range(1, curve_modules + 1) if 2 * k <= curve_modules]
    single = [k for k in range(1, curve_modules + 1) if 2 * k > curve_modules]
    preferred = [k for k in whole if k >= paper] + [k for k in whole if k < paper]
    return preferred + single


def layout(geometry: Geometry) -> Layout:
    """The body layout of a geometry: the head extras split evenly around the anchors."""
    extra = geometry.module_count - 2 * geometry.anchor_modules - geometry.middle_modules
    return Layout(
        module_count=geometry.module_count,
        head_extra=(extra + 1) // 2,
        anchor=geometry.anchor_modules,
        middle=geometry.middle_modules,
    )


@dataclass(frozen=True)
class AnchorShape:
    """The anchor's curve modules as laid onto the curve (foot excluded)."""

    curve: AnchorCurve
    fit: CurveFit
    per_rise: int  # k, modules forming the amplitude
    # the first curve module turns with the others when pressing or releasing (an
    # anchor whose only far-wall contact is that module's end, anchor_test)
    turn_first: bool = False

    def slopes(self, level: float) -> np.ndarray:
        """Curve-module slopes with their tilt changed by level (rad; + presses, - releases).

        The first curve module keeps its joint with the foot (when there is more than
        one curve module): a torque there would lever the foot off its wall whenever
        the middle is straight, and turning it would slide the body while the other
        anchor lets go. The modules beyond it tilt further (driving the anchor's far
        end into a wall, which takes the reaction) or less (lifting it off).
        """
        base = self.fit.slopes
        tilt = np.maximum(np.abs(base) + level, 0.0)
        if base.size > 1 and not self.turn_first:
            tilt[0] = abs(base[0])
        return np.sign(base) * tilt

    def crossing(self, level: float, module_length: float, width: float) -> float:
        """How far (m) the shape at this level would cross a wall; > 0 means it presses."""
        rises = np.concatenate([[0.0], np.cumsum(module_length * np.sin(self.slopes(level)))])
        return float(max(np.max(rises) - width, -np.min(rises)))


class ConcertinaShapes:
    """Joint vectors of the concertina body shapes for one geometry and settings."""

    def __init__(self, geometry: Geometry, settings: GaitSettings):
        geometry.check_can_anchor()
        self.geometry = geometry
        self.settings = settings
        self.layout = layout(geometry)
        self.width = geometry.effective_width()
        self.tilt = geometry.tilt()
        self.anchor = self._fit_anchor()

    # construction ---------------------------------------------------------------
    def _fit_anchor(self) -> AnchorShape:
        return fit_anchor(self.geometry, self.settings, self.width)

    # shapes ---------------------------------------------------------------------
    def level(self, state: Grip) -> float:
        """The extra tilt (rad) of the anchor's curve modules for a grip."""
        return {
            Grip.PRESS: self.settings.anchor_preload,
            Grip.TOUCH: 0.0,
            Grip.RELEASE: -self.settings.release_clearance,
        }[state]

    def headings(self, middle_tilted: bool, front: Grip, rear: Grip) -> np.ndarray:
        """phi_k of every module (0-based, head first)."""
        lay = self.layout
        phi = np.zeros(lay.module_count)
        count = lay.anchor - 1
        front_slopes = self.anchor.slopes(self.level(front))
        rear_slopes = self.anchor.slopes(self.level(rear))
        for j in range(count):
            # curve module j + 1 counted outwards from the foot
            phi[lay.front_foot - 1 - j] = front_slopes[j]
            phi[lay.rear_foot + 1 + j] = -rear_slopes[j]
        if middle_tilted:
            for i, index in enumerate(lay.middle_modules, start=1):
                phi[index] = (-1.0) ** i * self.tilt
        return phi

    def protrusions(self, middle_tilted: bool) -> np.ndarray:
        """lin_1..lin_{N-1}: the stroke joints protruded when the middle is straight."""
        lin = np.zeros(self.layout.module_count - 1)
        if not middle_tilted:
            n = self.layout.middle
            lin[list(self.layout.stroke_joints)] = n * self.geometry.linear_protrusion / (n + 1)
        return lin

    def q(self, middle_tilted: bool, front: Grip, rear: Grip) -> np.ndarray:
        """The joint vector [rev_1..rev_{N-1}, lin_1..lin_{N-1}] of a shape."""
        phi = self.headings(middle_tilted, front, rear)
        return np.array(join_joints(phi[1:] - phi[:-1], self.protrusions(middle_tilted)))

    def cycle_gain(self) -> float:
        """n (L (1 - cos asin(D/L)) + l): what one cycle moves the body forward."""
        g = self.geometry
        return g.middle_modules * (
            g.module_length * (1.0 - math.cos(self.tilt)) + g.linear_protrusion
        )


def fit_anchor(
    geometry: Geometry, settings: GaitSettings, width: float, turn_first: bool = False
) -> AnchorShape:
    """The anchor's f - 1 curve modules fitted to gait.anchor_curve (least squares),
    scaled to reach the far wall; GeometryError says why no fit can anchor."""
    g, s = geometry, settings
    count = g.anchor_modules - 1
    lengths = [g.module_length] * count
    reasons = []
    choices = rise_preference(count, modules_per_rise(g.pipe_width, g.module_length))
    if s.anchor_curve != AnchorCurveKind.TRIANGULAR:
        choices = choices[:1]  # only the triangle's frequency follows the modules
    for per_rise in choices:
        try:
            curve = anchor_curve(s.anchor_curve, width, g.module_length, per_rise, s.curve)
            fit = reach_far_wall(fit_modules(curve, lengths), lengths, width)
        except GeometryError as exc:
            reasons.append(f"k = {per_rise}: {exc}")
            continue
        shape = AnchorShape(curve, fit, per_rise, turn_first)
        if s.anchor_preload > 0.0 and (
            shape.crossing(s.anchor_preload, g.module_length, width) <= 0.0
        ):
            reasons.append(
                f"k = {per_rise}: even pressed by {s.anchor_preload:.4g} rad the anchor "
                "does not reach into a wall"
            )
            continue
        worst = _worst_joint(shape, settings)
        if worst > g.revolute_limit:
            reasons.append(
                f"k = {per_rise}: anchor joint angle {worst:.4g} rad > robot.revolute_limit "
                f"{g.revolute_limit:.4g} rad"
            )
            continue
        return shape
    raise GeometryError(
        f"no {s.anchor_curve} anchor of f = {g.anchor_modules} modules (L = "
        f"{g.module_length:.4g} m) fits D = {width:.4g} m with preload "
        f"{s.anchor_preload:.4g} rad: " + "; ".join(reasons or ["f - 1 < modules per rise"])
    )


def _worst_joint(shape: AnchorShape, settings: GaitSettings) -> float:
    worst = 0.0
    for level in (settings.anchor_preload, -settings.release_clearance, 0.0):
        headings = np.concatenate([[0.0], shape.slopes(level)])
        worst = max(worst, float(np.max(np.abs(np.diff(headings)))))
    return worst


# (name, middle tilted at the end, front state, rear state, anchored front, anchored rear)
CYCLE = (
    (Phase.HANDOVER, True, Grip.RELEASE, Grip.PRESS, True, True),
    (Phase.PUSH, False, Grip.RELEASE, Grip.PRESS, False, True),
    (Phase.ANCHOR_FRONT, False, Grip.PRESS, Grip.PRESS, True, True),
    (Phase.RELEASE_REAR, False, Grip.PRESS, Grip.RELEASE, True, False),
    (Phase.PULL, True, Grip.PRESS, Grip.RELEASE, True, False),
)
START = (True, Grip.PRESS, Grip.RELEASE)  # the cycle starts (and ends) where Phase.PULL ends
