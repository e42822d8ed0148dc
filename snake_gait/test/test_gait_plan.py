"""The gait plans: kinematic advance per cycle, limits, continuity, symmetry.

The advance is checked with planar forward kinematics written here, not
snake_gait.kinematics: modules numbered from the head, rev_i = phi_{i+1} -
phi_i, module k of length L + lin_k (module N: L). Anchored modules are
held fixed (ideal anchoring) and the rest of the chain follows the joints.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar
from snake_common.params import split_joints
from snake_gait.errors import GaitError, LimitError
from snake_gait.params import resolve_gait
from snake_gait.plan import build_plan
from snake_gait.roles import AnchorRole

CURVES = ("triangular", "cycloid", "gaussian")
# The plain cycloid (eq. 10, r = D/2) rises within one module in the default pipe:
# only the first curve module reaches the far wall, which the concertina does not
# turn to press (test_the_plain_cycloid_cannot_press_a_concertina_anchor); the
# concertina tests take the shortened one, d/r = 0.5 (r = D, a rise of pi D).
CURVE_VALUES = {
    "triangular": {},
    "cycloid": {"gait.curve.cycloid_ratio": 0.5},
    "gaussian": {},
}


def curve_values(curve: str) -> dict:
    return {"gait.anchor_curve": curve, **CURVE_VALUES[curve]}


def chain(q: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint points P_0 (head tip)..P_N (tail tip) and headings, tail at the origin along +x."""
    rev, lin = split_joints(q)
    n_modules = rev.size + 1
    phi = np.zeros(n_modules)
    for k in range(n_modules - 2, -1, -1):
        phi[k] = phi[k + 1] - rev[k]
    pts = np.zeros((n_modules + 1, 2))
    for k in range(n_modules - 1, -1, -1):
        length = L + (lin[k] if k < lin.size else 0.0)
        pts[k] = pts[k + 1] + length * np.array([math.cos(phi[k]), math.sin(phi[k])])
    return pts, phi


def module_pose(pts, phi, k):
    """Front end and heading of 0-based module k."""
    return pts[k], phi[k]


def body(pts, phi, k, L):
    """Ends of module k's rigid body: its front L; the linear joint at its rear extends it."""
    front = pts[k]
    return np.array([front, front - L * np.array([math.cos(phi[k]), math.sin(phi[k])])])


def place(q, L, k, pose):
    """The chain for q moved rigidly so that module k has the given (front end, heading)."""
    pts, phi = chain(q, L)
    front, heading = module_pose(pts, phi, k)
    turn = pose[1] - heading
    rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    moved = (pts - front) @ rot.T + pose[0]
    return moved, phi + turn


def lateral_extent(pts, angle):
    return float(np.ptp(pts[:, 1] * math.cos(angle) + pts[:, 0] * math.sin(angle)))


def pipe_aligned(q, L):
    """The chain turned so that it is narrowest across x: x is then the pipe axis."""
    pts, phi = chain(q, L)
    grid = np.linspace(-math.pi / 2, math.pi / 2, 20001)
    across = np.outer(np.cos(grid), pts[:, 1]) + np.outer(np.sin(grid), pts[:, 0])
    best = grid[int(np.argmin(np.ptp(across, axis=1)))]
    step = grid[1] - grid[0]
    fine = minimize_scalar(
        lambda a: lateral_extent(pts, a),
        bounds=(best - step, best + step),
        method="bounded",
        options={"xatol": 1e-13},
    ).x
    rot = np.array([[math.cos(fine), -math.sin(fine)], [math.sin(fine), math.cos(fine)]])
    return pts @ rot.T, phi + fine


def run_cycles(plan, cycles=1, samples_per_phase=1, shapes=False):
    """Head and tail x after each phase, holding the anchored modules still.

    shapes=True moves between the phase-end shapes without the press/release
    layer; there every anchored module must stay exactly where it is. The
    commanded joints also press anchors into the walls (their modules turn a
    little), so then the anchor is held at the module nearest the body's middle.
    """
    L = plan.geometry.module_length
    middle = (plan.geometry.module_count - 1) / 2
    shape = plan.phases[-1].shape_end  # the cycle start without the press layer
    pts, phi = pipe_aligned(shape, L)
    if not shapes:
        ref = min(
            (k for k, a in enumerate(plan.phases[-1].anchored) if a), key=lambda k: abs(k - middle)
        )
        pts, phi = place(plan.start, L, ref, module_pose(pts, phi, ref))
    first = shape if shapes else plan.start
    head, tail = [pts[0, 0]], [pts[-1, 0]]
    q_prev = first
    for _ in range(cycles):
        for phase in plan.phases:
            anchored = [k for k, a in enumerate(phase.anchored) if a]
            if shapes:
                targets = [phase.shape_end]
                joints = plan.geometry.module_count - 1
                steady = [
                    k
                    for k in anchored
                    if all(
                        abs(q_prev[j] - phase.shape_end[j]) < 1e-12
                        and abs(q_prev[j + joints] - phase.shape_end[j + joints]) < 1e-12
                        for j in (k - 1, k)
                        if 0 <= j < joints
                    )
                ]
                assert steady, f"phase {phase.name}: every anchored module's joints change"
                ref = steady[0]
            else:
                times = np.linspace(0.0, phase.duration, samples_per_phase + 1)[1:]
                targets = list(phase.sample(times)[0])
                ref = min(anchored, key=lambda k: abs(k - middle))
            for q_now in targets:
                before_pts, before_phi = pts, phi
                pts, phi = place(q_now, L, ref, module_pose(before_pts, before_phi, ref))
                if shapes:  # ideal anchoring: no anchored module's body has moved
                    for k in anchored:
                        assert np.allclose(
                            body(pts, phi, k, L), body(before_pts, before_phi, k, L), atol=1e-9
                        ), (phase.name, k)
            q_prev = targets[-1]
            head.append(pts[0, 0])
            tail.append(pts[-1, 0])
    return np.array(head), np.array(tail)


def independent_gain(values):
    L = values["robot.module_length"]
    D = values["pipe.diameter"] - values["robot.module_width"]
    n = (
        values.get("gait.middle_modules")
        or values["robot.module_count"] - 2 * values["gait.anchor_modules"]
    )
    n -= n % 2
    return n * (L - math.sqrt(L * L - D * D) + values["gait.linear_protrusion"])


@pytest.mark.parametrize("curve", CURVES)
def test_concertina_advances_eq1_per_cycle_for_the_papers_robot(curve):
    values = resolve_gait(curve_values(curve))
    plan = build_plan(values)
    expected = independent_gain(values)
    shape_head, shape_tail = run_cycles(plan, cycles=3, shapes=True)
    assert shape_head[-1] - shape_head[0] == pytest.approx(3 * expected, rel=1e-9)
    assert shape_tail[-1] - shape_tail[0] == pytest.approx(3 * expected, rel=1e-9)
    head, tail = run_cycles(plan, cycles=3)
    per_cycle_head = head[5::5] - head[0:-1:5]
    per_cycle_tail = tail[5::5] - tail[0:-1:5]
    assert np.allclose(per_cycle_head, expected, rtol=1e-9)
    assert np.allclose(per_cycle_tail, expected, rtol=1e-9)


def test_push_moves_the_head_and_pull_the_tail_by_the_whole_gain():
    values = resolve_gait({})
    plan = build_plan(values)
    head, tail = run_cycles(plan, cycles=1)
    names = [p.name for p in plan.phases]
    push, pull = names.index("push") + 1, names.index("pull") + 1
    gain = independent_gain(values)
    assert head[push] - head[push - 1] == pytest.approx(gain, rel=1e-9)
    assert tail[push] - tail[push - 1] == pytest.approx(0.0, abs=1e-12)
    assert tail[pull] - tail[pull - 1] == pytest.approx(gain, rel=1e-9)
    assert head[pull] - head[pull - 1] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    "overrides",
    [
        {"robot.module_count": 10},
        {"robot.module_count": 9},
        {"robot.module_count": 12, "gait.anchor_modules": 4},
        {"gait.anchor_modules": 2, "robot.module_count": 8},
        {"gait.linear_protrusion": 0.0},
        {"pipe.diameter": 0.17, "robot.revolute_limit": 3.0},
    ],
)
def test_concertina_advance_for_other_geometries(overrides):
    values = resolve_gait(overrides)
    plan = build_plan(values)
    head, tail = run_cycles(plan, cycles=2, samples_per_phase=4)
    expected = independent_gain(values)
    shape_head, _ = run_cycles(plan, cycles=2, shapes=True)
    assert shape_head[-1] - shape_head[0] == pytest.approx(2 * expected, rel=1e-9)
    assert head[-1] - head[0] == pytest.approx(2 * expected, rel=1e-9)
    assert tail[-1] - tail[0] == pytest.approx(2 * expected, rel=1e-9)
    assert plan.predicted_cycle_distance == pytest.approx(expected, rel=1e-12)


geometries = st.fixed_dictionaries(
    {
        "gait.anchor_modules": st.integers(2, 4),
        "middle": st.sampled_from((2, 4, 6)),
        "extra": st.integers(0, 1),
        "robot.module_length": st.floats(0.06, 0.25),
        "robot.module_width": st.floats(0.02, 0.1),
        "width_fraction": st.floats(0.05, 0.99),
        "robot.linear_stroke": st.floats(0.0, 0.08),
        "protrusion_ratio": st.floats(0.0, 1.0),
        "robot.revolute_limit": st.floats(0.6, 3.1),
        "robot.revolute_speed": st.floats(0.2, 5.0),
        "robot.linear_speed": st.floats(0.005, 0.1),
        "gait.anchor_curve": st.sampled_from(CURVES),
        "gait.curve.cycloid_ratio": st.floats(0.3, 1.0),
        "gait.anchor_preload": st.floats(0.0, 0.15),
        "gait.release_clearance": st.floats(0.0, 0.1),
        "gait.speed_scale": st.floats(0.1, 1.0),
        "gait.pattern": st.sampled_from(("concertina", "concertina", "concertina", "rectilinear")),
    }
)


def plan_or_skip(raw):
    """Geometry drawn so that most examples can anchor: D/L below sin(limit / 2)."""
    raw = dict(raw)
    L = raw["robot.module_length"]
    n, extra = raw.pop("middle"), raw.pop("extra")
    raw["robot.module_count"] = 2 * raw["gait.anchor_modules"] + n + extra
    raw["gait.middle_modules"] = n
    ratio = raw.pop("width_fraction") * math.sin(raw["robot.revolute_limit"] / 2)
    raw["pipe.diameter"] = raw["robot.module_width"] + ratio * L
    raw["gait.linear_protrusion"] = raw.pop("protrusion_ratio") * raw["robot.linear_stroke"]
    values = resolve_gait(raw)
    try:
        return values, build_plan(values)
    except GaitError:
        assume(False)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(raw=geometries)
def test_no_sample_is_beyond_a_joint_or_speed_limit(raw):
    _, plan = plan_or_skip(raw)
    _, q, qd, _ = plan.sample_cycle(200.0)
    tol = 1e-9
    assert np.all(q >= plan.lower - tol) and np.all(q <= plan.upper + tol)
    assert np.all(np.abs(qd) <= plan.speed_limits * (1 + 1e-9) + tol)
    # the phase midpoints are where a rest-to-rest quintic is fastest
    mids = plan.phase_starts + np.array([p.duration for p in plan.phases]) / 2
    _, qd_mid, _ = plan.sample(mids)
    assert np.all(np.abs(qd_mid) <= plan.speed_limits * (1 + 1e-9) + tol)
    assert np.all(np.abs(plan.sample(0.0)[1]) < 1e-12)
    revolute_limit = plan.geometry.revolute_limit
    assert np.all(np.abs(q[:, : q.shape[1] // 2]) <= revolute_limit + tol)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(raw=geometries)
def test_advance_per_cycle_matches_eq2_over_geometries(raw):
    values, plan = plan_or_skip(raw)
    head, tail = run_cycles(plan, cycles=1, samples_per_phase=2)
    shape_head, _ = run_cycles(plan, cycles=1, shapes=True)
    if plan.pattern == "concertina":
        expected = independent_gain(values)
    else:
        expected = values["gait.linear_protrusion"]
    assert head[-1] - head[0] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert shape_head[-1] - shape_head[0] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert tail[-1] - tail[0] == pytest.approx(expected, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("pattern", ["concertina", "rectilinear"])
def test_position_and_velocity_are_continuous_across_phases_and_cycles(pattern):
    plan = build_plan(resolve_gait({"gait.pattern": pattern}))
    for before, after in zip(plan.phases, plan.phases[1:] + plan.phases[:1], strict=True):
        q_end, qd_end, qdd_end = before.sample(before.duration)
        q_start, qd_start, qdd_start = after.sample(0.0)
        assert np.allclose(q_end, q_start, atol=1e-12)
        assert np.allclose(qd_end, qd_start, atol=1e-9)
        assert np.allclose(qdd_end, qdd_start, atol=1e-9)
    # sampled finely across the whole cycle, no step larger than the speed limit allows
    t, q, _, _ = plan.sample_cycle(1000.0)
    steps = np.abs(np.diff(q, axis=0))
    assert np.all(steps <= plan.speed_limits * np.diff(t)[:, None] * (1 + 1e-6) + 1e-12)


def test_phase_durations_follow_the_speed_limits():
    values = resolve_gait({})
    plan = build_plan(values)
    push = next(p for p in plan.phases if p.name == "push")
    # n + 1 linear joints protrude n l / (n + 1) each at 13 mm/s; a rest-to-rest
    # quintic peaks at 15/8 of its mean speed
    stroke = 2 * 0.05 / 3
    assert push.duration == pytest.approx(15 / 8 * stroke / 0.013, rel=1e-9)
    slower = build_plan(resolve_gait({"gait.speed_scale": 0.5}))
    floor = values["gait.min_phase_s"]
    speeds = np.array([1.0472 * 8 / 6] * 7 + [0.013 * 6 / 6] * 7)  # at 8 V and 6 V
    for fast, slow in zip(plan.phases, slower.phases, strict=True):
        needed = float(np.max(15 / 8 * np.abs(fast.q_end - fast.q_start) / speeds))
        assert fast.duration == pytest.approx(max(needed, floor), rel=1e-9)
        assert slow.duration == pytest.approx(max(2 * needed, floor), rel=1e-9)


def test_requested_phase_durations_are_used_or_refused():
    values = resolve_gait({})
    base = build_plan(values)
    longer = [p.duration * 2 for p in base.phases]
    assert build_plan(values, longer).cycle_duration == pytest.approx(sum(longer))
    too_short = list(longer)
    too_short[1] = base.phases[1].duration / 2
    with pytest.raises(LimitError, match=r"phase 2 \(push\)"):
        build_plan(values, too_short)
    with pytest.raises(LimitError, match="5-phase"):
        build_plan(values, [10.0])


def mirrored(q):
    rev, lin = split_joints(q)
    return np.concatenate([rev[::-1], lin[::-1]])


@pytest.mark.parametrize("curve", CURVES)
@pytest.mark.parametrize("modules", [8, 10, 12])
def test_phase_end_shapes_are_mirror_symmetric_about_the_middle_joint(curve, modules):
    plan = build_plan(resolve_gait({**curve_values(curve), "robot.module_count": modules}))
    assert len(plan.phases) == 5
    for phase in plan.phases[2:]:
        # rev_i = rev_{N-i}, lin_i = lin_{N-i}
        assert np.allclose(phase.shape_end, mirrored(phase.shape_end), atol=1e-12), phase.name
    # where both anchors press (end of phase 3) the commanded joints are symmetric too
    third = plan.phases[2]
    assert third.anchored == tuple(reversed(third.anchored))
    assert np.allclose(third.q_end, mirrored(third.q_end), atol=1e-12)


def test_phases_one_and_two_are_not_symmetric_as_commanded():
    plan = build_plan(resolve_gait({}))
    for phase in plan.phases[:2]:
        assert not np.allclose(phase.q_end, mirrored(phase.q_end))


def aligned_pair(phase, L, middle):
    """Phase-end shape aligned with the pipe, and the commanded joints placed on it."""
    geometric, phi = pipe_aligned(phase.shape_end, L)
    commanded, _ = place(phase.q_end, L, middle, module_pose(geometric, phi, middle))
    return geometric, commanded


def test_anchors_press_beyond_the_wall_by_the_preload():
    values = resolve_gait({"gait.anchor_preload": 0.1, "gait.release_clearance": 0.0})
    plan = build_plan(values)
    L = values["robot.module_length"]
    D = values["pipe.diameter"] - values["robot.module_width"]
    middle = plan.geometry.module_count // 2
    third = plan.phases[2]  # both anchors pressing, middle straight on one wall
    geometric, commanded = aligned_pair(third, L, middle)
    wall = geometric[middle, 1]
    # the geometric anchors touch both walls; the commanded (pressing) ones would go
    # through a wall by about L sin(preload), so the servos push against it
    assert np.ptp(geometric[:, 1]) == pytest.approx(D, abs=1e-6)
    assert np.min(geometric[:, 1]) == pytest.approx(wall, abs=1e-6)
    f = values["gait.anchor_modules"]
    for anchor in (commanded[: f + 1], commanded[-f - 1 :]):
        beyond = max(np.max(anchor[:, 1]) - (wall + D), wall - np.min(anchor[:, 1]))
        assert beyond > 0.5 * L * math.sin(0.1)
    # the middle is not moved by the pressing: still flat on its wall
    assert np.allclose(commanded[f:-f, 1], wall, atol=1e-9)
    revolute, _ = split_joints(third.q_end)
    assert np.all(np.abs(revolute) <= values["robot.revolute_limit"])


def test_a_released_anchor_lifts_its_outer_end_off_the_wall():
    values = resolve_gait({"gait.release_clearance": 0.05})
    plan = build_plan(values)
    L = values["robot.module_length"]
    D = values["pipe.diameter"] - values["robot.module_width"]
    middle = plan.geometry.module_count // 2
    push = next(p for p in plan.phases if p.name == "push")  # front released, rear pressing
    geometric, commanded = aligned_pair(push, L, middle)
    wall = geometric[middle, 1]
    # geometrically the head tip is on the feet's wall; released it is lifted off
    assert geometric[0, 1] == pytest.approx(wall, abs=1e-6)
    assert commanded[0, 1] - wall > 0.5 * L * math.sin(0.05)
    assert np.all(commanded[:, 1] <= wall + D + 1e-9)  # and the released anchor presses nowhere
    # the pressing rear anchor drives its tail tip through the feet's wall
    assert wall - commanded[-1, 1] > 0.5 * L * math.sin(values["gait.anchor_preload"])


def wall_contacts(fit, width, tol=1e-6):
    """Per joint of the fitted anchor: -1 on the foot's wall, +1 on the far one, 0 free."""
    y = fit.joints[:, 1]
    return tuple(
        int(v) for v in np.where(y >= width / 2 - tol, 1, np.where(y <= -width / 2 + tol, -1, 0))
    )


def test_at_f_4_the_three_curves_give_different_anchors():
    # the paper's stability set-up in the default pipe: D = 0.04 m, L = 0.13 m
    D, L = 0.04, 0.13
    plans = {
        c: build_plan(resolve_gait({"gait.pattern": "anchor_test", "gait.anchor_modules": 4,
                                    "gait.anchor_curve": c}))
        for c in CURVES
    }  # fmt: skip
    joints = {c: p.phases[0].shape_end[3:7] for c, p in plans.items()}  # rev_4..rev_7
    for a, b in itertools.combinations(CURVES, 2):
        assert np.max(np.abs(joints[a] - joints[b])) > 0.1, (a, b)
    contacts = {c: wall_contacts(p.anchor.fit, D) for c, p in plans.items()}
    # hand geometry: the triangle's rise P = sqrt(L^2 - D^2) is one module, so every
    # joint of its zigzag sits on a wall
    assert contacts["triangular"] == (-1, 1, -1, 1)
    # the Gaussian (b = 0.12 m, c = 0.035 m) has one hump: up, down, then flat on the wall
    assert contacts["gaussian"] == (-1, 1, -1, -1)
    # the plain cycloid's arch (r = D/2) is 4 r = 0.08 m long, shorter than a module:
    # only the first module's end reaches the far wall, the others hang in the pipe
    assert contacts["cycloid"] == (-1, 1, 0, 0)
    assert len(set(contacts.values())) == 3
    tilt = math.asin(D / L)
    assert abs(joints["triangular"][1]) == pytest.approx(tilt, abs=2e-3)  # foot to rise
    assert np.allclose(np.abs(joints["triangular"][2:]), 2 * tilt, atol=2e-3)
    for plan in plans.values():
        errors = plan.anchor.fit.module_errors
        assert len(errors) == 3 and all(e >= 0 for e in errors)
        assert plan.fit_error == pytest.approx(max(errors))


@pytest.mark.parametrize("pipe", ["rectangular", "circular"])
@pytest.mark.parametrize("curve", CURVES)
def test_every_anchor_fit_of_the_stability_set_up_converges(curve, pipe):
    # the Gaussian's fit used to end at the evaluation cap, not at its stopping test
    plan = build_plan(resolve_gait({"gait.pattern": "anchor_test", "gait.anchor_modules": 4,
                                    "gait.anchor_curve": curve, "pipe.shape": pipe}))  # fmt: skip
    assert plan.anchor.fit.converged


def test_at_f_3_triangle_and_gaussian_coincide_as_geometry_forces():
    # two curve modules, the first ending on the far wall and the second on the
    # foot's wall, have slopes +-asin(D/L) whatever the curve (docs/gait.md)
    def anchored(curve):
        return build_plan(resolve_gait({"gait.anchor_curve": curve})).phases[2].shape_end

    tri, gauss = anchored("triangular"), anchored("gaussian")
    assert np.allclose(tri, gauss, atol=1e-4)
    assert abs(tri[0]) == pytest.approx(2 * math.asin(0.04 / 0.13), abs=1e-4)


def test_the_plain_cycloid_cannot_press_a_concertina_anchor():
    with pytest.raises(GaitError, match=r"cycloid anchor of f = 3.*does not reach into a wall"):
        build_plan(resolve_gait({"gait.anchor_curve": "cycloid"}))


def test_phase_durations_follow_the_supplies():
    # DC-motor no-load speed proportional to the supply, both rated at 6 V
    def push(volts, linear_volts, protrusion=0.05):
        values = {"supply_voltage": volts, "linear_supply_voltage": linear_volts,
                  "gait.linear_protrusion": protrusion}  # fmt: skip
        plan = build_plan(resolve_gait(values))
        return {p.name: p.duration for p in plan.phases}

    base = push(6.0, 6.0)
    stroke = 2 * 0.05 / 3
    assert base["push"] == pytest.approx(15 / 8 * stroke / 0.013, rel=1e-9)
    assert push(6.0, 3.0)["push"] == pytest.approx(2 * base["push"], rel=1e-9)
    # without protrusion, pull only turns the middle joints by 2 asin(D/L), at
    # 1.0472 rad/s * V / 6 V
    turn = 15 / 8 * 2 * math.asin(0.04 / 0.13)
    for volts in (4.0, 8.0):
        pull = push(volts, 6.0, protrusion=0.0)["pull"]
        assert pull == pytest.approx(turn / (1.0472 * volts / 6), rel=1e-6)
    with pytest.raises(GaitError, match="supply_voltage = 0 V"):
        push(0.0, 6.0)


def test_rectilinear_moves_one_module_at_a_time():
    values = resolve_gait({"gait.pattern": "rectilinear", "gait.linear_protrusion": 0.04})
    plan = build_plan(values)
    n = values["robot.module_count"]
    assert len(plan.phases) == n
    assert plan.predicted_cycle_distance == pytest.approx(0.04)
    half = n - 1
    for k, phase in enumerate(plan.phases):
        assert phase.anchored.count(False) == 1 and not phase.anchored[k]
        _, q, _, _ = None, *phase.sample(np.linspace(0.0, phase.duration, 50))
        rev, lin = split_joints(q)
        assert np.allclose(rev, 0.0)  # straight all the time
        # the joints either side of the moving module trade protrusion: the rest is rigid
        others = [j for j in range(half) if j not in (k - 1, k)]
        assert np.allclose(lin[:, others], lin[0, others])
        side = [j for j in (k - 1, k) if 0 <= j < half]
        if len(side) == 2:
            assert np.allclose(lin[:, side].sum(axis=1), 0.04)
    head, tail = run_cycles(plan, cycles=3)
    assert head[-1] - head[0] == pytest.approx(3 * 0.04, rel=1e-9)
    assert tail[-1] - tail[0] == pytest.approx(3 * 0.04, rel=1e-9)


def test_transition_reaches_the_cycle_start_within_limits():
    plan = build_plan(resolve_gait({}))
    outside = np.full(len(plan.joint_names), 5.0)
    phase = plan.transition(outside)
    assert np.allclose(phase.q_end, plan.start)
    q, qd, _ = phase.sample(np.linspace(0.0, phase.duration, 500))
    assert np.all(q >= plan.lower - 1e-12) and np.all(q <= plan.upper + 1e-12)
    assert np.all(np.abs(qd) <= plan.speed_limits * (1 + 1e-9))


def test_vectorised_sampling_agrees_with_scalar_sampling():
    plan = build_plan(resolve_gait({}))
    t = np.linspace(0.0, plan.cycle_duration, 37)
    q, qd, qdd = plan.sample(t)
    for i, ti in enumerate(t):
        qs, qds, qdds = plan.sample(float(ti))
        assert np.allclose(q[i], qs) and np.allclose(qd[i], qds) and np.allclose(qdd[i], qdds)
    assert plan.phase_at(0.0) == (1, 0.0)
    assert plan.phase_at(plan.cycle_duration)[0] == len(plan.phases)


def test_in_a_pipe_wider_than_a_module_two_modules_form_the_amplitude():
    # d = 0.15 > L = 0.13 (D = 0.07); f = 5 leaves four curve modules: a whole
    # triangle of two-module rises
    values = resolve_gait(
        {"pipe.diameter": 0.15, "gait.anchor_modules": 5, "robot.module_count": 12}
    )
    plan = build_plan(values)
    assert plan.modules_per_rise == 2
    L, D = 0.13, 0.07
    third = plan.phases[2]
    geometric, _ = pipe_aligned(third.shape_end, L)
    assert np.ptp(geometric[:, 1]) == pytest.approx(D, abs=1e-6)
    rev = third.shape_end[:11]
    tilt = math.asin(D / (2 * L))
    # head side: foot, then a rise of two modules (a small bend where the curve
    # is not straight), the apex, and the fall of two modules
    assert abs(rev[3]) == pytest.approx(tilt, abs=0.02)  # foot to first rise module
    assert abs(rev[2]) < 0.05 and abs(rev[0]) < 0.05  # within the rises
    assert abs(rev[1]) == pytest.approx(2 * tilt, abs=0.05)  # the apex
    head, _ = run_cycles(plan, cycles=1, shapes=True)
    assert head[-1] - head[0] == pytest.approx(independent_gain(values), rel=1e-9)


def test_a_short_anchor_in_a_wide_pipe_keeps_one_module_rises():
    # f = 3 cannot make a whole triangle of two-module rises: one-module rises are used
    assert build_plan(resolve_gait({"pipe.diameter": 0.15})).modules_per_rise == 1
    # unless the joint limits forbid it: D/L = 0.6 needs 2 asin(D/L) = 1.287 rad in the
    # middle and 1.367 rad at a pressing anchor's apex
    values = {"pipe.diameter": 0.08 + 0.6 * 0.13, "robot.revolute_limit": 1.33}
    plan = build_plan(resolve_gait(values))
    assert plan.modules_per_rise == 2
    assert np.all(np.abs(plan.phases[2].q_end[:7]) <= 1.33)


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"robot.module_count": 9},
        {"robot.module_count": 12, "gait.anchor_modules": 4},
        {"gait.anchor_modules": 2, "robot.module_count": 8},
    ],
)
def test_concertina_anchor_roles_are_the_groups_its_phases_hold(overrides):
    values = resolve_gait(overrides)
    plan = build_plan(values)
    held = {p.name: {i for i, a in enumerate(p.anchored) if a} for p in plan.phases}
    rear, front = held["push"], held["release_rear"]  # each holds one group alone
    assert len(rear) == len(front) == values["gait.anchor_modules"]
    assert min(rear) > max(front)
    expected = tuple(
        AnchorRole.REAR if i in rear else AnchorRole.FRONT if i in front else AnchorRole.NONE
        for i in range(values["robot.module_count"])
    )
    assert plan.anchor_roles == expected


def test_anchor_test_roles_are_its_rear_f_modules_and_rectilinear_has_none():
    plan = build_plan(resolve_gait({"gait.pattern": "anchor_test", "gait.anchor_modules": 4}))
    assert plan.anchor_roles == (AnchorRole.NONE,) * 4 + (AnchorRole.REAR,) * 4
    rectilinear = build_plan(resolve_gait({"gait.pattern": "rectilinear"}))
    assert rectilinear.anchor_roles == (AnchorRole.NONE,) * 8
