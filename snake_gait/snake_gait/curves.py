"""Anchoring curves (eq. 9-12) scaled to the pipe, and laying modules onto them.

Every curve is a continuous planar curve in "anchor coordinates": s runs along
the pipe away from the middle of the robot, y across it (the module
centrelines have y in [-D/2, D/2]). Each starts at s = 0 on the wall
y = -D/2 (where the anchor's foot module ends), rises to the opposite wall
y = +D/2 at s = P and (the periodic ones) comes back to -D/2 at 2P.

- triangular, eq. (9): sigma(t) = 8/pi^2 (sin wt - sin 3wt / 9 + sin 5wt / 25 - ...),
  truncated after `terms` terms and divided by its peak so that it touches
  both walls; w = pi / P is set by the module length (longer module, lower w).
- cycloid, eq. (10)/(11): x = r t - d sin t, y = r - d cos t; ratio = d / r
  (d < r shortens the cusps into a smooth curve, d > r expands them into
  loops), y scaled to D and x so that the rise from wall to wall takes P.
- gaussian, eq. (12): sigma(x) = a exp(-(x - b)^2 / (2 c^2)) with a = D,
  b = P and c = sharpness * P, less its height at s = 0 and scaled back to D,
  so that it starts on the wall -D/2 (and stays on it beyond 2P).

P = k L cos(asin(D / (k L))) is the along-pipe length of k modules of length
L rising straight from wall to wall: the amplitude is formed by k modules
(see concertina.rise_preference for the choice of k).

lay_modules() puts the joints on the curve: the first joint at s = 0, each
next one where the curve is one module length (L plus that module's linear
extension) away from the previous one, and reports how far the straight
modules depart from the curve (the fit error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from snake_gait.errors import GeometryError

CURVES = ("triangular", "cycloid", "gaussian")


@dataclass(frozen=True)
class AnchorCurve:
    """A curve in anchor coordinates, parametrised by u >= 0 (u = 0 at s = 0)."""

    kind: str
    width: float  # D, m
    rise: float  # P, m
    terms: int = 4  # triangular: Fourier terms kept
    ratio: float = 1.0  # cycloid: d / r
    sharpness: float = 0.35  # gaussian: c / P

    def __post_init__(self):
        if self.kind not in CURVES:
            raise GeometryError(f"anchor curve {self.kind!r} is not one of {', '.join(CURVES)}")
        if not (self.width > 0.0 and self.rise > 0.0):
            raise GeometryError(
                f"anchor curve needs D > 0 and P > 0, got D = {self.width}, P = {self.rise}"
            )
        if self.kind == "triangular" and self.terms < 1:
            raise GeometryError(f"triangular curve needs at least 1 term, got {self.terms}")
        if self.kind == "cycloid" and not 0.0 < self.ratio <= 1.5:
            raise GeometryError(f"cycloid ratio d/r = {self.ratio} must be in (0, 1.5]")
        if self.kind == "gaussian" and not 0.05 <= self.sharpness <= 2.0:
            raise GeometryError(f"gaussian sharpness c/P = {self.sharpness} must be in [0.05, 2]")

    def points(self, u) -> np.ndarray:
        """(s, y) points, shape (len(u), 2)."""
        u = np.atleast_1d(np.asarray(u, float))
        half = self.width / 2.0
        if self.kind == "triangular":
            z = math.pi * u / self.rise - math.pi / 2.0
            k = 2 * np.arange(self.terms) + 1
            signs = (-1.0) ** np.arange(self.terms)
            series = np.sin(np.outer(z, k)) @ (signs / k**2)
            peak = float(np.sum(1.0 / k**2))
            return np.column_stack([u, half * series / peak])
        if self.kind == "cycloid":
            s = self.rise * (u - self.ratio * np.sin(u)) / math.pi
            return np.column_stack([s, -half * np.cos(u)])
        c = self.sharpness * self.rise
        bell = np.exp(-((u - self.rise) ** 2) / (2.0 * c * c))
        floor = math.exp(-(self.rise**2) / (2.0 * c * c))  # the bell's height at s = 0
        y = -half + self.width * np.maximum(bell - floor, 0.0) / (1.0 - floor)
        return np.column_stack([u, y])

    @property
    def peak_parameter(self) -> float:
        """u of the rise's end on the far wall (s = P, y = +D/2)."""
        return math.pi if self.kind == "cycloid" else self.rise

    def parameter_span(self, along: float) -> float:
        """A parameter value whose point lies beyond `along` metres of pipe."""
        if self.kind == "cycloid":
            return math.pi * (along / self.rise + 2.0 * self.ratio + 1.0)
        return along + self.rise


@dataclass(frozen=True)
class CurveFit:
    """Joints laid on a curve: positions, module headings and how well they fit."""

    joints: np.ndarray  # (modules + 1, 2) joint positions (s, y), first at s = 0
    parameters: np.ndarray  # curve parameter of each joint
    slopes: np.ndarray  # per module: angle of the module against the +s direction, rad
    fit_error: float  # m, largest distance of the curve from the module it is replaced by
    wall_gap: float  # m, how far the joints stay from touching the far wall y = +D/2


def lay_modules(
    curve: AnchorCurve, lengths, samples_per_module: int = 400, measure: bool = True
) -> CurveFit:
    """Place len(lengths) modules end to end with every joint on the curve.

    measure=False skips the fit error (reported as NaN), for searches."""
    lengths = np.asarray(lengths, float)
    if lengths.size == 0:
        raise GeometryError("no modules to lay onto the anchor curve")
    span = curve.parameter_span(float(np.sum(lengths)) * 1.5)
    grid = np.linspace(0.0, span, max(2000, samples_per_module * lengths.size))
    path = curve.points(grid)
    params = [0.0]
    joints = [path[0]]
    start = 0
    for index, length in enumerate(lengths):
        found = _next_joint(curve, grid, path, start, joints[-1], float(length))
        if found is None:
            raise GeometryError(
                f"anchor curve {curve.kind!r} ends before module {index + 1} of "
                f"{lengths.size} (length {length:.4g} m) can be laid onto it"
            )
        u_next, start = found
        params.append(u_next)
        joints.append(curve.points(u_next)[0])
    joints_arr = np.array(joints)
    steps = np.diff(joints_arr, axis=0)
    slopes = np.arctan2(steps[:, 1], steps[:, 0])
    error = 0.0 if measure else math.nan
    pairs = zip(joints_arr[:-1], joints_arr[1:], params[:-1], params[1:], strict=True)
    for a, b, ua, ub in pairs if measure else ():
        between = curve.points(np.linspace(ua, ub, samples_per_module))
        error = max(error, float(np.max(_distance_to_segment(between, a, b))))
    wall_gap = curve.width / 2.0 - float(np.max(joints_arr[:, 1]))
    return CurveFit(joints_arr, np.array(params), slopes, error, max(wall_gap, 0.0))


# A joint counts as exactly one module length away when the distance misses the
# length by less than this (m): far below any machining tolerance.
TANGENT_TOLERANCE = 1e-10


def _next_joint(curve, grid, path, start, anchor, length):
    """(parameter, grid index to search on from) of the first curve point `length` from
    anchor beyond grid[start]; None when the curve ends first.

    The first point is either where the distance crosses the length upwards or
    where it only touches it (a tangency: the distance has a local maximum equal
    to the length, e.g. a cycloid's loop). A sign-change search alone misses
    the tangency, whose grid samples all lie short of the length, and takes the
    next rise instead."""
    dist = np.hypot(*(path[start:] - anchor).T) - length
    crossing = np.nonzero((dist[:-1] < 0.0) & (dist[1:] >= 0.0))[0]
    first_cross = int(crossing[0]) if crossing.size else None
    # local maxima of the distance that may touch the length between grid samples,
    # or reach it only by rounding (a bisection of such a bracket is meaningless)
    step = float(np.max(np.hypot(*np.diff(path, axis=0).T)))
    peaks = np.nonzero((dist[1:-1] >= dist[:-2]) & (dist[1:-1] >= dist[2:]))[0] + 1
    for peak in peaks[np.abs(dist[peaks]) <= step]:
        if first_cross is not None and peak > first_cross + 1:
            break
        u, gap = _touch(curve, anchor, length, grid[start + peak - 1], grid[start + peak + 1])
        if abs(gap) <= TANGENT_TOLERANCE:
            return u, start + peak + 1
    if first_cross is None:
        return None
    lo, hi = grid[start + first_cross], grid[start + first_cross + 1]
    for _ in range(6):  # each round narrows the bracket 63-fold: to machine precision
        probe = np.linspace(lo, hi, 64)
        inside = np.hypot(*(curve.points(probe) - anchor).T) < length
        last = int(np.nonzero(inside)[0][-1]) if inside.any() else 0
        lo, hi = probe[last], probe[min(last + 1, 63)]
    return 0.5 * (lo + hi), start + first_cross + 1


def _touch(curve, anchor, length, lo, hi) -> tuple[float, float]:
    """(u, distance - length) at the largest distance from anchor for u in [lo, hi]
    (golden section: the distance is unimodal between two grid samples)."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0

    def gap(u):
        return float(np.hypot(*(curve.points(u)[0] - anchor))) - length

    a, b = lo, hi
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    gc, gd = gap(c), gap(d)
    for _ in range(80):
        if gc > gd:
            b, d, gd = d, c, gc
            c = b - ratio * (b - a)
            gc = gap(c)
        else:
            a, c, gc = c, d, gd
            d = a + ratio * (b - a)
            gd = gap(d)
    u = 0.5 * (a + b)
    return u, gap(u)


def _distance_to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((points - a) @ ab) / float(ab @ ab), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.hypot(*(points - closest).T)


def modules_per_rise(pipe_width: float, module_length: float) -> int:
    """Modules forming the amplitude: one, or more when the pipe is wider than a module."""
    return max(1, math.ceil(pipe_width / module_length - 1e-12))


def rise_length(width: float, module_length: float, per_rise: int) -> float:
    """P = k L cos(asin(D / (k L))): along-pipe length of k modules rising wall to wall."""
    span = per_rise * module_length
    if width >= span:
        raise GeometryError(
            f"{per_rise} module(s) of L = {module_length:.4g} m cannot rise across D = {width:.4g} m"
        )
    return math.sqrt(span * span - width * width)


def curve_for_modules(
    kind: str, width: float, module_length: float, per_rise: int, **shape
) -> AnchorCurve:
    """The curve whose rise per_rise modules, joints on the curve, span from wall to wall.

    One module spans the rise P = sqrt(L^2 - D^2) exactly. Two or more follow a
    curved rise, which is longer than the straight line, so P is shortened until
    the last of them ends on the far wall (bisection).
    """
    straight = rise_length(width, module_length, per_rise)
    curve = AnchorCurve(kind, width, straight, **shape)
    if per_rise == 1:
        return curve

    def overshoot(rise: float) -> float:
        trial = AnchorCurve(kind, width, rise, **shape)
        fit = lay_modules(trial, [module_length] * per_rise, measure=False)
        return float(fit.parameters[-1] - trial.peak_parameter) / trial.peak_parameter

    lo, hi = 0.05 * straight, straight
    if overshoot(hi) >= 0.0 or overshoot(lo) <= 0.0:
        return curve
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if overshoot(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return AnchorCurve(kind, width, 0.5 * (lo + hi), **shape)
