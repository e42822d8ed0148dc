"""Lateral equilibrium of the chain between the walls, and the wall normal forces.

Position-controlled servos are stiff springs up to their torque limit: joint j
exerts tau_j = clip(k (r_j - q_j), +-tau_max) towards its reference r_j. The
body's lateral shape is the one that minimises the servos' elastic energy
subject to |y| <= D/2 at both ends of every module body; its Lagrange multipliers are the
wall normal forces, and the optimality conditions are exactly tau = J^T lambda
with the rigid rows (y0, theta0) of J^T lambda ~ 0 (the walls' forces balance
among themselves; the floor's lateral friction is not needed). The torque
limit enters by iteratively reweighting the springs (the Huber form of the
saturated spring), so lambda is bounded by what the servos can produce.

Each call linearises y(z) around the current shape, solves the QP with a small
primal active-set method (exact, warm-started from the previous contacts) and
repeats a few times to absorb the nonlinearity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snake_sim import chain

# Rigid-body regularisation relative to the servo stiffness: a weak spring that
# keeps an unloaded body where it is (the floor's lateral friction does that on
# the robot); small enough that the walls' forces balance to ~1e-4 N.
RIGID_WEIGHT = 1e-4
TOL_Y = 1e-10  # m: a constraint violated by more than this is added
BATCH_ITERATIONS = 8
REAR_SLACK = 1e-6  # m


@dataclass
class Lateral:
    """The lateral solution of the decoupled statics: pose, wall forces, torques."""

    y0: float
    theta0: float
    q: np.ndarray  # revolute positions after the walls
    lam: np.ndarray  # (2N,) lateral wall force at F_1, B_1, .., F_N, B_N, N (>= 0)
    side: np.ndarray  # (2N,) +1 touching the +D/2 wall, -1 the -D/2 wall, 0 free
    torque: np.ndarray  # (N-1,) servo torque, N m
    active: list[int]  # active constraint ids (warm start of the next call)


def solve_lateral(
    y0: float,
    theta0: float,
    q: np.ndarray,
    s: np.ndarray,
    ref: np.ndarray,
    length: float,
    half_width: float,
    stiffness: float,
    tau_max: float,
    active: list[int] | None = None,
    iterations: int = 2,
) -> Lateral:
    """Joint angles and wall forces with the walls in the way (decoupled statics)."""
    n_points = 2 * (q.size + 1)
    q = q.copy()
    rigid = np.array([RIGID_WEIGHT * stiffness / length**2, RIGID_WEIGHT * stiffness])
    active = list(active or [])
    mu = np.zeros(0)
    # A retracted rod puts B_i on F_{i+1}: the joint's housing (F_{i+1}, moving with
    # the part behind the linear joint) meets the wall first, B_i only beyond it.
    slack = np.tile(np.tile([0.0, REAR_SLACK], n_points // 2), 2)
    for _ in range(iterations):
        theta = chain.headings(theta0, q)
        ell = chain.segment_lengths(length, s)
        _, y = chain.contact_points((0.0, y0), theta0, q, s, length)
        jac = chain.contact_jacobian(theta, ell, length)
        err = ref - q
        weight = np.full(q.size, stiffness)
        big = np.abs(err) * stiffness > tau_max
        weight[big] = tau_max / np.abs(err[big])
        h_inv = 1.0 / np.concatenate((rigid, weight))
        dz_free = np.concatenate(([0.0, 0.0], err))
        # Constraint c: g_c . dz <= b_c; ids 0..P-1 the +D/2 wall, P..2P-1 the -D/2 wall.
        g = np.vstack((jac, -jac))
        b = np.concatenate((half_width - y, half_width + y)) + slack
        active = _active_set(g, b, h_inv, dz_free, active)
        dz, mu = _solve_equality(g, b, h_inv, dz_free, active)
        y0 += dz[0]
        theta0 += dz[1]
        q += dz[2:]
    lam = np.zeros(n_points)
    side = np.zeros(n_points, dtype=int)
    for c, m in zip(active, mu, strict=True):
        k = c % n_points
        lam[k] += max(m, 0.0)
        side[k] = 1 if c < n_points else -1
    torque = np.clip(stiffness * (ref - q), -tau_max, tau_max)
    return Lateral(y0, theta0, q, lam, side, torque, active)


def _solve_equality(g, b, h_inv, dz_free, active):
    if not active:
        return dz_free.copy(), np.zeros(0)
    ga = g[active]
    m = (ga * h_inv) @ ga.T
    # Coincident points (a retracted rod) give equal rows; the small ridge splits
    # their force equally.
    m.flat[:: len(active) + 1] += 1e-10 * (np.trace(m) / len(active) + 1e-30)
    rhs = ga @ dz_free - b[active]
    try:
        mu = np.linalg.solve(m, rhs)
    except np.linalg.LinAlgError:
        mu = np.linalg.lstsq(m, rhs, rcond=None)[0]
    return dz_free - h_inv * (ga.T @ mu), mu


def _active_set(g, b, h_inv, dz_free, warm):
    n_points = g.shape[0] // 2
    viol = g @ dz_free - b
    active = sorted({c for c in warm if viol[c] > -1e-3} | set(np.flatnonzero(viol > TOL_Y)))
    # A point cannot press both walls: keep the more violated side.
    chosen: dict[int, int] = {}
    for c in active:
        k = c % n_points
        if k not in chosen or viol[c] > viol[chosen[k]]:
            chosen[k] = c
    active = sorted(chosen.values())
    for iteration in range(4 * g.shape[0]):
        dz, mu = _solve_equality(g, b, h_inv, dz_free, active)
        negative = mu < -1e-9 * max(1.0, np.abs(mu).max()) if mu.size else mu.astype(bool)
        if negative.any():
            # Drop every pulling contact at once first (fast when many change in a
            # step), then one at a time, which cannot cycle.
            if iteration < BATCH_ITERATIONS:
                active = [c for c, neg in zip(active, negative, strict=True) if not neg]
            else:
                active.pop(int(np.argmin(mu)))
            continue
        viol = g @ dz - b
        viol[active] = -np.inf
        if viol.max() > TOL_Y:
            # Add every violated point at once (its more violated side) first, then
            # only the most violated: batch adds against single drops can cycle.
            taken = {c % n_points for c in active}
            for c in np.argsort(-viol):
                if viol[c] <= TOL_Y:
                    break
                if c % n_points not in taken:
                    active.append(int(c))
                    taken.add(c % n_points)
                    if iteration >= BATCH_ITERATIONS:
                        break
            active.sort()
            continue
        break
    return active
