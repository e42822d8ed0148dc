"""One convex program per step: joints, contacts and friction solved together.

The step's unknowns are the increments dz of the generalised coordinates. The
program is an incremental potential in the spirit of Pang and Tedrake's convex
quasi-static time-stepping (ICRA 2021; docs/sim.md, "The coupled step"):

    minimise  1/2 dz' H dz + g' dz                   inertia, viscous friction, weight
            + sum_s  huber_s(a_s' dz - o_s)           torque-limited servo springs
            + sum_d  deadzone_d(b_d' dz - o_d)        compliant joints with play
            + sum_c  cap_c |(w_c(Jx_c dz), Jy_c dz)|  floor contacts (isotropic Coulomb disc;
                                                      w_c(d) = d, or back_c d for d < 0 on
                                                      an asymmetric surface)
            + sum_l  cap_l |w_l(L_l dz)|              known-normal friction along one line
                                                      (lagged wall friction; w_l as w_c)
    subject to  n_w' dz + mu_w |t_w' dz| <= gap_w     walls (Anitescu's relaxed cone)
                E dz = e                              joints between bodies, rigid joints

huber(e) = k e^2 / 2 up to |e| = limit / k, then limit |e| (a spring that yields
at its stall torque); deadzone(e) = k (|e| - play/2)_+^2 / 2. Every term is
convex, so the minimiser is unique and its optimality conditions are the force
balance: the multipliers are the contact forces and every generalised force
(joint torques included) is J' of them. The floor term is exact Coulomb for a
known normal (maximum dissipation: cap times the unit vector opposite the
displacement, or anything in the disc while the contact sticks). At the walls,
where the normal force is unknown, the relaxed cone lets a sliding contact
separate by mu |t' dz| per step; a sticking one (t' dz = 0) obeys Coulomb
exactly. Walls whose mu are all 0 have one row each, n_w' dz <= gap_w (the cone's
two rows would coincide).

Matrices are dense arrays or Rows (sparse triplets); conic() poses the program in
Clarabel's standard form (interior point, second-order cones, chosen by
benchmark: docs/sim.md, "Numerics"), solve() solves it with a new solver (the
reference), step_solvers holds the backends a simulation runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import clarabel
import numpy as np
from scipy import sparse

TOL = 1e-12  # the step's costs are ~1e-4 J: an absolute gap of 1e-12 is 1e-8 of them
REFINE_TOL = 1e-11  # KKT residual at which a linear solve's refinement stops (see _settings)
MIN_WEIGHT = 1e-12  # floor for cost coefficients (a zero one would leave a variable free)


@dataclass(frozen=True)
class Rows:
    """A sparse matrix as (row, col, value) triplets: cheap to build and stack per
    step (scipy.sparse's constructors cost more than the solve at these sizes)."""

    row: np.ndarray
    col: np.ndarray
    val: np.ndarray
    count: int  # number of rows

    @classmethod
    def of(cls, m, n: int) -> Rows:
        """Sparse rows of a dense matrix (or None: no rows; Rows: itself)."""
        if m is None:
            return cls(np.zeros(0, int), np.zeros(0, int), np.zeros(0), 0)
        if isinstance(m, Rows):
            return m
        m = np.atleast_2d(np.asarray(m, dtype=float))
        r, c = np.nonzero(m)
        return cls(r, c, m[r, c], m.shape[0])

    def scaled(self, factor) -> Rows:
        """Each row times factor[row] (a scalar for all)."""
        f = np.asarray(factor, dtype=float)
        return Rows(self.row, self.col, self.val * (f[self.row] if f.ndim else f), self.count)

    def stacked(self, *others: Rows) -> Rows:
        """These rows with others below them."""
        rows, cols, vals, count = [self.row], [self.col], [self.val], self.count
        for o in others:
            rows.append(o.row + count)
            cols.append(o.col)
            vals.append(o.val)
            count += o.count
        return Rows(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), count)

    def take(self, keep: np.ndarray) -> Rows:
        """The rows numbered in keep (increasing), renumbered from 0."""
        index = np.full(self.count, -1)
        index[keep] = np.arange(np.size(keep))
        mine = index[self.row] >= 0
        return Rows(index[self.row[mine]], self.col[mine], self.val[mine], np.size(keep))

    def dot(self, x: np.ndarray) -> np.ndarray:
        """Each row's product with x."""
        return np.bincount(self.row, weights=self.val * x[self.col], minlength=self.count)


def backward_scales(values: np.ndarray, count: int) -> np.ndarray:
    """The -x scale of each of count terms (floor_back, line_back): 1 where none is given."""
    return np.asarray(values, dtype=float) if np.size(values) else np.ones(count)


@dataclass
class StepProblem:
    """The step's convex program: a quadratic in dz with contact, spring and equality terms."""

    hessian: object  # (n, n), symmetric (both triangles) positive definite
    gradient: np.ndarray  # (n,)
    floor_jx: object = None  # (C, n) x displacement of each floor contact
    floor_jy: object = None  # (C, n)
    floor_cap: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (C,) mu N
    floor_back: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (C,) -x scale
    wall_normal: object = None  # (W, n) gap decrease per dz
    wall_tangent: object = None  # (W, n)
    wall_gap: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wall_mu: np.ndarray = field(default_factory=lambda: np.zeros(0))
    line_rows: object = None  # (L, n) displacement along each friction line
    line_cap: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (L,) mu N
    line_back: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (L,) -row scale
    spring_rows: object = None  # (S, n): e_s = row . dz - offset
    spring_offset: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spring_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spring_limit: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dead_rows: object = None  # (D, n)
    dead_offset: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dead_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dead_play: np.ndarray = field(default_factory=lambda: np.zeros(0))  # total play
    eq_rows: object = None  # (E, n)
    eq_value: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class StepSolution:
    """The program's solution: dz, every force, and the solver's status and iterations."""

    dz: np.ndarray
    floor_force: np.ndarray  # (C, 2) friction force on each floor contact
    wall_force: np.ndarray  # (W,) normal force, >= 0, along -normal
    wall_friction: np.ndarray  # (W,) friction force along +tangent
    line_force: np.ndarray  # (L,) friction force along +row of each line term
    spring_force: np.ndarray  # (S,) force of each spring along its row (restoring)
    dead_force: np.ndarray  # (D,)
    eq_force: np.ndarray  # (E,) force holding each equality along its row
    status: str
    iterations: int
    fast_path: bool = False  # solved by step_solvers' verified active-set fast path


def _settings() -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False
    s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = TOL
    s.tol_ktratio = 1e-8
    s.max_iter = 80
    # Each interior-point iteration refines its KKT solve until the residual is below
    # this (absolute and relative to the right-hand side). Clarabel's defaults (1e-12,
    # 1e-13) cost 4-8 % more of the step; at 1e-10, or with refinement off, a contact
    # held at its friction limit creeps past the hand solution (docs/sim.md, "Numerics").
    s.iterative_refinement_abstol = s.iterative_refinement_reltol = REFINE_TOL
    return s


SETTINGS = _settings()


class _Blocks:
    """Rows of the constraint matrix as COO triplets, stacked in order."""

    def __init__(self, nx: int):
        self.nx = nx
        self.rows, self.cols, self.vals, self.rhs = [], [], [], []
        self.count = 0

    def add(self, m: Rows, rhs) -> None:
        """Rows m (on the dz columns), starting a new row block."""
        self.rows.append(m.row + self.count)
        self.cols.append(m.col)
        self.vals.append(m.val)
        self.rhs.append(np.asarray(rhs, dtype=float))
        self.count += m.count

    def entries(self, rows, cols, vals) -> None:
        """Extra entries in rows of the block just added (relative row numbers)."""
        start = self.count - self.rhs[-1].size
        self.rows.append(np.asarray(rows) + start)
        self.cols.append(np.asarray(cols))
        self.vals.append(np.broadcast_to(np.asarray(vals, dtype=float), np.shape(rows)))


@dataclass
class Conic:
    """The step's program in Clarabel's standard form: minimise x'Px/2 + q'x subject
    to Ax + s = b, s in (zero cone, nonnegative cone, nc three-dimensional
    second-order cones); P (upper triangle) and A as triplets, duplicates summed."""

    p_rows: np.ndarray
    p_cols: np.ndarray
    p_vals: np.ndarray
    q: np.ndarray
    a_rows: np.ndarray
    a_cols: np.ndarray
    a_vals: np.ndarray
    b: np.ndarray
    zero: int  # equality rows
    nonneg: int  # nonnegative rows
    soc: int  # three-dimensional second-order cones
    wall_rows: int = 2  # rows per wall: n + mu t and n - mu t, or n alone (every mu 0)

    @property
    def shape(self) -> tuple[int, int]:
        """(constraint rows, variables) of the program."""
        return self.b.size, self.q.size

    def cones(self) -> list:
        """Clarabel's cones of the constraint rows, in order."""
        cones = []
        if self.zero:
            cones.append(clarabel.ZeroConeT(self.zero))
        if self.nonneg:
            cones.append(clarabel.NonnegativeConeT(self.nonneg))
        return cones + [clarabel.SecondOrderConeT(3)] * self.soc


def conic(p: StepProblem) -> Conic:
    """Pose the step's potential as a conic program (the epigraph variables below)."""
    n = p.gradient.size
    springs, dead, eq = (Rows.of(m, n) for m in (p.spring_rows, p.dead_rows, p.eq_rows))
    fjx, fjy = Rows.of(p.floor_jx, n), Rows.of(p.floor_jy, n)
    wn, wt = Rows.of(p.wall_normal, n), Rows.of(p.wall_tangent, n)
    lines = Rows.of(p.line_rows, n)
    ns, nd, ne, nc, nw, nl = springs.count, dead.count, eq.count, fjx.count, wn.count, lines.count
    cap = np.maximum(p.floor_cap, MIN_WEIGHT)
    back = backward_scales(p.floor_back, nc)
    # variables: dz | p_s (spring part) | t_s (yield part) | u_d (beyond the play)
    #            | t_c (friction epigraph) | w_c (|x displacement|, scaled for -x)
    #            | v_l (|line displacement|, scaled for -row)
    o_p, o_t, o_u, o_c = n, n + ns, n + 2 * ns, n + 2 * ns + nd
    o_w = o_c + nc
    o_v = o_w + nc
    nx = o_v + nl
    diag = np.concatenate(
        (
            np.maximum(p.spring_stiffness, MIN_WEIGHT),
            np.zeros(ns),
            np.maximum(p.dead_stiffness, MIN_WEIGHT),
        )
    )
    h = Rows.of(p.hessian, n)
    keep = h.row <= h.col
    aux = np.arange(n, n + diag.size)
    q = np.concatenate(
        (
            p.gradient,
            np.zeros(ns),
            np.maximum(p.spring_limit, MIN_WEIGHT),
            np.zeros(nd),
            cap,
            np.zeros(nc),
            np.maximum(p.line_cap, MIN_WEIGHT),
        )
    )
    blocks = _Blocks(nx)
    blocks.add(eq, p.eq_value)  # zero cone
    # nonnegative cone: springs |e - p| <= t, dead zones |e - u| <= play/2, walls,
    # floor x displacement (w >= dx, w >= -back dx)
    r = np.arange(ns)
    blocks.add(
        springs.stacked(springs.scaled(-1.0)), np.concatenate((p.spring_offset, -p.spring_offset))
    )
    blocks.entries(
        np.concatenate((r, ns + r)), np.concatenate((o_p + r, o_p + r)), np.repeat([-1.0, 1.0], ns)
    )
    blocks.entries(np.concatenate((r, ns + r)), np.concatenate((o_t + r, o_t + r)), -1.0)
    r = np.arange(nd)
    half = 0.5 * p.dead_play
    blocks.add(
        dead.stacked(dead.scaled(-1.0)),
        np.concatenate((p.dead_offset + half, half - p.dead_offset)),
    )
    blocks.entries(
        np.concatenate((r, nd + r)), np.concatenate((o_u + r, o_u + r)), np.repeat([-1.0, 1.0], nd)
    )
    wall_rows = 2 if np.any(p.wall_mu) else 1
    if wall_rows == 1:
        blocks.add(wn, p.wall_gap)
    else:
        mu_t = wt.scaled(p.wall_mu)
        plus_rows = wn.stacked(mu_t)
        plus_rows = Rows(plus_rows.row % max(nw, 1), plus_rows.col, plus_rows.val, nw)  # n + mu t
        minus_rows = wn.stacked(mu_t.scaled(-1.0))
        minus_rows = Rows(minus_rows.row % max(nw, 1), minus_rows.col, minus_rows.val, nw)
        blocks.add(plus_rows.stacked(minus_rows), np.concatenate((p.wall_gap, p.wall_gap)))
    r = np.arange(nc)
    blocks.add(fjx.stacked(fjx.scaled(-back)), np.zeros(2 * nc))
    blocks.entries(np.concatenate((r, nc + r)), np.concatenate((o_w + r, o_w + r)), -1.0)
    k = np.arange(nl)
    blocks.add(lines.stacked(lines.scaled(-backward_scales(p.line_back, nl))), np.zeros(2 * nl))
    blocks.entries(np.concatenate((k, nl + k)), np.concatenate((o_v + k, o_v + k)), -1.0)
    # second-order cones (t_c, w_c, Jy_c dz), interleaved per contact
    blocks.add(Rows(3 * fjy.row + 2, fjy.col, -fjy.val, 3 * nc), np.zeros(3 * nc))
    blocks.entries(np.concatenate((3 * r, 3 * r + 1)), np.concatenate((o_c + r, o_w + r)), -1.0)
    return Conic(
        p_rows=np.concatenate((h.row[keep], aux)),
        p_cols=np.concatenate((h.col[keep], aux)),
        p_vals=np.concatenate((h.val[keep], diag)),
        q=q,
        a_rows=np.concatenate(blocks.rows),
        a_cols=np.concatenate(blocks.cols),
        a_vals=np.concatenate(blocks.vals),
        b=np.concatenate(blocks.rhs),
        zero=ne,
        nonneg=2 * (ns + nd + nc + nl) + wall_rows * nw,
        soc=nc,
        wall_rows=wall_rows,
    )


def unpack(p: StepProblem, c: Conic, x, z, status: str, iterations: int) -> StepSolution:
    """The increment and every force (the multipliers) from the conic solution."""
    n, nw = p.gradient.size, p.wall_gap.size
    ne, nc = c.zero, c.soc
    ns = np.size(p.spring_offset)
    nd = np.size(p.dead_offset)
    nl = np.size(p.line_cap)
    back, line_back = backward_scales(p.floor_back, nc), backward_scales(p.line_back, nl)
    parts = np.cumsum([ne, 2 * ns, 2 * nd, c.wall_rows * nw, 2 * nc, 2 * nl])
    z_e, z_s, z_d, z_w, z_x, z_l, z_c = np.split(np.asarray(z), parts)
    z_c = z_c.reshape(nc, 3)
    floor = np.column_stack((back * z_x[nc:] - z_x[:nc], z_c[:, 2]))
    if c.wall_rows == 1:
        wall, friction = z_w, np.zeros(nw)
    else:
        plus, minus = z_w[:nw], z_w[nw:]
        wall, friction = plus + minus, p.wall_mu * (minus - plus)
    return StepSolution(
        dz=np.asarray(x)[:n],
        floor_force=floor,
        wall_force=wall,
        wall_friction=friction,
        line_force=line_back * z_l[nl:] - z_l[:nl],
        spring_force=z_s[ns:] - z_s[:ns],
        dead_force=z_d[nd:] - z_d[:nd],
        eq_force=-z_e,
        status=str(status),
        iterations=int(iterations),
    )


def solve(p: StepProblem) -> StepSolution:
    """Minimise the step's potential with a new Clarabel solver (the reference path);
    return the increment and every contact force."""
    c = conic(p)
    m, nx = c.shape
    big_p = sparse.csc_matrix((c.p_vals, (c.p_rows, c.p_cols)), shape=(nx, nx))
    a = sparse.csc_matrix((c.a_vals, (c.a_rows, c.a_cols)), shape=(m, nx))
    sol = clarabel.DefaultSolver(big_p, c.q, a, c.b, c.cones(), SETTINGS).solve()
    return unpack(p, c, sol.x, sol.z, sol.status, sol.iterations)
