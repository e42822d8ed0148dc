"""The coupled step (snake_sim.coupled, snake_sim.quasistatic) against hand calculations.

Every expected number is worked out here from Coulomb's law, Newton's second
law under backward Euler and Hooke's law; none is taken from a run.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from snake_sim.model import GRAVITY, SimConfig, SnakeSim
from snake_sim.quasistatic import StepProblem, solve


# the convex program on its own --------------------------------------------------------
def block(mass, dt, push, cap, velocity=(0.0, 0.0)):
    """One point mass on the floor, pushed by `push` (N, 2-vector), one step."""
    inertia = mass / dt**2 * np.eye(2)
    return StepProblem(
        hessian=inertia,
        gradient=-np.asarray(push, float) - inertia @ np.asarray(velocity) * dt,
        floor_jx=np.array([[1.0, 0.0]]),
        floor_jy=np.array([[0.0, 1.0]]),
        floor_cap=np.array([cap]),
    )


@settings(max_examples=30, deadline=None)
@given(angle=st.floats(0.0, 2 * math.pi), excess=st.floats(0.1, 10.0))
def test_a_sliding_contact_gets_mu_n_against_its_velocity_in_any_direction(angle, excess):
    """Isotropic Coulomb: a push beyond mu N in direction angle (45 deg among them)
    slides the block that way, with friction exactly mu N opposite; a = (F - mu N)/m."""
    mass, dt, cap = 0.3, 0.01, 1.2
    u = np.array([math.cos(angle), math.sin(angle)])
    sol = solve(block(mass, dt, (cap + excess) * u, cap))
    # 1e-4, not tighter: on about 1 program in 700 Clarabel stops "AlmostSolved" at its
    # reduced tolerance, where the force is good to ~5e-5 of the cap (3000 seeded draws)
    tol = 1e-4
    assert sol.floor_force[0] == pytest.approx(-cap * u, abs=tol * cap)
    assert sol.dz == pytest.approx(excess / mass * dt**2 * u, abs=tol * cap / mass * dt**2)


def test_45_degrees_by_hand():
    cap = 2.0
    sol = solve(block(1.0, 0.01, (3.0, 3.0), cap))
    half = cap / math.sqrt(2.0)
    assert sol.floor_force[0] == pytest.approx([-half, -half], rel=1e-6)


def test_a_push_within_the_disc_moves_nothing():
    sol = solve(block(0.3, 0.01, (0.7, -0.7), 1.0))  # |push| = 0.99 < mu N = 1
    assert np.abs(sol.dz).max() < 1e-10
    assert sol.floor_force[0] == pytest.approx([-0.7, 0.7], rel=1e-6)


@pytest.mark.parametrize("stiffness, play, load", [(2e4, 2.5e-4, 3.0), (5e3, 0.0, -8.0)])
def test_a_compliant_joint_deflects_load_over_stiffness_plus_its_play(stiffness, play, load):
    """A body held by a joint of stiffness k and total play b, loaded by F from the
    centre of its play: it moves F/k + b/2; reversing the load moves it 2 F/k + b."""

    def hold(f, start):
        return StepProblem(
            hessian=np.array([[1e-6]]),
            gradient=np.array([-f]),
            dead_rows=np.array([[1.0]]),
            dead_offset=np.array([-start]),
            dead_stiffness=np.array([stiffness]),
            dead_play=np.array([play]),
        )

    sign = math.copysign(1.0, load)
    first = solve(hold(load, 0.0)).dz[0]
    assert first == pytest.approx(load / stiffness + sign * play / 2, rel=1e-6)
    back = solve(hold(-load, first)).dz[0]
    assert back == pytest.approx(-(2 * load / stiffness + sign * play), rel=1e-6)
    assert solve(hold(-load, first)).dead_force[0] == pytest.approx(load, rel=1e-6)


def test_a_torque_limited_servo_yields_at_its_stall_torque():
    """Huber spring: below stall k e, beyond it the servo gives way at tau_max."""
    k, tau_max = 20.0, 1.0

    def servo(torque):
        return StepProblem(
            hessian=np.array([[1e-6]]),
            gradient=np.array([-torque]),
            spring_rows=np.array([[1.0]]),
            spring_offset=np.array([0.0]),
            spring_stiffness=np.array([k]),
            spring_limit=np.array([tau_max]),
        )

    assert solve(servo(0.5)).dz[0] == pytest.approx(0.5 / k, rel=1e-6)
    assert solve(servo(0.5)).spring_force[0] == pytest.approx(-0.5, rel=1e-6)
    # beyond stall only the tiny regularising inertia resists: it runs away
    assert solve(servo(1.5)).dz[0] > 1e3


# the robot ------------------------------------------------------------------------------
def straight_on_slope(slope_deg, **friction):
    over = {"robot.module_count": 4, "pipe.slope_deg": slope_deg}
    over.update({f"friction.{k}": v for k, v in friction.items()})
    return SnakeSim(SimConfig.from_params(over))


STICTION = {"model": "stiction", "mu_static": 0.45, "mu_coulomb": 0.30, "mu_viscous": 0.0}


def test_a_straight_robot_on_a_slope_sticks_while_tan_a_is_below_mu_static():
    limit = math.degrees(math.atan(0.45))
    sim = straight_on_slope(limit - 0.3, **STICTION)
    for _ in range(100):
        snap = sim.step(0.01)
    assert abs(snap.head_x) < 1e-7
    # the floor carries the weight along the slope: m g sin(a) per module, uphill, in all;
    # how the rigid linear joints share it among the sticking modules is statically
    # indeterminate (each module's share is only bound by its capacity mu_s m g cos(a))
    a = math.radians(limit - 0.3)
    weight = 0.271 * GRAVITY
    assert snap.friction_force.sum() == pytest.approx(4 * weight * math.sin(a), rel=1e-6)
    assert (np.abs(snap.friction_force) <= 0.45 * weight * math.cos(a)).all()


def test_beyond_mu_static_it_breaks_away_and_slides_with_the_kinetic_law():
    """Contact memory: the static capacity mu_s N decides that the resting contacts
    break away; from that first step on they slide under the kinetic mu_c N.
    Backward Euler on the rigid body: v_k = v_{k-1} + g (sin a - mu_c cos a) dt,
    x_n = -dt sum v_k."""
    slope, dt, steps = math.degrees(math.atan(0.45)) + 1.0, 0.01, 30
    a = math.radians(slope)
    sim = straight_on_slope(slope, **STICTION)
    v, x = 0.0, 0.0
    for _ in range(steps):
        v += GRAVITY * (math.sin(a) - 0.30 * math.cos(a)) * dt
        x -= v * dt
        snap = sim.step(dt)
    assert snap.head_x == pytest.approx(x, rel=1e-4)
    weight = 0.271 * GRAVITY
    assert snap.friction_force == pytest.approx(np.full(4, 0.30 * weight * math.cos(a)), rel=1e-5)


def test_a_sliding_robot_keeps_the_kinetic_law_where_a_resting_one_would_hold():
    """Between atan(mu_c) and atan(mu_s): at rest it holds; once sliding (broken away
    on a steeper slope, then the slope eased) it keeps mu_c, decelerating or not by
    g (sin a - mu_c cos a): here it keeps accelerating, as Coulomb with memory says."""
    between = math.degrees(math.atan(0.40))  # mu_c 0.30 < tan = 0.40 < mu_s 0.45
    resting = straight_on_slope(between, **STICTION)
    for _ in range(50):
        snap = resting.step(0.01)
    assert abs(snap.head_x) < 1e-7
    sliding = straight_on_slope(between + 5.0, **STICTION)
    for _ in range(5):
        sliding.step(0.01)
    sliding.config = SimConfig.from_params(
        {
            "robot.module_count": 4,
            "pipe.slope_deg": between,
            **{f"friction.{k}": v for k, v in STICTION.items()},
        }
    )
    before = sliding.snapshot.velocity.mean()
    snap = sliding.step(0.01)
    a = math.radians(between)
    expected = before - GRAVITY * (math.sin(a) - 0.30 * math.cos(a)) * 0.01
    assert snap.velocity.mean() == pytest.approx(expected, rel=1e-4)


def test_the_linear_actuator_slows_with_its_load_as_a_dc_motor():
    """Extending the head's joint on a level dry floor: the load is the head's friction
    mu m g, so the speed is v_0 (1 - mu m g / F_stall) at the linear supply (6 V)."""
    for volts in (6.0, 3.0):
        cfg = SimConfig.from_params(
            {"robot.module_count": 3, "linear_supply_voltage": volts, "supply_voltage": 8.0}
        )
        sim = SnakeSim(cfg)
        sim.set_command(cfg.joint_names, [0, 0, 0.02, 0])
        for _ in range(60):
            snap = sim.step(0.01)
        v0, stall = 0.013 * volts / 6.0, 42.0 * volts / 6.0
        load = 0.40 * 0.271 * GRAVITY
        assert snap.joint_velocity[2] == pytest.approx(v0 * (1 - load / stall), rel=1e-4)
        assert snap.joint_effort[2] == pytest.approx(load, rel=1e-4)


def pressed_module(push, torque=1.0, mu=0.4, length=0.13, clearance=0.04, mass=0.271):
    """One module spanning the pipe, F on the +D/2 wall and B on the -D/2 wall, turned
    into them by a servo at its stall torque (a spring commanded 0.2 rad beyond), on
    two floor points, pushed towards -x at B by the chain behind it. Coordinates:
    the module centre's (x, y) and its heading; F = c + (a, b), B = c - (a, b)."""
    dt = 0.01
    phi = math.asin(clearance / length)
    a, b = 0.5 * length * math.cos(phi), 0.5 * length * math.sin(phi)
    weight = mass * GRAVITY
    inertia = np.diag([mass, mass, mass * length**2 / 12]) / dt**2
    return StepProblem(
        hessian=inertia,
        gradient=np.array([push, 0.0, push * b]),  # potential P dB_x, dB_x = dx + b dth
        floor_jx=np.array([[1.0, 0.0, -0.5 * b], [1.0, 0.0, 0.5 * b]]),
        floor_jy=np.array([[0.0, 1.0, 0.5 * a], [0.0, 1.0, -0.5 * a]]),
        floor_cap=np.full(2, 0.5 * mu * weight),
        wall_normal=np.array([[0.0, 1.0, a], [0.0, -1.0, a]]),  # dF_y, -dB_y
        wall_tangent=np.array([[1.0, 0.0, -b], [1.0, 0.0, b]]),  # dF_x, dB_x
        wall_gap=np.zeros(2),
        wall_mu=np.full(2, mu),
        spring_rows=np.array([[0.0, 0.0, 1.0]]),
        spring_offset=np.array([0.2]),
        spring_stiffness=np.array([torque / 0.05]),
        spring_limit=np.array([torque]),
    ), (a, b, weight)


def test_a_module_pressed_between_the_walls_holds_up_to_the_hand_force_then_slips():
    """By hand, at the onset of a slide towards -x (every friction at mu times its
    normal, along +x): the walls' lateral forces balance, lambda_F = lambda_B = lambda;
    moments about the centre: tau - lambda (a + mu b) - lambda (a - mu b) - b P = 0,
    so lambda = (tau - b P) / (2 a): the push at B unloads the servo's wedge (the
    torque coupling); along x: P = 2 mu lambda + mu W. Hence
        P* = mu (tau / a + W) / (1 + mu b / a),
    below the decoupled mu (tau / a + W) that ignores friction's moments."""
    mu, torque = 0.4, 1.0
    _, (a, b, weight) = pressed_module(0.0)
    p_star = mu * (torque / a + weight) / (1 + mu * b / a)
    decoupled = mu * (torque / a + weight)
    assert decoupled > 1.1 * p_star  # the coupling is first order here
    for push in np.linspace(0.2, 0.99, 5) * p_star:
        sol = solve(pressed_module(push)[0])
        assert np.abs(sol.dz[:2]).max() < 1e-9, push  # holds: nothing moves
        assert sol.spring_force[0] == pytest.approx(torque, rel=1e-6)
    for push in (1.01 * p_star, 0.5 * (p_star + decoupled)):
        sol = solve(pressed_module(push)[0])
        dx, dy, dth = sol.dz
        assert dx < -1e-7, push  # slips towards -x, though decoupled would hold
        # Anitescu's relaxed cone: each sliding wall contact moves off its wall by mu
        # times its slip (F: dF_y = dy + a dth = -mu |dF_x|; B likewise), here by a
        # small clockwise turn; the module's inertia against that turn and sideways
        # shift takes ~1 % of the wall forces, so they match the onset's
        # lambda = (tau - b P) / (2 a) to 2 % (docs/sim.md, "Why this formulation").
        assert dy + a * dth == pytest.approx(-mu * abs(dx - b * dth), rel=1e-4)
        assert -(dy - a * dth) == pytest.approx(-mu * abs(dx + b * dth), rel=1e-4)
        lam = (torque - b * push) / (2 * a)
        assert sol.wall_force == pytest.approx([lam, lam], rel=2e-2)
        assert sol.wall_friction == pytest.approx(mu * sol.wall_force, rel=1e-6)
