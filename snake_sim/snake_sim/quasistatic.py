"""One convex program per step: joints, contacts and friction solved together.

The step's unknowns are the increments dz of the generalised coordinates. The
program is an incremental potential in the spirit of Pang and Tedrake's convex
quasi-static time-stepping (ICRA 2021; docs/sim.md, "The coupled step"):

    minimise  1/2 dz' H dz + g' dz                   inertia, viscous friction, weight
            + sum_s  huber_s(dz[i_s] - o_s)           torque-limited servo springs
            + sum_d  deadzone_d(dz[i_d] - o_d)        compliant joints with play
            + sum_c  cap_c |(a_c(Jx_c dz), Jy_c dz)|  floor contacts (isotropic Coulomb disc;
                                                      a_c(d) = d, or b_c d for d < 0 when the
                                                      surface is asymmetric)
    subject to  n_w' dz + mu_w |t_w' dz| <= gap_w     walls (Anitescu's relaxed cone)
                dz[i_f] = v_f                         rigid joints

Every term is convex, so the minimiser is unique and its optimality conditions
are the force balance: the multipliers are the contact forces, and every
generalised force (joint torques included) is J' of them. The floor friction
term is exact Coulomb with a known normal (maximum dissipation: the force is
cap times the unit vector opposite the displacement, or anything in the disc
when the contact sticks). At the walls, where the normal force is unknown, the
relaxed cone lets a sliding contact separate by mu |t' dz| per step; a
sticking one (t' dz = 0) obeys Coulomb exactly.

Solved with Clarabel (interior point, second-order cones), chosen by benchmark
(docs/sim.md, "Numerics").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import clarabel
import numpy as np
from scipy import sparse

TOL = 1e-10
MIN_WEIGHT = 1e-12  # a cost coefficient below this is dropped (would leave a free variable)


@dataclass
class StepProblem:
    hessian: np.ndarray  # (n, n), symmetric positive semidefinite
    gradient: np.ndarray  # (n,)
    floor_jac: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 0)))  # (C, 2, n)
    floor_cap: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (C,) mu N
    floor_back: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (C,) scale for -x
    wall_normal: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (W, n)
    wall_tangent: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (W, n)
    wall_gap: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (W,)
    wall_mu: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (W,)
    spring_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    spring_offset: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spring_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spring_limit: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dead_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    dead_offset: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dead_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dead_play: np.ndarray = field(default_factory=lambda: np.zeros(0))  # total play
    fixed_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    fixed_value: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class StepSolution:
    dz: np.ndarray
    floor_force: np.ndarray  # (C, 2) friction force on each floor contact
    wall_force: np.ndarray  # (W,) normal force, >= 0, along -normal
    wall_friction: np.ndarray  # (W,) friction force along +tangent
    spring_force: np.ndarray  # (S,) generalised force of each spring on its coordinate
    dead_force: np.ndarray  # (D,)
    fixed_force: np.ndarray  # (F,) generalised force holding each rigid coordinate
    status: str


def _settings() -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False
    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = TOL
    s.tol_ktratio = 1e-8
    s.max_iter = 60
    return s


_SETTINGS = _settings()


def solve(p: StepProblem) -> StepSolution:
    """Minimise the step's potential; return the increment and every contact force."""
    n = p.gradient.size
    ns, nd, nc, nw, nf = (
        p.spring_index.size,
        p.dead_index.size,
        p.floor_cap.size,
        p.wall_gap.size,
        p.fixed_index.size,
    )
    cap = np.maximum(p.floor_cap, 0.0)
    use_floor = cap > MIN_WEIGHT
    nc_used = int(use_floor.sum())
    back = p.floor_back[use_floor] if p.floor_back.size else np.ones(nc_used)
    # variables: dz | p_s (spring part) | t_s (yield part) | u_d (beyond the play)
    #            | t_c (friction epigraph) | w_c (|x displacement|, scaled for -x)
    o_p, o_t, o_u, o_c = n, n + ns, n + 2 * ns, n + 2 * ns + nd
    o_w = o_c + nc_used
    nx = o_w + nc_used
    diag = np.concatenate(
        (
            np.zeros(n),
            np.maximum(p.spring_stiffness, MIN_WEIGHT),
            np.zeros(ns),
            np.maximum(p.dead_stiffness, MIN_WEIGHT),
            np.zeros(2 * nc_used),
        )
    )
    big_p = np.diag(diag)
    big_p[:n, :n] += p.hessian
    q = np.concatenate(
        (
            p.gradient,
            np.zeros(ns),
            np.maximum(p.spring_limit, MIN_WEIGHT),
            np.zeros(nd),
            cap[use_floor],
            np.zeros(nc_used),
        )
    )
    jac = p.floor_jac[use_floor]
    rows, rhs = [], []
    # zero cone: rigid coordinates
    a_fix = np.zeros((nf, nx))
    a_fix[np.arange(nf), p.fixed_index] = 1.0
    rows.append(a_fix)
    rhs.append(p.fixed_value)
    # nonnegative cone: springs (|e - p| <= t), dead zones (|e - u| <= play/2), walls,
    # floor x displacement (w >= dx, w >= -b dx)
    a_s = np.zeros((2 * ns, nx))
    r = np.arange(ns)
    for sign, off in ((1.0, 0), (-1.0, ns)):
        a_s[off + r, p.spring_index] = sign
        a_s[off + r, o_p + r] = -sign
        a_s[off + r, o_t + r] = -1.0
    rows.append(a_s)
    rhs.append(np.concatenate((p.spring_offset, -p.spring_offset)))
    a_d = np.zeros((2 * nd, nx))
    r = np.arange(nd)
    for sign, off in ((1.0, 0), (-1.0, nd)):
        a_d[off + r, p.dead_index] = sign
        a_d[off + r, o_u + r] = -sign
    rows.append(a_d)
    half = 0.5 * p.dead_play
    rhs.append(np.concatenate((p.dead_offset + half, -p.dead_offset + half)))
    a_w = np.zeros((2 * nw, nx))
    if nw:
        fric = p.wall_mu[:, None] * p.wall_tangent
        a_w[:nw, :n] = p.wall_normal + fric
        a_w[nw:, :n] = p.wall_normal - fric
    rows.append(a_w)
    rhs.append(np.concatenate((p.wall_gap, p.wall_gap)))
    a_x = np.zeros((2 * nc_used, nx))
    r = np.arange(nc_used)
    a_x[:nc_used, :n] = jac[:, 0, :]
    a_x[nc_used:, :n] = -back[:, None] * jac[:, 0, :]
    a_x[r, o_w + r] = -1.0
    a_x[nc_used + r, o_w + r] = -1.0
    rows.append(a_x)
    rhs.append(np.zeros(2 * nc_used))
    # second-order cones: (t_c, w_c, Jy_c dz)
    a_c = np.zeros((3 * nc_used, nx))
    a_c[3 * r, o_c + r] = -1.0
    a_c[3 * r + 1, o_w + r] = -1.0
    a_c[3 * r + 2, :n] = -jac[:, 1, :]
    rows.append(a_c)
    rhs.append(np.zeros(3 * nc_used))
    a = sparse.csc_matrix(np.vstack(rows))
    b = np.concatenate(rhs)
    cones = []
    if nf:
        cones.append(clarabel.ZeroConeT(nf))
    n_nonneg = 2 * ns + 2 * nd + 2 * nw + 2 * nc_used
    if n_nonneg:
        cones.append(clarabel.NonnegativeConeT(n_nonneg))
    cones += [clarabel.SecondOrderConeT(3)] * nc_used
    solver = clarabel.DefaultSolver(sparse.csc_matrix(np.triu(big_p)), q, a, b, cones, _SETTINGS)
    sol = solver.solve()
    x = np.asarray(sol.x)
    z = np.asarray(sol.z)
    status = str(sol.status)
    k = 0
    z_fix = z[k : k + nf]
    k += nf
    z_s = z[k : k + 2 * ns]
    k += 2 * ns
    z_d = z[k : k + 2 * nd]
    k += 2 * nd
    z_w = z[k : k + 2 * nw]
    k += 2 * nw
    z_x = z[k : k + 2 * nc_used]
    k += 2 * nc_used
    z_c = z[k:].reshape(nc_used, 3)
    floor = np.zeros((nc, 2))
    floor[use_floor, 0] = back * z_x[nc_used:] - z_x[:nc_used]
    floor[use_floor, 1] = z_c[:, 2]
    plus, minus = z_w[:nw], z_w[nw:]
    return StepSolution(
        dz=x[:n],
        floor_force=floor,
        wall_force=plus + minus,
        wall_friction=p.wall_mu * (minus - plus),
        spring_force=z_s[ns:] - z_s[:ns],
        dead_force=z_d[nd:] - z_d[:nd],
        fixed_force=-z_fix,
        status=status,
    )
