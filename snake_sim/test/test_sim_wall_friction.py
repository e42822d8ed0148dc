"""Wall friction in the coupled step (sim.wall_friction), by hand and across time steps.

relaxed (Anitescu's cone) lets a wall contact that slides by d in a step move off the
wall by mu |d|; lagged takes the wall's Coulomb friction on the last step's normal force
as a known-normal disc term, exact maximum dissipation (docs/sim.md, "Wall friction").
The expected numbers come from Coulomb's law and backward Euler, not from a run.
"""

import numpy as np
import pytest
from snake_common.params import resolve
from snake_gait.plan import build_plan
from snake_sim.model import SimConfig, SnakeSim
from snake_sim.quasistatic import Rows, StepProblem, solve
from snake_sim.step_solvers import Backend, make

from snake_sim import coupled

MASS, DT, MU, PRESS = 0.3, 0.01, 0.4, 5.0  # kg, s, wall mu, N pressing the mass on the wall


def pressed_block(push: float, relaxed_mu: float = 0.0) -> StepProblem:
    """A point mass at rest against a wall at +y (gap 0), pressed on it by PRESS and
    pushed along the wall (x) by push, for one step."""
    inertia = MASS / DT**2 * np.eye(2)
    return StepProblem(
        hessian=inertia,
        gradient=-np.array([push, PRESS]),
        wall_normal=np.array([[0.0, 1.0]]),
        wall_tangent=np.array([[1.0, 0.0]]),
        wall_gap=np.zeros(1),
        wall_mu=np.array([relaxed_mu]),
    )


def lagged(push: float) -> StepProblem:
    p = pressed_block(push)
    last = np.array([PRESS])  # the normal force of the step before: the same press
    pressed = coupled._lag_walls(p, Rows.of(p.wall_tangent, 2), 1.0, last)
    coupled._wall_friction(p, pressed, np.array([MU]), last)
    return p


@pytest.mark.parametrize("excess", [0.1, 1.0, 4.0])
def test_lagged_a_block_sliding_along_the_wall_gets_mu_n_and_stays_on_it(excess):
    """P beyond mu N: a = (P - mu N)/m along the wall, friction -mu N, the normal force N,
    and no motion off the wall."""
    push = MU * PRESS + excess
    sol = solve(lagged(push))
    assert sol.dz[0] == pytest.approx(excess / MASS * DT**2, rel=1e-4)
    assert abs(sol.dz[1]) < 1e-9 * DT**2
    assert sol.line_force[0] == pytest.approx(-MU * PRESS, rel=1e-4)
    assert sol.wall_force[0] == pytest.approx(PRESS, rel=1e-4)


def test_lagged_a_push_below_mu_n_moves_nothing():
    push = 0.9 * MU * PRESS
    sol = solve(lagged(push))
    assert np.abs(sol.dz).max() < 1e-10
    assert sol.line_force[0] == pytest.approx(-push, rel=1e-6)


@pytest.mark.parametrize("backend", list(Backend))
@pytest.mark.parametrize("excess", [-0.5, 1.0])
def test_lagged_every_backend_gives_the_hand_result(backend, excess):
    """The line term and the walls' single row in each backend; the active set's second
    call of the sliding block is its verified fast path (its first goes to Clarabel and
    gives the modes; a block wholly at rest gives none: mode_of judges sticking against
    the largest motion of the step, here Clarabel's 5e-10 m of noise)."""
    solver = make(backend)
    push = MU * PRESS + excess
    for _ in range(2):
        sol = solver(lagged(push))
        assert sol.dz[0] == pytest.approx(max(excess, 0.0) / MASS * DT**2, rel=1e-4, abs=1e-12)
        assert sol.line_force[0] == pytest.approx(-min(push, MU * PRESS), rel=1e-4)
        assert sol.wall_force[0] == pytest.approx(PRESS, rel=1e-4)
        assert sol.wall_friction[0] == 0.0
    if backend == Backend.ACTIVE_SET and excess > 0:
        assert solver.hits == 1


def test_relaxed_the_same_block_moves_off_the_wall_by_mu_times_its_slide():
    """The relaxed cone's artefact by hand: n dz + mu |t dz| <= 0 with the block pressed on
    the wall, so a slide d comes with a lift mu d (the dual is Coulomb's: friction mu N)."""
    sol = solve(pressed_block(MU * PRESS + 1.0, relaxed_mu=MU))
    assert sol.dz[0] > 0
    assert -sol.dz[1] == pytest.approx(MU * sol.dz[0], rel=1e-4)


ANCHOR_SLIDE = {  # the stability set-up on a slope its cycloid anchor cannot hold
    "gait.pattern": "anchor_test",
    "robot.module_count": 8,
    "gait.anchor_modules": 4,
    "gait.anchor_curve": "cycloid",
    "pipe.shape": "circular",
    "pipe.slope_deg": 40.0,
    "supply_voltage": 8.0,
}


def slide(dt: float) -> float:
    """Head x after the approach and one push of the anchor test, m."""
    plan = build_plan(resolve(ANCHOR_SLIDE))
    sim = SnakeSim(SimConfig.from_params({**ANCHOR_SLIDE, "sim.wall_friction": "lagged"}))
    names = list(plan.joint_names)
    start = sim.snapshot.head_x
    approach = plan.transition(np.zeros(len(names)))
    sim.follow(names, lambda t: approach.sample(t)[0], approach.duration, dt)
    sim.follow(names, lambda t: plan.sample(t)[0], plan.cycle_duration, dt)
    return sim.snapshot.head_x - start


def test_lagged_a_slipping_anchor_slides_the_same_at_5_and_10_ms():
    """The issue's 1 % between time steps, on a slide: with the relaxed cone the slide of a
    slipping anchor scales with the number of steps (docs/sim.md, "Wall friction")."""
    fine, coarse = slide(0.005), slide(0.01)
    assert fine < -1.0  # it does slip: metres down the slope
    assert coarse == pytest.approx(fine, rel=0.01)
