"""The coupled step's solver backends (snake_sim.step_solvers) against the reference:
a new Clarabel solver per program (quasistatic.solve).

What must agree, and to what tolerance:
- the potential F (evaluated here from its definition in quasistatic's
  docstring, not from the conic form) to 1e-6 of its size. Clarabel at the
  reference's 1e-12 gap tolerance ends most steps "AlmostSolved" (its reduced
  tolerances, 5e-5 relative), and then either backend may be the closer one;
  the differences seen are 1e-9..1e-7 of F;
- the increment dz to what F's agreement implies: F is lambda_min(H)-strongly
  convex (H the inertia, positive definite), so F(x) - F(x*) >= mu/2 |x - x*|^2
  and two increments whose F differ by dF lie within sqrt(2 (dF + eps) / mu)
  of each other (eps = 1e-12, the solver's gap tolerance), plus both
  increments feasible (walls, equalities) to 1e-9;
- the servo torques and linear joint forces, functions of dz, on the gait: the
  reused solver's are its dz's to Clarabel's reduced feasibility tolerance (1e-4
  of the largest; a wrong unpacking is off by the force itself); the
  reference's differ from them by their stiffness times the difference in dz
  plus each one's own error. Measured on this gait: an "AlmostSolved"
  reference's torques miss its own dz's by up to 2e-4 of the stall torque, the
  reused solver's by up to 2e-5, and even a "Solved" one's by 1.2e-6 where a
  servo sits exactly at its stall torque (the Huber's kink, a degenerate
  multiplier for an interior point).
The wall forces are not unique where contacts stick (static indeterminacy:
floor and wall friction, or two ends on one wall, share a load any way), so
each backend's need only be admissible: >= 0, and complementary to its gap.
A wrong matrix entry changes F by the size of its term, far beyond these.
"""

import copy
import itertools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from keyposes import KeyposeDrive, concertina_keyposes
from snake_sim.active_set import ActiveSet, Dense, mode_of
from snake_sim.model import SimConfig, SnakeSim
from snake_sim.quasistatic import StepProblem
from snake_sim.step_solvers import Backend, CscPattern, ReusingClarabel

from snake_sim import active_set, quasistatic, step_solvers

POTENTIAL_REL = 1e-6
GAP = 1e-12  # quasistatic.TOL
FEASIBLE = 1e-9
FORCE_REL = 1e-6  # of the largest torque or force
# Clarabel's own names: AlmostSolved is a solve that met its reduced tolerances
CONVERGED = {"Solved", "AlmostSolved"}


# the shapes of random programs: variables, floor contacts, walls, springs, dead zones,
# equalities, line terms
PROGRAMS = dict(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 7),
    nc=st.integers(0, 4),
    nw=st.integers(0, 4),
    ns=st.integers(0, 3),
    nd=st.integers(0, 2),
    ne=st.integers(0, 1),
    nl=st.integers(0, 2),
)


def random_program(rng, n, nc, nw, ns, nd, ne, nl=0) -> StepProblem:
    """A well-posed step program: positive definite H, dz = 0 strictly inside the
    walls (positive gaps), equalities E dz = 0 (so dz = 0 is feasible)."""
    m = rng.normal(size=(n, n))
    return StepProblem(
        hessian=m @ m.T + n * np.eye(n),
        gradient=rng.normal(size=n) * 3.0,
        floor_jx=rng.normal(size=(nc, n)),
        floor_jy=rng.normal(size=(nc, n)),
        floor_cap=rng.uniform(0.1, 2.0, nc),
        floor_back=rng.uniform(0.5, 2.0, nc),
        wall_normal=rng.normal(size=(nw, n)),
        wall_tangent=rng.normal(size=(nw, n)),
        wall_gap=rng.uniform(0.05, 1.0, nw),
        wall_mu=rng.uniform(0.0, 0.8, nw),
        line_rows=rng.normal(size=(nl, n)),
        line_cap=rng.uniform(0.1, 2.0, nl),
        line_back=rng.uniform(0.5, 2.0, nl),
        spring_rows=rng.normal(size=(ns, n)),
        spring_offset=rng.normal(size=ns),
        spring_stiffness=rng.uniform(0.5, 5.0, ns),
        spring_limit=rng.uniform(0.2, 3.0, ns),
        dead_rows=rng.normal(size=(nd, n)),
        dead_offset=rng.normal(size=nd) * 0.3,
        dead_stiffness=rng.uniform(0.5, 5.0, nd),
        dead_play=rng.uniform(0.0, 0.5, nd),
        eq_rows=rng.normal(size=(ne, n)),
        eq_value=np.zeros(ne),
    )


def perturbed(rng, p: StepProblem, spread: float) -> StepProblem:
    """The next step's program: the same pattern, every value changed by a factor
    exp(spread N(0, 1)) (signs kept, so caps, gaps and stiffnesses stay positive);
    H as D H D with D such a diagonal, so it stays positive definite."""

    def vary(a):
        return np.asarray(a) * np.exp(spread * rng.normal(size=np.shape(a)))

    d = np.diag(vary(np.ones(p.gradient.size)))
    fields = {k: vary(v) for k, v in vars(p).items()
              if k not in ("hessian", "eq_value") and v is not None}  # fmt: skip
    return StepProblem(hessian=d @ p.hessian @ d, eq_value=p.eq_value, **fields)


def potential(p: StepProblem, dz) -> float:
    """The step's potential at dz, from its definition (quasistatic's docstring)."""
    value = 0.5 * dz @ p.hessian @ dz + p.gradient @ dz
    e = p.spring_rows @ dz - p.spring_offset
    k, limit = p.spring_stiffness, p.spring_limit
    yielded = np.abs(e) > limit / k
    value += np.where(yielded, limit * np.abs(e) - limit**2 / (2 * k), k * e**2 / 2).sum()
    e = p.dead_rows @ dz - p.dead_offset
    value += (p.dead_stiffness * np.maximum(np.abs(e) - p.dead_play / 2, 0.0) ** 2 / 2).sum()
    jx, jy = p.floor_jx @ dz, p.floor_jy @ dz
    w = np.where(jx >= 0, jx, p.floor_back * jx)
    value += (p.floor_cap * np.hypot(w, jy)).sum()
    if p.line_rows is not None:
        d = p.line_rows @ dz
        value += (p.line_cap * np.abs(np.where(d >= 0, d, p.line_back * d))).sum()
    return float(value)


def dense(p: StepProblem) -> StepProblem:
    """The program with every matrix as a dense array (coupled.step hands Rows)."""
    n = p.gradient.size
    q = copy.copy(p)
    for name in ("hessian", "floor_jx", "floor_jy", "wall_normal", "wall_tangent",
                 "line_rows", "spring_rows", "dead_rows", "eq_rows"):  # fmt: skip
        m = quasistatic.Rows.of(getattr(p, name), n)
        a = np.zeros((m.count, n))
        np.add.at(a, (m.row, m.col), m.val)
        setattr(q, name, a)
    return q


def reference(p: StepProblem):
    """The reference's solution of a random program, which it must have solved: a
    program it cannot solve to its tolerance (InsufficientProgress at a vertex of two
    walls in a plane, seen once) says nothing of whether the others agree with it."""
    ref = quasistatic.solve(p)
    assume(ref.status in CONVERGED)
    return ref


def assert_agree(p, ref, got):
    """got and ref both solve the program p (dense) within the tolerances above."""
    assert {got.status, ref.status} <= CONVERGED
    f_ref, f_got = potential(p, ref.dz), potential(p, got.dz)
    assert abs(f_got - f_ref) <= POTENTIAL_REL * max(abs(f_ref), 1e-3)
    mu = np.linalg.eigvalsh(p.hessian)[0]
    assert np.linalg.norm(got.dz - ref.dz) <= np.sqrt(2 * (abs(f_got - f_ref) + GAP) / mu)
    for sol in (ref, got):
        wall = p.wall_normal @ sol.dz + p.wall_mu * np.abs(p.wall_tangent @ sol.dz)
        assert (wall <= p.wall_gap + FEASIBLE).all()
        np.testing.assert_allclose(p.eq_rows @ sol.dz, p.eq_value, atol=FEASIBLE)


@settings(max_examples=25, deadline=None)
@given(**PROGRAMS)
def test_the_reused_solver_agrees_with_a_new_one_on_random_programs(
    seed, n, nc, nw, ns, nd, ne, nl
):
    """A run of programs of one pattern, each a 20 % variation of the one before
    (as consecutive steps are): one solver build, then data updates, each solution
    the reference's."""
    rng = np.random.default_rng(seed)
    solver = ReusingClarabel()
    p = random_program(rng, n, nc, nw, ns, nd, ne, nl)
    for _ in range(4):
        ref = reference(p)
        assert_agree(p, ref, solver(p))
        p = perturbed(rng, p, 0.2)
    assert solver.setups == 1


@settings(max_examples=25, deadline=None)
@given(**PROGRAMS, spread=st.sampled_from([0.01, 0.2]))
def test_the_active_set_agrees_with_a_new_solver_on_random_programs(
    seed, n, nc, nw, ns, nd, ne, nl, spread
):
    """The same runs of programs through the active-set backend: whether a program
    takes the verified fast path (its mode predicted from the last solution, 1 %
    or 20 % variation per step) or falls back to Clarabel, the solution is the
    reference's; every program is counted once, as a hit or a fallback."""
    rng = np.random.default_rng(seed)
    solver = ActiveSet(ReusingClarabel())
    p = random_program(rng, n, nc, nw, ns, nd, ne, nl)
    fast = 0
    for _ in range(4):
        ref = reference(p)
        got = solver(p)
        assert_agree(p, ref, got)
        fast += got.fast_path
        p = perturbed(rng, p, spread)
    assert solver.hits == fast and solver.hits + solver.fallbacks == 4
    assert solver.fallbacks >= 1  # the first program has no prediction


def test_the_fast_path_counts_its_hits_on_programs_that_keep_their_mode():
    """Programs 1 % apart with sliding and sticking contacts, an active wall and a
    yielding spring keep their modes: after the first (fallback, no prediction)
    every one is a verified hit, reports Solved with its Newton iterations, and
    agrees with the reference."""
    rng = np.random.default_rng(11)
    solver = ActiveSet(ReusingClarabel())
    p = random_program(rng, 6, 4, 3, 2, 1, 1)
    p.wall_gap[0] = 0.01  # pressed against the first wall
    modes = []
    for i in range(6):
        got = solver(p)
        assert_agree(p, quasistatic.solve(p), got)
        assert got.fast_path == (i > 0)
        if i:
            assert got.status == "Solved" and got.iterations >= 1
        modes.append(mode_of(Dense.of(p), got.dz))
        p = perturbed(rng, p, 0.01)
    assert (solver.hits, solver.fallbacks) == (5, 1)
    m = modes[-1]  # the modes the hits were verified in: not all of one kind
    assert m.plus.any() or m.minus.any()
    assert (m.floor == active_set.STUCK).any() or (m.floor != active_set.STUCK).any()


def test_a_wrongly_predicted_mode_falls_back_and_still_agrees(monkeypatch):
    """The load reversed between two programs: every contact's predicted mode (the
    first program's) is wrong for the second. Without corrections the candidate
    fails verification and Clarabel solves it; with them the corrected mode may
    hit; either way the answer is the reference's."""
    rng = np.random.default_rng(5)
    p = random_program(rng, 6, 4, 3, 2, 1, 1)
    q = copy.copy(p)
    q.gradient = -3.0 * p.gradient
    before = mode_of(Dense.of(p), quasistatic.solve(p).dz)
    after = mode_of(Dense.of(q), quasistatic.solve(q).dz)
    assert not np.array_equal(before.floor, after.floor)  # the prediction is wrong
    monkeypatch.setattr(active_set, "CORRECTIONS", 0)
    solver = ActiveSet(ReusingClarabel())
    assert_agree(p, quasistatic.solve(p), solver(p))
    got = solver(q)
    assert not got.fast_path and (solver.hits, solver.fallbacks) == (0, 2)
    assert_agree(q, quasistatic.solve(q), got)
    monkeypatch.setattr(active_set, "CORRECTIONS", 3)
    solver = ActiveSet(ReusingClarabel())
    solver(p)
    got = solver(q)
    assert solver.corrections >= 1 and solver.hits + solver.fallbacks == 2
    assert_agree(q, quasistatic.solve(q), got)


def test_a_changed_pattern_builds_a_new_solver_and_still_agrees():
    """A program with one more contact (as a new term in the assembly would add)
    is not forced into the old solver's pattern."""
    rng = np.random.default_rng(7)
    solver = ReusingClarabel()
    for shape in ((4, 2, 2, 1, 0, 1), (4, 3, 2, 1, 0, 1), (4, 3, 2, 1, 0, 1)):
        p = random_program(rng, *shape)
        assert_agree(p, quasistatic.solve(p), solver(p))
    assert solver.setups == 2


@settings(max_examples=40, deadline=None)
@given(
    m=st.integers(1, 6),
    ncol=st.integers(1, 6),
    entries=st.lists(
        st.tuples(st.integers(0, 5), st.integers(0, 5), st.floats(-9, 9)), max_size=30
    ),
)
def test_a_csc_pattern_builds_the_matrix_the_triplets_sum_to(m, ncol, entries):
    """Duplicates summed, explicit zeros kept in the pattern: the dense matrix equals
    the hand sum of the triplets."""
    entries = [(r % m, c % ncol, v) for r, c, v in entries]
    rows = np.array([e[0] for e in entries], int)
    cols = np.array([e[1] for e in entries], int)
    vals = np.array([e[2] for e in entries], float)
    dense = np.zeros((m, ncol))
    for r, c, v in entries:
        dense[r, c] += v
    pattern = CscPattern.of(rows, cols, (m, ncol))
    got = pattern.matrix(vals)
    assert got.nnz == len({(r, c) for r, c, _ in entries})
    np.testing.assert_array_equal(got.toarray(), dense)
    assert pattern.matches(rows, cols, (m, ncol))


def servo(p, dz, lipschitz=False):
    """Huber slope: the restoring torque of each servo spring at dz (or, with
    lipschitz, k |row . dz|, the most a change dz can change it by)."""
    if p.spring_rows is None:
        return np.zeros(0)
    if lipschitz:
        return p.spring_stiffness * np.abs(p.spring_rows.dot(dz))
    e = p.spring_rows.dot(dz) - p.spring_offset
    return -np.clip(p.spring_stiffness * e, -p.spring_limit, p.spring_limit)


def dead_zone(p, dz, lipschitz=False):
    """Dead-zone slope of each compliant joint (as servo)."""
    if p.dead_rows is None:
        return np.zeros(0)
    if lipschitz:
        return p.dead_stiffness * np.abs(p.dead_rows.dot(dz))
    e = p.dead_rows.dot(dz) - p.dead_offset
    return -p.dead_stiffness * np.sign(e) * np.maximum(np.abs(e) - p.dead_play / 2, 0.0)


def _gait_run(n, steps, overrides=None, backend=ReusingClarabel):
    """Drive the concertina key poses through the coupled step, every program solved
    by the reference and the backend (the reference's answer carries the run on)."""
    cfg = SimConfig.from_params({"robot.module_count": n, **(overrides or {})})
    sim = SnakeSim(cfg)
    keys = concertina_keyposes(n, 3, cfg.pipe.clearance, cfg.module_length, 0.05)
    drive = KeyposeDrive(keys, cfg.limits.omega_max, cfg.limits.speed_max)
    reused = backend()
    seen = []

    def both(p):
        ref = quasistatic.solve(p)
        seen.append((copy.copy(p), ref, reused(p)))
        return ref

    sim._solve = both
    for i in range(steps):
        sim.set_command(cfg.joint_names, drive.command(i * 0.01))
        sim.step(0.01)
    return seen, reused


def pattern(p: StepProblem) -> tuple:
    """What ReusingClarabel's solver depends on: the cones and every (row, col) entry."""
    c = quasistatic.conic(p)
    return (c.zero, c.nonneg, c.soc, c.q.size, c.b.size, c.a_rows.tobytes(),
            c.a_cols.tobytes(), c.p_rows.tobytes(), c.p_cols.tobytes())  # fmt: skip


def _active_set():
    return ActiveSet(ReusingClarabel())


@pytest.mark.parametrize("backend", [ReusingClarabel, _active_set])
@pytest.mark.parametrize(
    "n, overrides",
    [(8, None), (7, {"sim.linear_stiffness": 2e4, "sim.linear_backlash": 2.5e-4})],
)
def test_the_reused_solver_agrees_with_a_new_one_on_gait_steps(n, overrides, backend):
    """Every program of a concertina run (rigid and compliant linear joints): the
    reused solver's (and the active set's, fast path or fallback) increment,
    torques and forces are the reference's, with one solver build for the run."""
    seen, reused = _gait_run(n, 150, overrides, backend)
    assert max(np.abs(ref.dz).max() for _, ref, _ in seen) > 1e-4  # the drive did move it
    for p, ref, got in seen:
        assert_agree(dense(p), ref, got)
        # a torque is its spring's slope at e = row . dz - offset (Lipschitz in e,
        # constant k): the reused solver's must be that, to Clarabel's reduced
        # feasibility tolerance (an unpacking error is of the force's size), and
        # differ from the reference's by k times the difference in e plus each one's
        # own error
        own_tol = quasistatic.SETTINGS.reduced_tol_feas
        for law, r, g in ((servo, ref.spring_force, got.spring_force),
                          (dead_zone, ref.dead_force, got.dead_force)):  # fmt: skip
            own_r, own_g, k_de = law(p, ref.dz), law(p, got.dz), law(p, got.dz - ref.dz, True)
            size = max(np.abs(r).max(initial=0), 1)
            assert (np.abs(g - own_g) <= own_tol * size).all()
            bound = k_de + np.abs(r - own_r) + np.abs(g - own_g) + FORCE_REL * size
            assert (np.abs(g - r) <= bound).all()
        for sol in (ref, got):
            lam = sol.wall_force
            slack = p.wall_gap - p.wall_normal.dot(sol.dz)
            slack -= p.wall_mu * np.abs(p.wall_tangent.dot(sol.dz))
            assert (lam >= -FEASIBLE).all()
            # complementarity: the work lambda * gap of each contact, within the
            # reduced tolerance a converged step meets (the step's costs ~1e-4 J)
            assert (lam * np.maximum(slack, 0.0) <= 1e-9).all()
    if isinstance(reused, ActiveSet):
        assert reused.hits > 0 and reused.hits + reused.fallbacks == len(seen)
        reused = reused.fallback
        seen = [s for s in seen if not s[2].fast_path]  # the programs the fallback saw
    # One build per pattern: the first, and each program whose conic form's pattern
    # differs from the one before (a body end pressed on a wall, or released, adds or
    # removes its lagged wall friction term).
    keys = [pattern(p) for p, _, _ in seen]
    assert reused.setups == 1 + sum(a != b for a, b in itertools.pairwise(keys))


def test_the_step_reports_its_solver_status_and_iterations():
    cfg = SimConfig.from_params({"robot.module_count": 4})
    sim = SnakeSim(cfg)
    assert sim.snapshot.solver.solves == 0
    assert sim.snapshot.solver.status is None  # no step yet: no solver status, not ""
    sim.set_command(cfg.joint_names, np.concatenate((np.full(3, 0.2), np.zeros(3))))
    report = sim.step(0.01).solver
    assert report.backend == Backend.CLARABEL_REUSE.value == cfg.solver
    assert report.status in CONVERGED
    assert report.solves >= 1
    assert report.iterations >= report.solves  # an interior point needs >= 1 per solve


def test_each_backend_runs_the_same_step():
    """sim.solver picks the backend; both give the same state after a few steps."""
    out = {}
    for backend in Backend:
        cfg = SimConfig.from_params({"robot.module_count": 4, "sim.solver": backend.value})
        sim = SnakeSim(cfg)
        sim.set_command(cfg.joint_names, np.concatenate((np.full(3, 0.2), np.full(3, 0.01))))
        for _ in range(20):
            snap = sim.step(0.01)
        out[backend] = snap.joint_position
        assert snap.solver.backend == backend.value
    np.testing.assert_allclose(out[Backend.CLARABEL], out[Backend.CLARABEL_REUSE], atol=1e-9)
    np.testing.assert_allclose(out[Backend.CLARABEL], out[Backend.ACTIVE_SET], atol=1e-9)


def test_the_active_set_backend_reports_its_fast_path_solves():
    """sim.solver = active_set: the step's SolverReport counts the solves the fast
    path verified (none in the first step: no prediction yet), Solved then."""
    cfg = SimConfig.from_params({"robot.module_count": 4, "sim.solver": "active_set"})
    sim = SnakeSim(cfg)
    sim.set_command(cfg.joint_names, np.concatenate((np.full(3, 0.2), np.full(3, 0.01))))
    reports = [sim.step(0.01).solver for _ in range(20)]
    assert reports[0].fast_solves == 0
    assert all(0 <= r.fast_solves <= r.solves for r in reports)
    hits = [r for r in reports if r.fast_solves == r.solves]
    assert hits and all(r.status == "Solved" for r in hits)
    assert sum(r.fast_solves for r in reports) == sim._solve.hits


def test_an_unknown_backend_is_refused():
    from snake_sim.errors import ConfigError

    with pytest.raises(ConfigError, match=r"sim\.solver"):
        SimConfig.from_params({"sim.solver": "ipopt"})
    with pytest.raises(ValueError):
        step_solvers.make("ipopt")
