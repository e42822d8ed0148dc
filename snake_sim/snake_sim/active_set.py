"""A verified active-set fast path for the step's program (sim.solver = active_set).

In a quasi-static gait the modes of the program's terms (quasistatic.py) change
only now and then: a floor contact sticks or slides (and to which side), a
servo spring is elastic or yields, a compliant joint is inside its play or
beyond it, a wall row is active or not. Given the modes, the program is smooth
with linear equalities: sticking contacts and active wall rows become
equalities, a yielding spring its constant force, a dead zone beyond its play a
quadratic, a sliding contact the smooth cap |(w dx, dy)| term. That restricted
program is solved by Newton's method on the null space of the active rows (one
SVD of them per program, then one small dense solve per iteration; a quadratic
program, no sliding contact: one solve). Where the active rows are dependent
(a module stuck by both floor contacts, an end stuck on a wall: static
indeterminacy) the multipliers are not unique, and the fast path looks for a
share of the load inside the cones (admissible) before it rejects one.

The candidate is then VERIFIED against the full program's optimality
conditions, evaluated from their definitions and not from the mode: every
smooth term's true gradient at the candidate, each sticking contact's force
in its friction disc, each active wall row's multiplier >= 0, every inactive
row feasible, the equalities met, the stationarity residual small. The program
is strictly convex, so a point meeting them is its minimiser (up to the
tolerances below): the fast path is exact, not an approximation. A candidate
that fails is corrected once or twice from its own multipliers and slacks (a
primal-dual active-set update); if that fails too, the step falls back to
ReusingClarabel, whose solution gives the next prediction.

Tolerances (relative, against Clarabel's quasistatic.TOL = 1e-12 and its
reduced 5e-5 at which half the gait's steps end "AlmostSolved"): stationarity
and feasibility 1e-10 of the terms' scale, a sticking force at most 1e-9
beyond its disc, a wall multiplier at least -1e-10 of the force scale. A
verified candidate is the exact minimiser of the program with its gradient
perturbed by at most the stationarity residual, a smaller force error than
Clarabel's "AlmostSolved" answers carry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from snake_sim.quasistatic import MIN_WEIGHT, Rows, StepProblem, StepSolution, backward_scales

STATIONARITY = 1e-10  # of the largest term of the force balance
FEASIBILITY = 1e-10  # of max(1, |b|, |A dz|) per row set (Clarabel's form of tol_feas)
DISC = 1e-9  # a sticking force may exceed its disc by this fraction of cap
DUAL = 1e-10  # a wall multiplier may be this much (of the force scale) below 0
NEWTON_MAX = 12
NEWTON_STEP = 1e-11  # Newton stops when a step moves dz by less than this of |dz|
PROJECTIONS = 8  # Gauss-Newton steps towards an indeterminate load's share
MARGIN = 1e-6  # how far inside the cones the projections aim (of the force, of the disc)
CORRECTIONS = 2  # mode updates tried before the fallback
RANK = 1e-10  # singular values of the active rows below this of the largest: dependent
STICK = 1e-7  # a contact moving less than this of |dz| is predicted sticking
SLIDE_FLOOR = 1e-300  # |d| floor in a sliding contact's Hessian cap / |d|

OUTSIDE_DISC, NEGATIVE_WALL = "sticking force outside its disc", "wall multiplier < 0"

# floor modes
STUCK, FORWARD, BACKWARD, FREE = 0, 1, -1, 2  # FREE: cap ~ 0, no friction at all


@dataclass
class Dense:
    """The program's matrices as dense arrays (n columns each). The line terms are
    floor contacts here, after the floor's, with no y row (nf: the floor's count)."""

    h: np.ndarray
    g: np.ndarray
    jx: np.ndarray
    jy: np.ndarray
    cap: np.ndarray
    back: np.ndarray
    wp: np.ndarray  # wall rows n + mu t
    wm: np.ndarray  # wall rows n - mu t
    gap: np.ndarray
    mu: np.ndarray
    wall: np.ndarray  # wp above wm
    gap2: np.ndarray  # gap twice
    sa: np.ndarray
    so: np.ndarray
    sk: np.ndarray
    sl: np.ndarray
    da: np.ndarray
    do: np.ndarray
    dk: np.ndarray
    dh: np.ndarray  # half play
    ea: np.ndarray
    ev: np.ndarray
    nf: int

    @classmethod
    def of(cls, p: StepProblem) -> Dense:
        """The dense form of a StepProblem (Rows or arrays)."""
        n = p.gradient.size

        def full(m):
            r = Rows.of(m, n)
            return np.bincount(r.row * n + r.col, r.val, r.count * n).reshape(r.count, n)

        floor, lines = full(p.floor_jx), full(p.line_rows)
        jx = np.vstack((floor, lines))
        jy = np.vstack((full(p.floor_jy), np.zeros_like(lines)))
        wn, wt = full(p.wall_normal), full(p.wall_tangent)
        mu_t = p.wall_mu[:, None] * wt
        nf, nl = floor.shape[0], lines.shape[0]
        return cls(
            h=full(p.hessian), g=np.asarray(p.gradient, float), jx=jx, jy=jy,
            cap=np.concatenate((np.asarray(p.floor_cap, float), np.asarray(p.line_cap, float))),
            back=np.concatenate((backward_scales(p.floor_back, nf),
                                 backward_scales(p.line_back, nl))),
            wp=wn + mu_t, wm=wn - mu_t, gap=np.asarray(p.wall_gap, float),
            mu=np.asarray(p.wall_mu, float), wall=np.vstack((wn + mu_t, wn - mu_t)),
            gap2=np.concatenate((p.wall_gap, p.wall_gap)),
            sa=full(p.spring_rows), so=np.asarray(p.spring_offset, float),
            sk=np.maximum(p.spring_stiffness, MIN_WEIGHT),
            sl=np.maximum(p.spring_limit, MIN_WEIGHT),
            da=full(p.dead_rows), do=np.asarray(p.dead_offset, float),
            dk=np.maximum(p.dead_stiffness, MIN_WEIGHT), dh=0.5 * np.asarray(p.dead_play, float),
            ea=full(p.eq_rows), ev=np.asarray(p.eq_value, float), nf=nf,
        )  # fmt: skip

    def sizes(self) -> tuple:
        """The numbers of terms of each kind (a mode fits a program of these)."""
        return (self.g.size, self.nf, self.jx.shape[0], self.gap.size, self.so.size,
                self.do.size, self.ev.size)  # fmt: skip


@dataclass
class Mode:
    """Each term's mode: spring 0 elastic / +-1 yielding to that side; dead zone 0
    inside the play / +-1 beyond it; floor STUCK, FORWARD, BACKWARD (sliding with
    w = dx or back dx) or FREE, with the sliding direction u in (w, dy); wall
    rows n + mu t and n - mu t active or not."""

    spring: np.ndarray
    dead: np.ndarray
    floor: np.ndarray
    u: np.ndarray  # (C, 2)
    plus: np.ndarray
    minus: np.ndarray


def mode_of(d: Dense, dz: np.ndarray, wall_z: tuple | None = None) -> Mode:
    """The modes of a solution dz of the program d (the prediction for the next);
    with the wall rows' multipliers wall_z (plus, minus), a row touching with no
    force (grazing) is predicted free: taking it in would tie a body that may
    leave the wall next step."""
    scale = max(np.abs(dz).max(initial=0.0), 1e-300)
    e = d.sa @ dz - d.so
    spring = np.where(np.abs(e) * d.sk > d.sl, np.sign(e), 0).astype(int)
    e = d.da @ dz - d.do
    dead = np.where(np.abs(e) > d.dh, np.sign(e), 0).astype(int)
    dx, dy = d.jx @ dz, d.jy @ dz
    w = np.where(dx >= 0, dx, d.back * dx)
    r = np.hypot(w, dy)
    floor = np.where(r > STICK * scale, np.where(dx >= 0, FORWARD, BACKWARD), STUCK)
    floor = np.where(d.cap <= MIN_WEIGHT, FREE, floor)
    sliding = (floor == FORWARD) | (floor == BACKWARD)
    u = np.where(sliding[:, None], np.column_stack((w, dy)) / np.maximum(r, 1e-300)[:, None], 0.0)
    tol = FEASIBILITY * np.maximum(1.0, np.abs(d.gap))
    plus = d.gap - d.wp @ dz <= tol
    minus = d.gap - d.wm @ dz <= tol
    if wall_z is not None:
        zp, zm = wall_z
        force = DUAL * max(np.abs(zp).max(initial=0.0), np.abs(zm).max(initial=0.0), 1e-300)
        plus, minus = plus & (zp > force), minus & (zm > force)
    return Mode(spring, dead, floor.astype(int), u, plus, minus)


@dataclass
class _Affine:
    """The active rows A x = b by one SVD: a particular solution, a basis of the
    directions that keep them (null(A)), the rows' range and the multipliers'
    free directions (null(A'), where dependent rows share a load any way)."""

    xp: np.ndarray
    z: np.ndarray  # (n, n - rank)
    u: np.ndarray  # (m, rank)
    sv: np.ndarray
    vt: np.ndarray  # (rank, n)
    free: np.ndarray  # (m, m - rank)

    @classmethod
    def of(cls, a: np.ndarray, b: np.ndarray) -> _Affine:
        n = a.shape[1]
        if not a.shape[0]:
            return cls(np.zeros(n), np.eye(n), a.T[:0].T, np.zeros(0), np.zeros((0, n)), a.T[:0].T)
        u, sv, vt = np.linalg.svd(a, full_matrices=True)
        rank = int((sv > RANK * sv[0]).sum())
        ur, sr, vr = u[:, :rank], sv[:rank], vt[:rank]
        return cls(vr.T @ ((ur.T @ b) / sr), vt[rank:].T, ur, sr, vr, u[:, rank:])

    def multipliers(self, grad: np.ndarray) -> np.ndarray:
        """The minimum-norm nu with A' nu = -grad (least squares: what is left of
        grad is the stationarity residual the verification measures)."""
        return self.u @ ((self.vt @ -grad) / self.sv)


@dataclass
class _Restricted:
    """The program restricted to a mode: 1/2 x'Qx + c'x + sum cap |J_c x| subject
    to A x = b (rows: equalities, sticking contacts' x then y, active wall rows)."""

    q: np.ndarray
    c: np.ndarray
    a: np.ndarray
    b: np.ndarray
    rows: _Affine
    slide: np.ndarray  # indices of sliding contacts
    jw: np.ndarray  # (S, n) w rows of the sliding contacts (jx or back jx)
    jy: np.ndarray
    cap: np.ndarray

    @classmethod
    def of(cls, d: Dense, m: Mode) -> _Restricted:
        el = m.spring == 0
        q = d.h + (d.sa[el].T * d.sk[el]) @ d.sa[el]
        c = d.g - d.sa[el].T @ (d.sk[el] * d.so[el]) + d.sa[~el].T @ (d.sl[~el] * m.spring[~el])
        be = m.dead != 0
        q = q + (d.da[be].T * d.dk[be]) @ d.da[be]
        c = c - d.da[be].T @ (d.dk[be] * (d.do[be] + m.dead[be] * d.dh[be]))
        st = m.floor == STUCK
        sl = np.flatnonzero((m.floor == FORWARD) | (m.floor == BACKWARD))
        side = np.where(m.floor[sl] == FORWARD, 1.0, d.back[sl])
        a = np.vstack((d.ea, d.jx[st], d.jy[st], d.wp[m.plus], d.wm[m.minus]))
        b = np.concatenate((d.ev, np.zeros(2 * st.sum()), d.gap[m.plus], d.gap[m.minus]))
        return cls(q, c, a, b, _Affine.of(a, b), sl, d.jx[sl] * side[:, None], d.jy[sl], d.cap[sl])

    def _slides(self, x):
        vw, vy = self.jw @ x, self.jy @ x
        r = np.maximum(np.hypot(vw, vy), SLIDE_FLOOR)
        uw, uy = vw / r, vy / r
        grad = self.q @ x + self.c + self.jw.T @ (self.cap * uw) + self.jy.T @ (self.cap * uy)
        return grad, r, uw, uy

    def solve(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Newton's method in the coordinates y of x = xp + z y that keep the active
        rows (every product with z formed once), from the solution with the
        sliding forces fixed along u (their last directions); returns (x,
        multipliers, linear solves)."""
        z, xp = self.rows.z, self.rows.xp
        zqz, zc = z.T @ self.q @ z, z.T @ (self.q @ xp + self.c)
        zw, zy = self.jw @ z, self.jy @ z
        y = -np.linalg.solve(zqz, zc + zw.T @ (self.cap * u[:, 0]) + zy.T @ (self.cap * u[:, 1]))
        solves = 1
        if self.slide.size:
            w0, y0, cap = self.jw @ xp, self.jy @ xp, self.cap

            def value(y):  # the restricted potential, less its constant at xp
                return 0.5 * y @ zqz @ y + zc @ y + cap @ np.hypot(w0 + zw @ y, y0 + zy @ y)

            f0 = value(y)
            for _ in range(NEWTON_MAX):
                vw, vy = w0 + zw @ y, y0 + zy @ y
                r = np.maximum(np.hypot(vw, vy), SLIDE_FLOOR)
                uw, uy = vw / r, vy / r
                grad = zqz @ y + zc + zw.T @ (cap * uw) + zy.T @ (cap * uy)
                # cap / r (I - u u') on (w, dy), mapped by the rows
                k = cap / r
                hw, hy, hc = k * (1 - uw * uw), k * (1 - uy * uy), -k * uw * uy
                hess = (zqz + (zw.T * hw) @ zw + (zy.T * hy) @ zy
                        + (zw.T * hc) @ zy + (zy.T * hc) @ zw)  # fmt: skip
                step = -np.linalg.solve(hess, grad)
                solves += 1
                t, slope = 1.0, grad @ step
                f1 = value(y + step)
                while t > 1e-6 and f1 > f0 + 1e-4 * t * slope + 1e-15 * abs(f0):
                    t *= 0.5
                    f1 = value(y + t * step)
                y, f0 = y + t * step, f1
                x = xp + z @ y
                if np.abs(z @ (t * step)).max() <= NEWTON_STEP * max(np.abs(x).max(), 1e-300):
                    break
        x = xp + z @ y
        return x, self.rows.multipliers(self._slides(x)[0]), solves


def admissible(d: Dense, m: Mode, null: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Multipliers with the same force balance (a' nu) as nu, moved into the cones
    (wall rows >= 0, sticking forces in their discs) where the active rows are
    dependent: a statically indeterminate load (floor and wall friction, two ends
    on one wall) is shared any way, and the minimum-norm share the KKT solve
    returns may put a wall row below zero. Gauss-Newton on the violations of
    slightly shrunk cones over nu + null(a') y; nu itself when a' has no null
    space (the verification judges whatever it returns)."""
    ne, k = d.ev.size, int((m.floor == STUCK).sum())
    if not null.shape[1]:
        return nu
    cap = d.cap[m.floor == STUCK]
    back = d.back[m.floor == STUCK]
    force = max(np.abs(nu).max(), 1e-300)
    # aim inside the cones by a margin, so that a load share with room to spare is
    # reached in finitely many sweeps (onto the cones' boundary it is only a limit)
    floor_w, radius = MARGIN * force, 1.0 - MARGIN

    def discs(v):
        sx, sy = v[ne : ne + k] / cap, v[ne + k : ne + 2 * k] / cap
        return np.hypot(sx / np.where(sx >= 0, 1.0, back), sy)

    walls = slice(ne + 2 * k, None)
    y = np.zeros(null.shape[1])
    for _ in range(PROJECTIONS):
        x = nu + null @ y
        if (x[walls] >= -DUAL * force).all() and (discs(x) <= 1.0 + DISC).all():
            break
        # Gauss-Newton on the violations of the shrunk cones (zero when inside them)
        low = x[walls] < floor_w
        res, jac = [x[walls][low] - floor_w], [null[walls][low]]
        sx, sy = x[ne : ne + k] / cap, x[ne + k : ne + 2 * k] / cap
        b = np.where(sx >= 0, 1.0, back)
        norm = np.maximum(np.hypot(sx / b, sy), 1e-300)
        out = norm > radius
        gx, gy = (sx / b / norm / (cap * b))[out], (sy / norm / cap)[out]
        res.append(norm[out] - radius)
        jac.append(
            gx[:, None] * null[ne : ne + k][out] + gy[:, None] * null[ne + k : ne + 2 * k][out]
        )
        y = y - np.linalg.lstsq(np.vstack(jac), np.concatenate(res), rcond=None)[0]
    return nu + null @ y


@dataclass
class Verdict:
    """The candidate's check against the full program and, if it holds, its forces."""

    solution: StepSolution | None
    stuck_s: np.ndarray  # sticking contacts' disc vectors (for a correction)
    plus_nu: np.ndarray
    minus_nu: np.ndarray
    failed: str  # the conditions that do not hold ("" when ok)

    @property
    def ok(self) -> bool:
        """Whether every optimality condition of the full program holds."""
        return not self.failed


def _cones(d: Dense, m: Mode, nu: np.ndarray):
    """The sticking contacts' disc vectors s (floor force -cap s), the active wall
    rows' multipliers, and which cone conditions nu fails."""
    ne, st = d.ev.size, m.floor == STUCK
    k, npl = int(st.sum()), int(m.plus.sum())
    cap, back = d.cap[st], d.back[st]
    s = np.column_stack((nu[ne : ne + k] / cap, nu[ne + k : ne + 2 * k] / cap))
    walls = nu[ne + 2 * k :]
    disc = np.hypot(s[:, 0] / np.where(s[:, 0] >= 0, 1.0, back), s[:, 1])
    force = max(np.abs(nu).max(initial=0.0), d.cap.max(initial=0.0), 1e-300)
    failed = []
    if (disc > 1.0 + DISC).any():
        failed.append(OUTSIDE_DISC)
    if (walls < -DUAL * force).any():
        failed.append(NEGATIVE_WALL)
    return s, walls[:npl], walls[npl:], failed


def verify(d: Dense, m: Mode, r: _Restricted, x: np.ndarray, nu: np.ndarray,
           iterations: int) -> Verdict:  # fmt: skip
    """Check x (and the restricted program r's multipliers nu) against the full
    program's optimality conditions; the forces from their definitions at x. A
    failure of the cones alone, where the active rows are dependent, is retried
    with another share of the load (admissible)."""
    spring = np.clip(d.sk * (d.sa @ x - d.so), -d.sl, d.sl)  # huber'(e)
    e = d.da @ x - d.do
    dead = d.dk * np.sign(e) * np.maximum(np.abs(e) - d.dh, 0.0)
    dx, dy = d.jx @ x, d.jy @ x
    side = np.where(dx >= 0, 1.0, d.back)
    rad = np.hypot(side * dx, dy)
    moving = (m.floor == FORWARD) | (m.floor == BACKWARD)
    failed = [] if (rad[moving] > 0).all() else ["sliding contact at rest"]
    rr = np.maximum(rad, 1e-300)
    slide_f = np.where(moving, d.cap, 0.0)
    terms = (d.h @ x, d.g, d.sa.T @ spring, d.da.T @ dead,
             d.jx.T @ (slide_f * side * side * dx / rr) + d.jy.T @ (slide_f * dy / rr),
             r.a.T @ nu)  # fmt: skip
    scale = max(max(np.abs(t).max(initial=0.0) for t in terms), 1e-300)
    if not np.abs(sum(terms)).max(initial=0.0) <= STATIONARITY * scale:
        failed.append("stationarity")
    ax = r.a @ x
    if not (np.abs(ax - r.b) <= FEASIBILITY * max(1.0, np.abs(r.b).max(initial=0.0),
                                                   np.abs(ax).max(initial=0.0))).all():  # fmt: skip
        failed.append("active rows infeasible")
    wall = d.wall @ x
    if not (wall - d.gap2 <= FEASIBILITY * max(1.0, np.abs(d.gap2).max(initial=0.0),
                                                np.abs(wall).max(initial=0.0))).all():  # fmt: skip
        failed.append("wall infeasible")
    s, nu_p, nu_m, cones = _cones(d, m, nu)
    if cones and not failed and r.rows.free.shape[1]:
        nu = admissible(d, m, r.rows.free, nu)
        s, nu_p, nu_m, cones = _cones(d, m, nu)
    failed += cones
    if failed:
        return Verdict(None, s, nu_p, nu_m, ", ".join(failed))
    st = m.floor == STUCK
    floor = np.zeros((d.cap.size, 2))
    floor[moving, 0] = -(slide_f * side * side * dx / rr)[moving]
    floor[moving, 1] = -(slide_f * dy / rr)[moving]
    floor[st] = -d.cap[st, None] * s
    zp, zm = np.zeros(d.gap.size), np.zeros(d.gap.size)
    zp[m.plus], zm[m.minus] = nu_p, nu_m
    sol = StepSolution(
        dz=x,
        floor_force=floor[: d.nf],
        wall_force=zp + zm,
        wall_friction=d.mu * (zm - zp),
        line_force=floor[d.nf :, 0],
        spring_force=-spring,
        dead_force=-dead,
        eq_force=-nu[: d.ev.size],
        status="Solved",
        iterations=iterations,
        fast_path=True,
    )
    return Verdict(sol, s, nu_p, nu_m, "")


def corrected(d: Dense, m: Mode, x: np.ndarray, v: Verdict) -> Mode:
    """The next mode from a rejected candidate (primal-dual active set): springs and
    dead zones to the region their e lies in, sticking contacts whose force left
    the disc slide along it, sliding ones that stopped (or turned) stick or turn,
    wall rows with a negative multiplier released, violated ones taken in."""
    new = mode_of(d, x)
    st = np.flatnonzero(m.floor == STUCK)
    s = v.stuck_s
    ex = s[:, 0] / np.where(s[:, 0] >= 0, 1.0, d.back[st])
    out = np.hypot(ex, s[:, 1]) > 1.0 + DISC
    floor, u = new.floor.copy(), new.u.copy()
    floor[st] = np.where(out, np.where(s[:, 0] >= 0, FORWARD, BACKWARD), STUCK)
    norm = np.maximum(np.hypot(ex, s[:, 1]), 1e-300)
    u[st] = np.column_stack((ex / norm, s[:, 1] / norm))
    floor = np.where(d.cap <= MIN_WEIGHT, FREE, floor)
    plus, minus = m.plus.copy(), m.minus.copy()
    release = -DUAL * max(np.abs(np.concatenate((v.plus_nu, v.minus_nu))).max(initial=0.0), 1e-300)
    plus[np.flatnonzero(m.plus)[v.plus_nu < release]] = False
    minus[np.flatnonzero(m.minus)[v.minus_nu < release]] = False
    # a wall newly violated on both rows takes in the more violated one only: both
    # would also stop its end along the wall, which its multipliers then decide
    over_p, over_m = d.wp @ x - d.gap, d.wm @ x - d.gap
    plus |= new.plus & ~m.plus & ~(new.minus & ~m.minus & (over_m > over_p))
    minus |= new.minus & ~m.minus & ~(new.plus & ~m.plus & (over_p >= over_m))
    return Mode(new.spring, new.dead, floor, u, plus, minus)


def _wall_multipliers(d: Dense, sol: StepSolution) -> tuple:
    """The wall rows' multipliers (n + mu t, n - mu t) of a solution: the normal
    force lambda = z+ + z- and the friction mu (z- - z+); rows of mu = 0 coincide
    and share lambda."""
    lam = np.asarray(sol.wall_force, float)
    half = np.divide(sol.wall_friction, d.mu, out=np.zeros_like(lam), where=d.mu > 0)
    return 0.5 * (lam - half), 0.5 * (lam + half)


class ActiveSet:
    """sim.solver = active_set: the verified fast path, ReusingClarabel behind it."""

    def __init__(self, fallback):
        self.fallback = fallback  # StepProblem -> StepSolution (step_solvers.ReusingClarabel)
        self._mode: Mode | None = None
        self._sizes: tuple | None = None
        self.hits = 0  # programs the fast path solved (verified)
        self.fallbacks = 0  # programs handed to Clarabel
        self.corrections = 0  # mode updates tried

    def __call__(self, p: StepProblem) -> StepSolution:
        d = Dense.of(p)
        if self._mode is not None and self._sizes == d.sizes():
            try:
                sol = self._fast(d)
            except np.linalg.LinAlgError:
                # The restricted system's factorisation failed (a degenerate prediction,
                # e.g. rows that vanish): a miss like any other, never an answer.
                sol = None
            if sol is not None:
                return sol
        self.fallbacks += 1
        sol = self.fallback(p)
        self._mode, self._sizes = mode_of(d, sol.dz, _wall_multipliers(d, sol)), d.sizes()
        return sol

    def _fast(self, d: Dense) -> StepSolution | None:
        """The verified solution from the predicted modes (corrected at most
        CORRECTIONS times), or None: the program goes to the fallback."""
        mode, solves = self._mode, 0
        for attempt in range(CORRECTIONS + 1):
            r = _Restricted.of(d, mode)
            x, nu, k = r.solve(mode.u[r.slide])
            solves += k
            verdict = verify(d, mode, r, x, nu, solves)
            if verdict.ok:
                self.hits += 1
                self._mode = mode_of(d, x, _wall_multipliers(d, verdict.solution))
                return verdict.solution
            if attempt < CORRECTIONS:
                self.corrections += 1
                mode = corrected(d, mode, x, verdict)
        return None
