"""The robot's coupled step: the chain, its joints, the floor and the walls in one
convex program (quasistatic.py), linearised about the current shape.

State in the chain's coordinates z = (x0, y0, theta0, q, s) (chain.py). Each
module body carries its mass at its middle (and m L^2/12 about it), rests on
the floor at two points a quarter body length from its ends (half the support
each), and meets the walls with its ends F_i, B_i. docs/sim.md, "The coupled
step", gives the terms and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from snake_sim import chain, quasistatic, tube
from snake_sim.quasistatic import Rows, StepProblem
from snake_sim.settings import WallFriction

GRAVITY = 9.80665
REST_TOL = 1e-9  # m per step: a contact that moved less is at rest (solver accuracy ~1e-11)
KINETIC_ITERATIONS = 4
RIDGE = 1e-9  # relative to the inertia's diagonal: keeps the program strictly convex
# N: an end the walls press harder has wall friction (lagged). An interior point leaves
# up to 1e-11 N on a wall row that does not touch; a press is 0.1 N and more (the
# concertina drive of test_sim_solvers): any threshold between tells them apart.
PRESSED = 1e-6


@dataclass
class Memory:
    """What a step hands to the next: its increment (inertia) and each contact's state."""

    dz: np.ndarray
    floor_rest: np.ndarray  # (2N,) contact at rest in the last step: static capacity
    floor_speed: np.ndarray  # (2N,) m/s
    floor_back: np.ndarray  # (2N,) last motion was towards -x
    wall_rest: np.ndarray  # (2N,) per body end
    wall_speed: np.ndarray
    wall_back: np.ndarray
    lateral: np.ndarray  # (N,) lateral wall force per module (the tube's wedge, lagged)
    wall_force: np.ndarray  # (2N,) normal force per body end (lagged wall friction's normal)

    @classmethod
    def fresh(cls, n: int) -> Memory:
        """The memory of a body of n modules at rest, before its first step."""
        z = 4 * n - 1  # maximal coordinates of the step (coupled.step)
        rest = np.ones(2 * n, bool)
        zero = np.zeros(2 * n)
        return cls(
            np.zeros(z),
            rest,
            zero,
            ~rest,
            rest.copy(),
            zero.copy(),
            ~rest,
            np.zeros(n),
            zero.copy(),
        )


@dataclass
class Coupled:
    """One coupled step's outcome: motion, joint and contact forces, solver status."""

    dz: np.ndarray
    torque: np.ndarray  # (N-1,) servo torque, N m
    linear_force: np.ndarray  # (N-1,) linear joint force, N (> 0 pushing apart)
    lam: np.ndarray  # (2N,) lateral wall force at F_1, B_1, .., F_N, B_N
    side: np.ndarray  # (2N,) +1 / -1 wall pressed, 0 free
    wall_normal: np.ndarray  # (N,) wall normal per module
    support: np.ndarray  # (N,) floor normal per module
    friction_x: np.ndarray  # (N,) x friction (floor + walls) per module
    velocity_x: np.ndarray  # (N,) module centre x velocity
    memory: Memory
    status: str  # the last solve's (Clarabel's status name: "Solved" when it converged)
    iterations: int  # interior-point iterations of every solve of the step
    solves: int  # programs solved (1 + the kinetic fixed point's re-solves)
    fast_solves: int  # of them, solved by the active-set fast path (sim.solver active_set)


def _points(theta, module, offset):
    """d x and d y / d(maximal coordinates) of points at offset behind module's F, as
    Rows: dx = dX_i + a sin(theta_i) dTheta_i, dy = dY_i - a cos(theta_i) dTheta_i."""
    rows = np.tile(np.arange(module.size), 2)
    th = theta[module]
    one = np.ones(module.size)
    jx = Rows(rows, np.concatenate((3 * module, 3 * module + 2)),
              np.concatenate((one, offset * np.sin(th))), module.size)  # fmt: skip
    jy = Rows(rows, np.concatenate((3 * module + 1, 3 * module + 2)),
              np.concatenate((one, -offset * np.cos(th))), module.size)  # fmt: skip
    return jx, jy


def _gram(theta, module, offset, weight, extra_turn=None):
    """sum_k weight_k |d p_k|^2 (+ extra_turn_i dTheta_i^2) as a symmetric Rows: the
    3 x 3 block of each point's module (points at offset behind its F)."""
    th = theta[module]
    sx, cy = offset * np.sin(th), -offset * np.cos(th)
    x, y, t = 3 * module, 3 * module + 1, 3 * module + 2
    rows = np.concatenate((x, y, t, x, t, y, t))
    cols = np.concatenate((x, y, t, t, x, t, y))
    turn = weight * (sx * sx + cy * cy)
    vals = np.concatenate(
        (weight, weight, turn, weight * sx, weight * sx, weight * cy, weight * cy)
    )
    if extra_turn is not None:
        rows = np.concatenate((rows, 3 * np.arange(extra_turn.size) + 2))
        cols = np.concatenate((cols, 3 * np.arange(extra_turn.size) + 2))
        vals = np.concatenate((vals, extra_turn))
    return rows, cols, vals


def _joints(theta, ell, n):
    """F_{j+1} = F_j - (L + s_j) e(theta_j), linearised: 2 rows per joint."""
    j = np.arange(n - 1)
    c, sn, arm = np.cos(theta[:-1]), np.sin(theta[:-1]), ell[:-1]
    rx, ry = 2 * j, 2 * j + 1
    rows = np.concatenate((rx, rx, rx, rx, ry, ry, ry, ry))
    cols = np.concatenate(
        (3 * j + 3, 3 * j, 3 * j + 2, 3 * n + j, 3 * j + 4, 3 * j + 1, 3 * j + 2, 3 * n + j)
    )
    one = np.ones(n - 1)
    vals = np.concatenate((one, -one, -arm * sn, c, one, -one, arm * c, sn))
    return Rows(rows, cols, vals, 2 * (n - 1))


def step(
    cfg, head, theta0, q, s, rev_ref, nut, memory: Memory, dt: float, solve=quasistatic.solve
) -> Coupled:
    """One step of the coupled problem from the state (head, theta0, q, s) with servo
    references rev_ref and linear nut positions nut; cfg is a model.SimConfig; solve
    is the program's backend (step_solvers.make; the reference by default).

    The program is posed in maximal coordinates (each module's front point and
    heading, and the linear joints' lengths, tied by the joint equations), where
    every Jacobian is local and the solver's work grows linearly with N; the
    increments are mapped back to the chain's coordinates."""
    n = cfg.module_count
    nq = n - 1
    n_var = 4 * n - 1
    length, mass = cfg.module_length, cfg.module_mass
    law, pipe = cfg.friction, cfg.pipe
    theta = chain.headings(theta0, q)
    ell = chain.segment_lengths(length, s)
    _, py = chain.points(tuple(head), theta0, q, s, length)
    mods = np.arange(n)
    ends_m = np.repeat(mods, 2)
    ends_o = np.tile([0.0, length], n)
    floor_o = np.tile([0.25 * length, 0.75 * length], n)
    ex, ey = _points(theta, ends_m, ends_o)
    fx, fy = _points(theta, ends_m, floor_o)
    cx, _ = _points(theta, mods, np.full(n, 0.5 * length))
    end_y = py[ends_m] - ends_o * np.sin(theta[ends_m])

    heading_idx = 3 * mods + 2
    # inertia: the mass at the body's middle, m L^2 / 12 about it
    inertia = _gram(theta, mods, np.full(n, 0.5 * length), np.full(n, mass),
                    np.full(n, mass * length**2 / 12.0))  # fmt: skip
    inertia = Rows(inertia[0], inertia[1], inertia[2], n_var)
    slope = pipe.slope
    gradient = np.bincount(cx.col, cx.val, minlength=n_var) * (mass * GRAVITY * math.sin(slope))
    gradient = gradient - inertia.dot(memory.dz) / dt**2
    h_rows, h_cols, h_vals = [inertia.row], [inertia.col], [inertia.val / dt**2]

    weight = np.full(n, mass * GRAVITY * math.cos(slope))
    visc = law.viscous_coefficient
    if pipe.rolls:
        # each support section rolls on its lower corners (tube.py): gravity's
        # potential linearised about its y, the corners' slide R dphi in the disc
        sec = pipe.section
        floor_y = py[ends_m] - floor_o * np.sin(theta[ends_m])
        section_weight = np.repeat(0.5 * weight, 2)
        terms = tube.step_terms(sec, floor_y, section_weight, fy, n_var)
        gradient = gradient + terms.gradient
        h_rows.append(terms.hessian[0]), h_cols.append(terms.hessian[1])
        h_vals.append(terms.hessian[2])
        floor_jy, floor_normal = terms.floor_jy, terms.normal
        support = floor_normal.reshape(n, 2).sum(axis=1)
        if visc > 0:  # eq. (7) on the corners' slide (dx, R dphi)
            for rows in (fx, floor_jy):
                r, c, v = tube.row_gram(rows, visc * floor_normal / dt)
                h_rows.append(r), h_cols.append(c), h_vals.append(v)
        half, wall_cos = sec.rho, math.cos(sec.gamma)  # on its side: both corners on the wall
    else:
        support, _ = pipe.normal_forces(weight, memory.lateral)
        floor_normal = np.repeat(0.5 * support, 2)
        floor_jy = fy
        if visc > 0:  # eq. (7): mu_v N |v| dissipates mu_v N |d|^2 / (2 dt) per step
            r, c, v = _gram(theta, ends_m, floor_o, visc * floor_normal / dt)
            h_rows.append(r), h_cols.append(c), h_vals.append(v)
        half, wall_cos = 0.5 * pipe.clearance, math.cos(pipe.wall_incline)
    h_rows.append(np.arange(n_var)), h_cols.append(np.arange(n_var))
    h_vals.append(np.full(n_var, RIDGE * mass / dt**2))
    hessian = Rows(np.concatenate(h_rows), np.concatenate(h_cols), np.concatenate(h_vals), n_var)
    floor_mu = _coefficient(law, memory.floor_rest, memory.floor_speed)  # -x scale: in the cone

    side = np.where(end_y >= 0.0, 1.0, -1.0)
    lagged = cfg.wall_friction == WallFriction.LAGGED
    # lagged: the walls' Coulomb friction on the last step's normal force, as a known-
    # normal disc term (its -x scale in the cone, as the floor's); relaxed: Anitescu's cone
    wall_mu = _wall_coefficient(law, memory.wall_rest, memory.wall_speed,
                                None if lagged else memory.wall_back, visc, wall_cos)  # fmt: skip

    j = np.arange(nq)
    bend = Rows(np.tile(j, 2), np.concatenate((3 * j + 5, 3 * j + 2)),
                np.repeat([1.0, -1.0], nq), nq)  # fmt: skip
    stretch = Rows(j, 3 * n + j, np.ones(nq), nq)
    joints = _joints(theta, ell, n)
    floor_cap = floor_mu * floor_normal
    problem = StepProblem(
        hessian=hessian,
        gradient=gradient,
        floor_jx=fx,
        floor_jy=floor_jy,
        floor_cap=floor_cap,
        floor_back=np.full(2 * n, law.backward_scale),
        wall_normal=ey.scaled(side),
        wall_tangent=ex,
        wall_gap=half - side * end_y,
        wall_mu=wall_mu,
        spring_rows=bend,
        spring_offset=rev_ref - q,
        spring_stiffness=np.full(nq, cfg.stiffness),
        spring_limit=np.full(nq, cfg.limits.tau_max),
        eq_rows=joints,
        eq_value=np.zeros(2 * nq),
    )
    pressed = _lag_walls(problem, ex, law.backward_scale, memory.wall_force) if lagged else None
    _wall_friction(problem, pressed, wall_mu, memory.wall_force)
    creep = _creep(problem, law, fx, fy, floor_cap, dt)
    rigid = cfg.linear_stiffness <= 0
    if rigid:
        problem.eq_rows = joints.stacked(stretch)
        problem.eq_value = np.concatenate((np.zeros(2 * nq), nut - s))
    else:
        problem.dead_rows = stretch
        problem.dead_offset = nut - s
        problem.dead_stiffness = np.full(nq, cfg.linear_stiffness)
        problem.dead_play = np.full(nq, cfg.linear_backlash)
    sol = solve(problem)
    iterations, solves, fast = sol.iterations, 1, int(sol.fast_path)
    # Contact memory: the static capacity decides whether a resting contact breaks
    # away; a contact that slides in this step does so under its kinetic law at this
    # step's speed (the Stribeck decay, the stiction drop), found by a fixed point of
    # a few solves. Nothing to do for Coulomb and viscous, whose capacity at rest is
    # the kinetic mu_c.
    for _ in range(KINETIC_ITERATIONS):
        floor_v = np.hypot(fx.dot(sol.dz), floor_jy.dot(sol.dz)) / dt
        wall_v = np.abs(ex.dot(sol.dz)) / dt
        new_floor = _coefficient(law, floor_v * dt <= REST_TOL, floor_v)
        new_wall = _wall_coefficient(law, wall_v * dt <= REST_TOL, wall_v,
                                     None if lagged else memory.wall_back, visc, wall_cos)  # fmt: skip
        change = max(np.abs(new_floor - floor_mu).max(), np.abs(new_wall - wall_mu).max())
        if change <= 1e-6 * max(law.mu_static, law.mu_coulomb):
            break
        floor_mu, wall_mu = new_floor, new_wall
        floor_cap = problem.floor_cap = floor_mu * floor_normal
        _wall_friction(problem, pressed, wall_mu, memory.wall_force)
        _creep(problem, law, fx, fy, floor_cap, dt, creep)
        sol = solve(problem)
        iterations, solves, fast = iterations + sol.iterations, solves + 1, fast + sol.fast_path
    dzm = sol.dz
    dth = dzm[heading_idx]
    dz = np.concatenate((dzm[:2], [dth[0]], np.diff(dth), dzm[3 * n :]))
    lin_force = sol.eq_force[2 * nq :] if rigid else sol.dead_force

    lam = sol.wall_force
    lateral = lam[0::2] + lam[1::2]
    if pipe.rolls:
        wall_normal = lateral / wall_cos
    else:
        _, wall_normal = pipe.normal_forces(weight, lateral)
    floor_force = sol.floor_force
    if lagged:
        wall_fx = np.zeros(2 * n)
        wall_fx[pressed] = sol.line_force
    else:
        wall_fx = sol.wall_friction
    floor_dx = fx.dot(dzm)
    # the viscous part of the floor friction lives in the quadratic term, not a multiplier
    floor_fx = floor_force[:, 0] - visc * floor_normal * floor_dx / dt
    if creep is not None:  # the floor's dry friction is the creep springs' force
        floor_fx = floor_fx + sol.spring_force[nq : nq + 2 * n]
    friction_x = floor_fx.reshape(n, 2).sum(axis=1) + wall_fx.reshape(n, 2).sum(axis=1)
    floor_d = np.hypot(floor_dx, floor_jy.dot(dzm))
    wall_dx = ex.dot(dzm)
    new_memory = Memory(
        dz=dzm,
        floor_rest=floor_d <= REST_TOL,
        floor_speed=floor_d / dt,
        floor_back=floor_dx < -REST_TOL,
        wall_rest=np.abs(wall_dx) <= REST_TOL,
        wall_speed=np.abs(wall_dx) / dt,
        wall_back=wall_dx < -REST_TOL,
        lateral=lateral,
        wall_force=lam,
    )
    return Coupled(
        dz=dz,
        torque=sol.spring_force[:nq],
        linear_force=lin_force,
        lam=lam,
        side=np.where(lam > 1e-9, side, 0.0).astype(int),
        wall_normal=wall_normal,
        support=support,
        friction_x=friction_x,
        velocity_x=cx.dot(dzm) / dt,
        memory=new_memory,
        status=sol.status,
        iterations=iterations,
        solves=solves,
        fast_solves=fast,
    )


def _coefficient(law, rest, speed, back=None):
    """Contact memory: static capacity after rest, the kinetic law while sliding
    (towards -x scaled by the surface's backward_scale when back is given)."""
    mu = np.where(rest, law.static_coefficient(), law.dry_coefficient(speed))
    if back is None:
        return mu
    return mu * np.where(back & ~rest, law.backward_scale, 1.0)


def _wall_coefficient(law, rest, speed, back, visc, wall_cos):
    """The walls' friction coefficient on lambda: the contact memory's, the viscous part
    at the last speed, over cos(beta) (the wall's normal is lambda / cos(beta))."""
    mu = _coefficient(law, rest, speed, back) + np.where(rest, 0.0, visc * speed)
    return mu / wall_cos


def _lag_walls(problem: StepProblem, ex: Rows, back: float, last: np.ndarray) -> np.ndarray:
    """Wall friction as known-normal Coulomb terms (docs/sim.md, "Wall friction"): the
    tangential motion ex dz of each body end the walls pressed in the last step (normal
    force `last` above PRESSED) in a line term, its capacity set by _wall_friction, and
    the walls' rows without friction. Returns which ends have one. An end not pressed
    gets none: with a zero capacity its term's epigraph variable is all but free, which
    cost Clarabel the accuracy of its forces (servo torques off by 2e-5 of the stall
    torque on the concertina drive of test_sim_solvers)."""
    pressed = last > PRESSED
    problem.line_rows = ex.take(np.flatnonzero(pressed))
    problem.line_back = np.full(int(pressed.sum()), back)
    problem.wall_mu = np.zeros_like(problem.wall_mu)
    return pressed


def _wall_friction(problem: StepProblem, pressed: np.ndarray | None, wall_mu: np.ndarray,
                   wall_force: np.ndarray) -> None:  # fmt: skip
    """The walls' friction coefficients into the program: lagged (pressed: the ends with
    a line term), each pressed end's capacity mu times its normal force of the last
    step; relaxed (pressed None), the cone's mu."""
    if pressed is None:
        problem.wall_mu = wall_mu
    else:
        problem.line_cap = (wall_mu * wall_force)[pressed]


def _creep(problem: StepProblem, law, fx: Rows, fy: Rows, cap: np.ndarray, dt: float,
           servos: tuple | None = None) -> tuple | None:  # fmt: skip
    """The creep regime (docs/sim.md, "Creep"): with a creep width w > 0 every floor
    contact's dry friction is a Huber spring on its x and on its y displacement d,
    force cap sat(d / (w dt)): linear below the speed w (creep under any load), the
    Coulomb capacity above, implicit in the convex program so that no time step is
    too long for it. The floor's Coulomb disc is then off. Returns the servos' own
    spring terms (to rebuild from on a re-solve), None without creep."""
    if law.creep_width <= 0:
        return None
    if servos is None:
        servos = (problem.spring_rows, problem.spring_offset, problem.spring_stiffness,
                  problem.spring_limit)  # fmt: skip
    rows, offset, stiffness, limit = servos
    both = np.concatenate((cap, cap))
    problem.spring_rows = rows.stacked(fx, fy)
    problem.spring_offset = np.concatenate((offset, np.zeros(both.size)))
    problem.spring_stiffness = np.concatenate((stiffness, both / (law.creep_width * dt)))
    problem.spring_limit = np.concatenate((limit, both))
    problem.floor_cap = np.zeros_like(cap)
    return servos
