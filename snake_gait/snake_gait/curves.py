"""Anchoring curves (eq. 9-12) at their own parameters, and modules fitted to them.

Every curve is a continuous planar curve in "anchor coordinates": s runs along
the pipe away from the middle of the robot, y across it (the module
centrelines have y in [-D/2, D/2]). Each starts at s = 0 on the wall
y = -D/2 (where the anchor's foot module ends) and rises to the opposite wall
y = +D/2 at s = P, its rise; the periodic ones come back to -D/2 at 2P. Each
curve takes its scale along the pipe from its own equation and parameters
(gait.curve.*, snake_gait/params.py; docs/gait.md):

- triangular, eq. (9): sigma(t) = 8/pi^2 (sin wt - sin 3wt / 9 + sin 5wt / 25 - ...),
  truncated after `terms` terms and divided by its peak (amplitude D/2 about the
  pipe axis); w = pi / P from the module length: P = sqrt((k L)^2 - D^2), the
  along-pipe length of k modules rising straight from wall to wall (longer
  module, lower w; k from concertina.rise_preference).
- cycloid, eq. (10)/(11): x = r t - d sin t, y = r - d cos t with the amplitude
  d = D/2 (wall to wall) and r = d / ratio (ratio = d / r: 1 is the common
  cycloid of eq. (10), r = D/2; d < r shortens the cusps into a smooth curve,
  d > r expands them into loops); the rise is P = pi r, whatever the module.
- gaussian, eq. (12): sigma(x) = a exp(-(x - b)^2 / (2 c^2)) with a = D, the
  shift b (P = b) and the spread c in metres, less its height at s = 0 and
  scaled back to D, so that it starts on the wall -D/2 (and stays on it beyond
  2b); c sets the angle between the two modules meeting at the far wall.

fit_modules() fits straight modules to the curve by least squares (their
headings, the chain starting at s = 0 on the wall), starting from
lay_modules(), which puts every joint on the curve; both report how far the
modules depart from the curve (the fit error), fit_modules() per module.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from snake_common.params import AnchorCurve as AnchorCurveKind
from snake_common.params import names

from snake_gait.errors import GeometryError
from snake_gait.params import CurveShape

CURVES = names(AnchorCurveKind)


@dataclass(frozen=True)
class AnchorCurve:
    """A curve in anchor coordinates, parametrised by u >= 0 (u = 0 at s = 0)."""

    kind: str
    width: float  # D, m
    rise: float  # P, m
    terms: int = 4  # triangular: Fourier terms kept
    ratio: float = 1.0  # cycloid: d / r
    spread: float = 0.035  # gaussian: c, m (its shift b is the rise)

    def __post_init__(self):
        if self.kind not in CURVES:
            raise GeometryError(f"anchor curve {self.kind!r} is not one of {', '.join(CURVES)}")
        if not (self.width > 0.0 and self.rise > 0.0):
            raise GeometryError(
                f"anchor curve needs D > 0 and P > 0, got D = {self.width}, P = {self.rise}"
            )
        if self.kind == AnchorCurveKind.TRIANGULAR and self.terms < 1:
            raise GeometryError(f"triangular curve needs at least 1 term, got {self.terms}")
        if self.kind == AnchorCurveKind.CYCLOID and not 0.0 < self.ratio <= 1.5:
            raise GeometryError(f"cycloid ratio d/r = {self.ratio} must be in (0, 1.5]")
        if self.kind == AnchorCurveKind.GAUSSIAN and not 0.05 <= self.spread / self.rise <= 2.0:
            raise GeometryError(
                f"gaussian spread c = {self.spread:.4g} m must lie between 0.05 and 2 times "
                f"its shift b = {self.rise:.4g} m"
            )

    def points(self, u) -> np.ndarray:
        """(s, y) points, shape (len(u), 2)."""
        u = np.atleast_1d(np.asarray(u, float))
        half = self.width / 2.0
        if self.kind == AnchorCurveKind.TRIANGULAR:
            z = math.pi * u / self.rise - math.pi / 2.0
            k = 2 * np.arange(self.terms) + 1
            signs = (-1.0) ** np.arange(self.terms)
            series = np.sin(np.outer(z, k)) @ (signs / k**2)
            peak = float(np.sum(1.0 / k**2))
            return np.column_stack([u, half * series / peak])
        if self.kind == AnchorCurveKind.CYCLOID:
            s = self.rise * (u - self.ratio * np.sin(u)) / math.pi
            return np.column_stack([s, -half * np.cos(u)])
        c = self.spread
        bell = np.exp(-((u - self.rise) ** 2) / (2.0 * c * c))
        floor = math.exp(-(self.rise**2) / (2.0 * c * c))  # the bell's height at s = 0
        y = -half + self.width * np.maximum(bell - floor, 0.0) / (1.0 - floor)
        return np.column_stack([u, y])

    @property
    def peak_parameter(self) -> float:
        """u of the rise's end on the far wall (s = P, y = +D/2)."""
        return math.pi if self.kind == AnchorCurveKind.CYCLOID else self.rise

    def parameter_span(self, along: float) -> float:
        """A parameter value whose point lies beyond `along` metres of pipe."""
        if self.kind == AnchorCurveKind.CYCLOID:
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
    # fit_modules only: per module, the largest distance between module and curve
    # (either way: module points from the curve, its stretch of curve from it), m
    module_errors: tuple[float, ...] = ()
    module_rms: tuple[float, ...] = ()  # per module, RMS distance of its points, m
    stretch: float = 1.0  # factor on the fitted slopes that makes the chain reach the far wall
    converged: bool = True  # fit_modules: its stopping test was met within FIT_EVALUATIONS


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


def anchor_curve(
    kind: str, width: float, module_length: float, per_rise: int, shape: CurveShape
) -> AnchorCurve:
    """The curve `kind` in a pipe of clearance D = width at its own parameters.

    Only the triangular curve's frequency follows the module (w = pi / P, P from
    per_rise modules of length L); the cycloid's rise is pi r with r = D / (2 d/r)
    and the Gaussian's is its shift b, whatever the modules that are fitted to them."""
    if kind == AnchorCurveKind.TRIANGULAR:
        return curve_for_modules(kind, width, module_length, per_rise, terms=shape.triangular_terms)
    if kind == AnchorCurveKind.CYCLOID:
        # CurveShape holds d/r within gait.curve.cycloid_ratio's range, never 0.
        r = 0.5 * width / shape.cycloid_ratio
        return AnchorCurve(kind, width, math.pi * r, ratio=shape.cycloid_ratio)
    return AnchorCurve(kind, width, shape.gaussian_shift, spread=shape.gaussian_spread)


# Weight of a joint's excursion beyond a wall against the curve distances (both m):
# the fit keeps the joints in the pipe.
WALL_WEIGHT = 1e4
# The fit stops when a step changes the headings by less than this, relative to
# them: at headings below 1 rad and 0.13 m modules, joints that move less than
# about 13 nm, far below anything the gait or the DIC (1/6 mm) resolves. Tighter
# (it was 1e-10), the Gaussian's fit crawled along the kink of a joint meeting a
# wall until the evaluation cap, unconverged, 1.4e-6 rad away and 40x slower.
FIT_XTOL = 1e-7
FIT_EVALUATIONS = 200


def fit_modules(curve: AnchorCurve, lengths, samples_per_module: int = 16) -> CurveFit:
    """Least-squares fit of a chain of straight modules to the curve.

    The chain starts at s = 0 on the wall y = -D/2; the unknowns are the module
    headings. Residuals: the distance of points along every module from the
    curve, the distance of the curve (over the chain's length along the pipe)
    from the chain, equally weighted in total, and WALL_WEIGHT times a joint's
    excursion beyond a wall. Starts from lay_modules (every joint on the curve),
    so the fit is at least as close as that one in this measure."""
    return _fit_modules(curve, tuple(float(x) for x in lengths), samples_per_module)


@functools.lru_cache(maxsize=256)  # a plan is rebuilt often for the same anchor
def _fit_modules(curve: AnchorCurve, lengths: tuple, samples_per_module: int) -> CurveFit:
    lengths = np.asarray(lengths, float)
    laid = lay_modules(curve, lengths, measure=False)
    dense = curve.points(np.linspace(0.0, curve.parameter_span(float(lengths.sum()) * 1.2), 400))
    origin = dense[0]
    along = (np.arange(samples_per_module) + 0.5) / samples_per_module
    half = curve.width / 2.0

    def chain(slopes):
        steps = lengths[:, None] * np.column_stack([np.cos(slopes), np.sin(slopes)])
        return np.vstack([origin, origin + np.cumsum(steps, axis=0)])

    def module_points(joints):
        return joints[:-1, None, :] + along[None, :, None] * np.diff(joints, axis=0)[:, None, :]

    def covered(joints):
        return dense[(dense[:, 0] >= 0.0) & (dense[:, 0] <= joints[-1, 0])]

    def residual(slopes):
        joints = chain(slopes)
        pts = module_points(joints).reshape(-1, 2)
        from_curve = _distance_to_polyline(pts, dense)
        inside = (dense[:, 0] >= 0.0) & (dense[:, 0] <= joints[-1, 0])
        weight = math.sqrt(pts.shape[0] / max(int(inside.sum()), 1))
        # every curve point keeps its residual (zero beyond the chain): a fixed length
        to_chain = np.where(inside, _distance_to_polyline(dense, joints), 0.0) * weight
        beyond = WALL_WEIGHT * np.maximum(np.abs(joints[1:, 1]) - half, 0.0)
        return np.concatenate([from_curve, to_chain, beyond])

    limit = math.pi / 2.0
    start = np.clip(laid.slopes, -limit, limit)
    best = least_squares(
        residual, start, bounds=(-limit, limit), x_scale=0.1, xtol=FIT_XTOL,
        max_nfev=FIT_EVALUATIONS,
    )  # fmt: skip
    slopes = best.x
    joints = chain(slopes)
    pts = module_points(joints)
    dist = _distance_to_polyline(pts.reshape(-1, 2), dense).reshape(pts.shape[:2])
    part = covered(joints)
    nearest = _nearest_segment(part, joints)
    back = _distance_to_polyline(part, joints)
    errors, rms = [], []
    for k in range(lengths.size):
        mine = back[nearest == k]
        errors.append(float(max(dist[k].max(), mine.max() if mine.size else 0.0)))
        rms.append(float(np.sqrt(np.mean(dist[k] ** 2))))
    return CurveFit(
        joints=joints,
        parameters=np.full(lengths.size + 1, math.nan),
        slopes=slopes,
        fit_error=max(errors),
        wall_gap=max(half - float(np.max(joints[:, 1])), 0.0),
        module_errors=tuple(errors),
        module_rms=tuple(rms),
        converged=bool(best.status > 0),
    )


def reach_far_wall(fit: CurveFit, lengths, width: float) -> CurveFit:
    """The fitted chain with its slopes scaled (one factor) until its highest joint
    touches the far wall y = +D/2: a fit that falls short of it cannot press
    the walls, one beyond it does not fit into the pipe. The factor is reported
    as the fit's stretch."""
    lengths = np.asarray(lengths, float)

    def top(factor):
        return -width / 2.0 + float(np.max(np.cumsum(lengths * np.sin(factor * fit.slopes))))

    lo, hi = 0.0, 1.0
    while top(hi) < width / 2.0:
        hi *= 1.5
        if hi > 8.0 or np.max(np.abs(hi * fit.slopes)) > math.pi / 2.0:
            raise GeometryError(
                f"the {lengths.size} modules fitted to the curve cannot reach the far wall "
                f"(D = {width:.4g} m) by scaling their tilts"
            )
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if top(mid) < width / 2.0 else (lo, mid)
    factor = 0.5 * (lo + hi)
    slopes = factor * fit.slopes
    steps = lengths[:, None] * np.column_stack([np.cos(slopes), np.sin(slopes)])
    joints = np.vstack([fit.joints[0], fit.joints[0] + np.cumsum(steps, axis=0)])
    return CurveFit(
        joints, fit.parameters, slopes, fit.fit_error, 0.0, fit.module_errors, fit.module_rms,
        factor, fit.converged,
    )  # fmt: skip


def _segments(points: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """Distance of every point from every segment of a polyline, (points, segments)."""
    a, ab = chain[:-1], np.diff(chain, axis=0)
    rel = points[:, None, :] - a[None]
    t = np.clip(np.einsum("psd,sd->ps", rel, ab) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    return np.hypot(*(rel - t[..., None] * ab[None]).transpose(2, 0, 1))


def _distance_to_polyline(points: np.ndarray, chain: np.ndarray) -> np.ndarray:
    if points.shape[0] == 0:
        return np.zeros(0)
    return np.min(_segments(points, chain), axis=1)


def _nearest_segment(points: np.ndarray, chain: np.ndarray) -> np.ndarray:
    if points.shape[0] == 0:
        return np.zeros(0, int)
    return np.argmin(_segments(points, chain), axis=1)
