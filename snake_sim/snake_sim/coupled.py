"""The robot's coupled step: the chain, its joints, the floor and the walls in one
convex program (quasistatic.py), linearised about the current shape.

Coordinates z = (x0, y0, theta0, q_1..q_{N-1}, s_1..s_{N-1}) (chain.py). Each
module body carries its mass at its middle (and m L^2/12 about it), rests on
the floor at two points a quarter body length from its ends (half the support
each), and meets the walls with its ends F_i, B_i. docs/sim.md, "The coupled
step", gives the terms and why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from snake_sim import chain
from snake_sim.quasistatic import StepProblem, solve

GRAVITY = 9.80665
REST_TOL = 1e-9  # m per step: a contact that moved less is at rest (solver accuracy ~1e-11)
RIDGE = 1e-9  # relative to the inertia's diagonal: keeps the program strictly convex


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

    @classmethod
    def fresh(cls, n: int) -> Memory:
        z = chain.coordinate_count(n)
        rest = np.ones(2 * n, bool)
        zero = np.zeros(2 * n)
        return cls(np.zeros(z), rest, zero, ~rest, rest.copy(), zero.copy(), ~rest, np.zeros(n))


@dataclass
class Coupled:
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
    status: str


def step(cfg, head, theta0, q, s, rev_ref, nut, memory: Memory, dt: float) -> Coupled:
    """One step of the coupled problem from the state (head, theta0, q, s) with servo
    references rev_ref and linear nut positions nut; cfg is a model.SimConfig."""
    n = cfg.module_count
    length, mass = cfg.module_length, cfg.module_mass
    law, pipe = cfg.friction, cfg.pipe
    theta = chain.headings(theta0, q)
    ell = chain.segment_lengths(length, s)
    px, py = chain.points(tuple(head), theta0, q, s, length)
    mods = np.arange(n)
    # points: ends F, B (2N), floor contacts (2N), centres (N)
    ends_m = np.repeat(mods, 2)
    ends_o = np.tile([0.0, length], n)
    floor_o = np.tile([0.25 * length, 0.75 * length], n)
    module = np.concatenate((ends_m, ends_m, mods))
    offset = np.concatenate((ends_o, floor_o, np.full(n, 0.5 * length)))
    jx, jy = chain.planar_jacobian(theta, ell, module, offset)
    x = px[module] - offset * np.cos(theta[module])
    y = py[module] - offset * np.sin(theta[module])
    e, f, c = slice(0, 2 * n), slice(2 * n, 4 * n), slice(4 * n, 5 * n)

    jt = chain.heading_jacobian(n)
    inertia = mass * (jx[c].T @ jx[c] + jy[c].T @ jy[c]) + (mass * length**2 / 12.0) * (jt.T @ jt)
    hessian = inertia / dt**2
    slope = pipe.slope
    gradient = mass * GRAVITY * math.sin(slope) * jx[c].sum(axis=0) - inertia @ memory.dz / dt**2

    weight = np.full(n, mass * GRAVITY * math.cos(slope))
    support, _ = pipe.normal_forces(weight, memory.lateral)
    floor_normal = np.repeat(0.5 * support, 2)
    visc = law.viscous_coefficient
    if visc > 0:
        w = visc * floor_normal / dt
        hessian = hessian + (jx[f].T * w) @ jx[f] + (jy[f].T * w) @ jy[f]
    hessian[np.diag_indices_from(hessian)] += RIDGE * np.abs(np.diag(inertia)).max() / dt**2
    floor_mu = _coefficient(law, memory.floor_rest, memory.floor_speed)  # -x scale: in the cone

    side = np.where(y[e] >= 0.0, 1.0, -1.0)
    half = 0.5 * pipe.clearance
    beta = pipe.wall_incline
    wall_mu = _coefficient(law, memory.wall_rest, memory.wall_speed, memory.wall_back)
    wall_mu = wall_mu + np.where(memory.wall_rest, 0.0, visc * memory.wall_speed)
    wall_mu = wall_mu / math.cos(beta)  # friction on the wall normal lambda / cos(beta)

    k_rev = cfg.stiffness
    nq = n - 1
    rev_idx = 3 + np.arange(nq)
    lin_idx = n + 2 + np.arange(nq)
    problem = StepProblem(
        hessian=hessian,
        gradient=gradient,
        floor_jac=np.stack((jx[f], jy[f]), axis=1),
        floor_cap=floor_mu * floor_normal,
        floor_back=np.full(2 * n, law.backward_scale),
        wall_normal=side[:, None] * jy[e],
        wall_tangent=jx[e],
        wall_gap=half - side * y[e],
        wall_mu=wall_mu,
        spring_index=rev_idx,
        spring_offset=rev_ref - q,
        spring_stiffness=np.full(nq, k_rev),
        spring_limit=np.full(nq, cfg.limits.tau_max),
    )
    if cfg.linear_stiffness > 0:
        problem.dead_index = lin_idx
        problem.dead_offset = nut - s
        problem.dead_stiffness = np.full(nq, cfg.linear_stiffness)
        problem.dead_play = np.full(nq, cfg.linear_backlash)
    else:
        problem.fixed_index = lin_idx
        problem.fixed_value = nut - s
    sol = solve(problem)
    dz = sol.dz
    lin_force = sol.dead_force if cfg.linear_stiffness > 0 else sol.fixed_force

    lam = sol.wall_force
    lateral = lam[0::2] + lam[1::2]
    _, wall_normal = pipe.normal_forces(weight, lateral)
    wall_fx = sol.wall_friction
    friction_x = sol.floor_force[:, 0].reshape(n, 2).sum(axis=1) + wall_fx.reshape(n, 2).sum(axis=1)
    floor_d = np.hypot(jx[f] @ dz, jy[f] @ dz)
    wall_dx = jx[e] @ dz
    touching = lam > 1e-9
    new_memory = Memory(
        dz=dz,
        floor_rest=floor_d <= REST_TOL,
        floor_speed=floor_d / dt,
        floor_back=(jx[f] @ dz) < -REST_TOL,
        wall_rest=np.abs(wall_dx) <= REST_TOL,
        wall_speed=np.abs(wall_dx) / dt,
        wall_back=wall_dx < -REST_TOL,
        lateral=lateral,
    )
    return Coupled(
        dz=dz,
        torque=sol.spring_force,
        linear_force=lin_force,
        lam=lam,
        side=np.where(touching, side, 0.0).astype(int),
        wall_normal=wall_normal,
        support=support,
        friction_x=friction_x,
        velocity_x=(jx[c] @ dz) / dt,
        memory=new_memory,
        status=sol.status,
    )


def _coefficient(law, rest, speed, back=None):
    """Contact memory: static capacity after rest, the kinetic law while sliding
    (towards -x scaled by the surface's backward_scale when back is given)."""
    mu = np.where(rest, law.static_coefficient(), law.dry_coefficient(speed))
    if back is None:
        return mu
    return mu * np.where(back & ~rest, law.backward_scale, 1.0)
