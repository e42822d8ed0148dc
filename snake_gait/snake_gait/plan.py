"""A gait cycle as timed phases of quintic joint trajectories: build_plan() -> GaitPlan.

    plan = build_plan(values)          # values: snake_common.params.resolve(...) output,
                                       # optionally with snake_gait.params.PLAN_SPECS names
    plan.joint_names                   # rev_1..rev_{N-1}, lin_1..lin_{N-1}
    plan.phases[i].duration / .q_start / .q_end / .anchored (per module, head first)
    plan.anchor_roles                  # per module, head first: its AnchorRole
    plan.cycle_duration
    q, qd, qdd = plan.sample(t)        # t scalar or array within [0, cycle_duration]
    plan.predicted_cycle_distance      # m per cycle
    plan.transition(q_now)             # a Phase from any pose to the cycle start

Every phase is rest to rest (zero velocity and acceleration at both ends), so
position, velocity and acceleration are continuous across phases and cycles,
and its duration is the shortest that keeps every joint within its speed
limit (scaled by gait.speed_scale), at least gait.min_phase_s, unless set.
Keyframes are checked against the joint limits; a rest-to-rest quintic stays
between its end values, so no sample leaves the limits.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from snake_common.params import GaitPattern, join_joints, joint_names, names

from snake_gait import anchor_test, concertina, rectilinear
from snake_gait.errors import GeometryError, LimitError
from snake_gait.geometry import Geometry
from snake_gait.params import GaitSettings
from snake_gait.roles import AnchorRole, roles
from snake_gait.trajectory import evaluate, quintic_coefficients, rest_to_rest_duration

LIMIT_SLACK = 1e-9
PATTERNS = names(GaitPattern)  # the shared table's closed set: one list of patterns


@dataclass(frozen=True, eq=False)
class Phase:
    """One phase: a rest-to-rest quintic from q_start to q_end taking duration seconds."""

    index: int  # 1-based
    name: str
    duration: float
    q_start: np.ndarray
    q_end: np.ndarray
    anchored: tuple[bool, ...]  # per module, head first: held against the walls / static
    shape_end: np.ndarray | None = None  # q_end without the press/release layer
    # q_end with pressing anchors at the walls instead of beyond them: what a robot
    # whose servos press against the walls reaches (closed-loop arrival)
    reach_end: np.ndarray | None = None
    coefficients: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(
            self, "coefficients", quintic_coefficients(self.q_start, self.q_end, self.duration)
        )

    @property
    def arrival(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) per joint: the joints have arrived at the phase end when within them.

        A pressing anchor stops at the wall (reach_end) short of its command (q_end);
        anything between the two counts as there."""
        reach = self.q_end if self.reach_end is None else self.reach_end
        return np.minimum(reach, self.q_end), np.maximum(reach, self.q_end)

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd at phase-local times t (clipped to [0, duration]); like GaitPlan.sample."""
        q, qd, qdd = evaluate(self.coefficients, np.clip(t, 0.0, self.duration))
        if np.ndim(t) == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd


@dataclass(frozen=True, eq=False)
class GaitPlan:
    """One cycle of a gait for one geometry; see the module docstring."""

    pattern: str
    anchor_curve: str
    geometry: Geometry
    settings: GaitSettings
    joint_names: tuple[str, ...]
    phases: tuple[Phase, ...]
    predicted_cycle_distance: float
    lower: np.ndarray
    upper: np.ndarray
    speed_limits: np.ndarray
    fit_error: float = 0.0  # m, anchor curve fit (concertina, anchor_test)
    modules_per_rise: int = 0  # k (concertina, anchor_test)
    # the fitted anchor (concertina, anchor_test): curve, fit with per-module errors
    anchor: concertina.AnchorShape | None = None
    anchor_roles: tuple[AnchorRole, ...] = ()  # per module, head first

    @property
    def cycle_duration(self) -> float:
        """Seconds of one cycle."""
        return float(sum(p.duration for p in self.phases))

    @property
    def phase_starts(self) -> np.ndarray:
        """Each phase's start within the cycle, s."""
        return np.concatenate([[0.0], np.cumsum([p.duration for p in self.phases])[:-1]])

    @property
    def start(self) -> np.ndarray:
        """The joint vector the cycle starts from."""
        return self.phases[0].q_start

    def phase_at(self, t: float) -> tuple[int, float]:
        """(1-based phase index, progress 0..1) at cycle time t."""
        starts = self.phase_starts
        i = int(np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.phases) - 1))
        phase = self.phases[i]
        return i + 1, float(np.clip((t - starts[i]) / phase.duration, 0.0, 1.0))

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, qd, qdd at cycle times t; shape (joints,) for a scalar t, else (len(t), joints)."""
        scalar = np.ndim(t) == 0
        times = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.cycle_duration)
        starts = self.phase_starts
        which = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(self.phases) - 1)
        out = [np.empty((times.size, len(self.joint_names))) for _ in range(3)]
        for i in np.unique(which):
            sel = which == i
            for dest, value in zip(out, self.phases[i].sample(times[sel] - starts[i]), strict=True):
                dest[sel] = value
        if scalar:
            return out[0][0], out[1][0], out[2][0]
        return out[0], out[1], out[2]

    def sample_cycle(self, rate_hz: float):
        """(t, q, qd, qdd) at rate_hz over one cycle, both ends included."""
        count = int(np.floor(self.cycle_duration * rate_hz + 1e-9)) + 1
        t = np.arange(count) / rate_hz
        q, qd, qdd = self.sample(t)
        return t, q, qd, qdd

    def clip(self, q) -> np.ndarray:
        """q within the plan's joint limits."""
        return np.clip(np.asarray(q, float), self.lower, self.upper)

    def transition(self, q_from, q_to=None, name: str = "approach") -> Phase:
        """A speed-limited phase from q_from (clipped into the limits) to q_to (cycle start)."""
        target = self.start if q_to is None else self.clip(q_to)
        reach = self.phases[-1].reach_end if q_to is None else None
        source = self.clip(q_from)
        duration = max(
            rest_to_rest_duration(source, target, self.speed_limits), self.settings.min_phase_s
        )
        modules = self.geometry.module_count
        return Phase(0, name, duration, source, target, (False,) * modules, reach_end=reach)


def build_plan(
    values: Mapping[str, Any], phase_durations: Sequence[float] | None = None
) -> GaitPlan:
    """The plan of gait.pattern for the parameter values; GaitError subclasses on bad input."""
    geometry = Geometry.from_params(values)
    settings = GaitSettings.from_params(values)
    n_joints = geometry.module_count - 1
    lower = np.array(join_joints(np.full(n_joints, -geometry.revolute_limit), np.zeros(n_joints)))
    upper = np.array(
        join_joints(
            np.full(n_joints, geometry.revolute_limit), np.full(n_joints, geometry.linear_stroke)
        )
    )
    revolute_speed, linear_speed = geometry.joint_speeds()
    speeds = settings.speed_scale * np.array(
        join_joints(np.full(n_joints, revolute_speed), np.full(n_joints, linear_speed))
    )
    extra: dict[str, Any] = {}
    if settings.pattern in (GaitPattern.CONCERTINA, GaitPattern.ANCHOR_TEST):
        if settings.pattern == GaitPattern.CONCERTINA:
            shapes = concertina.ConcertinaShapes(geometry, settings)
            keyframes, names, masks, plain, reach = _concertina_keyframes(shapes)
            distance = shapes.cycle_gain()
            groups = roles(geometry.module_count, shapes.layout.front, shapes.layout.rear)
        else:
            shapes = anchor_test.AnchorTestShapes(geometry, settings)
            keyframes, names, masks, plain, reach = anchor_test.keyframes(shapes)
            distance = 0.0  # the head returns at the end of every push
            groups = roles(geometry.module_count, rear=shapes.rear)
        extra = {
            "fit_error": shapes.anchor.fit.fit_error,
            "modules_per_rise": shapes.anchor.per_rise,
            "anchor": shapes.anchor,
            "anchor_roles": groups,
        }
    elif settings.pattern == GaitPattern.RECTILINEAR:
        keyframes, names, masks = rectilinear.keyframes(geometry)
        plain = reach = keyframes
        distance = geometry.linear_protrusion
        # every module but the moving one holds, in turn: no module is in a group
        extra = {"anchor_roles": roles(geometry.module_count)}
    else:
        raise GeometryError(
            f"gait.pattern {settings.pattern!r} is not one of {', '.join(PATTERNS)}"
        )
    _check_limits(keyframes, lower, upper, names)
    durations = _durations(keyframes, speeds, settings.min_phase_s, names, phase_durations)
    phases = tuple(
        Phase(
            i + 1,
            names[i],
            durations[i],
            keyframes[i],
            keyframes[i + 1],
            masks[i],
            plain[i + 1],
            reach[i + 1],
        )
        for i in range(len(names))
    )
    return GaitPlan(
        pattern=settings.pattern,
        anchor_curve=settings.anchor_curve,
        geometry=geometry,
        settings=settings,
        joint_names=tuple(joint_names(geometry.module_count)),
        phases=phases,
        predicted_cycle_distance=distance,
        lower=lower,
        upper=upper,
        speed_limits=speeds,
        **extra,
    )


def _concertina_keyframes(shapes: concertina.ConcertinaShapes):
    lay = shapes.layout
    states = [concertina.START] + [
        (tilted, front, rear) for _, tilted, front, rear, *_ in concertina.CYCLE
    ]
    keyframes = [shapes.q(*state) for state in states]
    plain = [
        shapes.q(tilted, concertina.Grip.TOUCH, concertina.Grip.TOUCH) for tilted, _, _ in states
    ]
    touch = {concertina.Grip.PRESS: concertina.Grip.TOUCH}
    reach = [shapes.q(tilted, touch.get(f, f), touch.get(r, r)) for tilted, f, r in states]
    names = [row[0].value for row in concertina.CYCLE]
    masks = [lay.mask(row[4], row[5]) for row in concertina.CYCLE]
    return keyframes, names, masks, plain, reach


def _check_limits(keyframes, lower, upper, names) -> None:
    for k, q in enumerate(keyframes):
        bad = np.nonzero((q < lower - LIMIT_SLACK) | (q > upper + LIMIT_SLACK))[0]
        if bad.size:
            j = int(bad[0])
            where = "the cycle start" if k == 0 else f"the end of phase {k} ({names[k - 1]})"
            raise LimitError(
                f"joint {j + 1} of q would be {q[j]:.6g} at {where}, outside its limits "
                f"[{lower[j]:.6g}, {upper[j]:.6g}]"
            )


def _durations(keyframes, speeds, floor, names, requested) -> list[float]:
    needed = [
        max(rest_to_rest_duration(a, b, speeds), floor) for a, b in itertools.pairwise(keyframes)
    ]
    if requested is None or len(requested) == 0:
        return needed
    if len(requested) != len(needed):
        raise LimitError(
            f"{len(requested)} phase durations given, the {len(needed)}-phase cycle needs "
            f"{len(needed)}"
        )
    out = []
    for i, (want, need) in enumerate(zip(requested, needed, strict=True)):
        want = float(want)
        if not np.isfinite(want) or want < need - 1e-12:
            raise LimitError(
                f"phase {i + 1} ({names[i]}) duration {want:.6g} s is shorter than the "
                f"{need:.6g} s the speed limits allow"
            )
        out.append(want)
    return out
