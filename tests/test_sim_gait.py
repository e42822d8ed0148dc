"""snake_gait's concertina plan in the simulator with ideal anchoring, against eq. (1).

The simulator is the independent check of the gait's pattern: the head advance
per cycle must match eq. (1), computed here from the equation for each
geometry, in every cycle (a slipping anchor or a stalled joint would show in
the second).
"""

import math

import numpy as np
import pytest
from snake_common.params import resolve
from snake_gait.plan import build_plan
from snake_sim.model import SimConfig, SnakeSim

L, W, STROKE = 0.13, 0.08, 0.05
DT = 0.02


def eq1(d_over_l, protrusion):
    return 2 * L * (1 - math.cos(math.asin(d_over_l))) + 2 * protrusion


def advances(d_over_l, protrusion, cycles=2):
    over = {
        "robot.module_length": L,
        "robot.module_width": W,
        "pipe.diameter": d_over_l * L + W,
        "gait.linear_protrusion": protrusion,
        "robot.revolute_limit": 3.1416,
        "robot.servo_torque": 20.0,
        "friction.mu_coulomb": 1.0,
    }
    plan = build_plan(resolve(over))
    sim = SnakeSim(SimConfig.from_params(over))
    names = list(plan.joint_names)
    approach = plan.transition(np.zeros(len(names)))
    sim.follow(names, lambda t: approach.sample(t)[0], approach.duration + 0.5, DT)
    heads = [sim.snapshot.head_x]
    for _ in range(cycles):
        sim.follow(names, lambda t: plan.sample(t)[0], plan.cycle_duration, DT)
        heads.append(sim.snapshot.head_x)
    return np.diff(heads)


@pytest.mark.parametrize("protrusion", [0.0, 0.5 * STROKE, STROKE])
@pytest.mark.parametrize("d_over_l", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_gait_plan_advance_per_cycle_matches_eq1(d_over_l, protrusion):
    expected = eq1(d_over_l, protrusion)
    for advance in advances(d_over_l, protrusion):
        assert advance == pytest.approx(expected, rel=0.02)
