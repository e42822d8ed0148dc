"""Friction laws of the paper (eq. 4-8) as force-velocity characteristics, and their fits.

Every law is written as a friction coefficient g(v) = F_f / F_N, so the normal
force is an input and the fitted parameters carry the names and units of the
friction.* parameters (mu_coulomb, mu_static, mu_viscous [s/m],
stribeck_velocity [m/s], stribeck_exponent).

    coulomb    g = mu_c sgn(v)                                          (5)
    viscous    g = mu_c sgn(v) + mu_v v                                 (5 + 7)
    stiction   g = mu_s sgn(v) for 0 < |v| < v_b, else as viscous       (4 + 5 + 7)
    stribeck   g = [mu_c + (mu_s - mu_c) exp(-|v / v_s|^k)] sgn(v) + mu_v v   (8)

The laws themselves are snake_common.friction_laws, the simulator's too; this
module adds the fits.

Stiction (4) is a statement about v = 0: the surface holds any applied force up
to F_s. Against velocity it shows only as the breakaway force at the onset of
sliding, so the law is read as the Karnopp band: below the velocity v_b (the
resolution that tells "just started to slide" from "sliding") the force is
F_s, above it Coulomb + viscous. Samples at exactly v = 0 carry no velocity
information (the force there is whatever the other forces impose) and are left
out of every fit.

Model selection: BIC by default. The four laws are nested; AIC's fixed penalty of
2 per parameter picks a model with one spurious parameter with a probability of
about 16 % however much data there is, while BIC's ln(n) penalty makes the
choice consistent. AIC, AICc and BIC are all reported. The criteria take the
residual variance plus the quantisation variance r^2 / 12 of a force reading
(r = 1 mN by default): exact data, such as a noise-free simulation, would
otherwise rank the laws by floating-point rounding, whereas with the floor two
laws that both fit to within the resolution tie and the simpler one wins.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import chi2
from scipy.stats import t as student_t
from snake_common.params import FRICTION, FrictionModel, names

from snake_common import friction_laws as laws

MODELS = laws.MODELS
PARAMS: dict[str, tuple[str, ...]] = {
    "coulomb": ("mu_coulomb",),
    "viscous": ("mu_coulomb", "mu_viscous"),
    "stiction": ("mu_static", "mu_coulomb", "mu_viscous"),
    "stribeck": (
        "mu_coulomb",
        "mu_static",
        "mu_viscous",
        "stribeck_velocity",
        "stribeck_exponent",
    ),
}
# The ranges of the friction.* parameters in snake_common.params: a fitted law is
# one the simulator (and the docs' tables) would accept as a parameter.
BOUNDS: dict[str, tuple[float, float]] = {
    spec.name.removeprefix("friction."): (spec.min, spec.max)
    for spec in FRICTION
    if spec.min is not None and spec.max is not None
}
DEFAULT_STICK_VELOCITY = 1e-3  # m/s, v_b: 1/13 of the linear actuator's 13 mm/s
# N, resolution of a force reading; its quantisation variance r^2/12 is added to
# each sample's residual in the information criteria (see the module docstring).
DEFAULT_FORCE_RESOLUTION = 1e-3


class Criterion(StrEnum):
    """The information criteria a law is selected by (the module docstring)."""

    BIC = "bic"
    AIC = "aic"
    AICC = "aicc"


CRITERIA = names(Criterion)
ASYMMETRY_LEVEL = 0.05  # the likelihood-ratio test's level for calling a surface asymmetric


class FitError(ValueError):
    """Data that cannot be fitted: too few samples, non-finite values, no sliding."""


def coefficient(model: str, v, params: dict, stick_velocity: float = DEFAULT_STICK_VELOCITY):
    """g(v) = F_f / F_N of a law (snake_common.friction_laws, the simulator's too), the
    stiction law read with the Karnopp band v_b = stick_velocity."""
    return laws.coefficient(model, v, params, stick_velocity)


def force(model: str, v, normal_force, params: dict, **kw) -> np.ndarray:
    """F_f = F_N g(v) [N], signed along sgn(v) as the paper writes it."""
    return np.asarray(normal_force, dtype=float) * coefficient(model, v, params, **kw)


@dataclass(frozen=True)
class Fit:
    """One friction law fitted to (velocity, force) samples: parameters, errors, criteria."""

    model: str
    params: dict[str, float]
    stderr: dict[str, float | None]  # None: not identifiable from these data
    n: int
    rss: float
    aic: float
    aicc: float
    bic: float
    converged: bool
    covariance: np.ndarray = field(repr=False, compare=False)
    at_bound: tuple[str, ...] = ()  # parameters the fit left on a bound of BOUNDS
    floor: float = 0.0  # the resolution's share added to rss in the criteria

    def interval(self, name: str, level: float = 0.95) -> tuple[float, float] | None:
        """Student-t interval of one parameter (n - p degrees of freedom); None when the
        data do not identify it."""
        se = self.stderr[name]
        if se is None:
            return None
        q = float(student_t.ppf(0.5 + level / 2.0, max(self.n - self.k, 1)))
        return self.params[name] - q * se, self.params[name] + q * se

    def identifiable(self, name: str) -> bool:
        """The data constrain it: a finite standard error, and its 95 % interval is
        narrower than the parameter's whole range."""
        ci = self.interval(name)
        lo, hi = BOUNDS[name]
        return ci is not None and (ci[1] - ci[0]) < (hi - lo)

    @property
    def k(self) -> int:
        """The number of fitted parameters."""
        return len(self.params)

    @property
    def rms(self) -> float:
        """The root-mean-square residual, N."""
        return math.sqrt(self.rss / self.n)

    def criterion(self, name: str) -> float:
        """The value of the information criterion `name` (aic, aicc, bic)."""
        return {"aic": self.aic, "aicc": self.aicc, "bic": self.bic}[name]

    def to_dict(self) -> dict:
        """The fit as the summary's JSON entry."""
        return {
            "model": self.model,
            "params": dict(self.params),
            "stderr": dict(self.stderr),
            "n": self.n,
            "rss": self.rss,
            "rms_N": self.rms,
            "aic": self.aic,
            "aicc": self.aicc,
            "bic": self.bic,
            "converged": self.converged,
            "ci95": {
                k: (list(self.interval(k)) if self.interval(k) else None) for k in self.params
            },
            "unidentifiable": [k for k in self.params if not self.identifiable(k)],
            "at_bound": list(self.at_bound),
        }


def _clean(velocity, force_n, normal_force, min_speed: float):
    v = np.asarray(velocity, dtype=float).ravel()
    f = np.asarray(force_n, dtype=float).ravel()
    fn = np.broadcast_to(np.asarray(normal_force, dtype=float), v.shape).ravel()
    if not (v.shape == f.shape == fn.shape):
        raise FitError(f"velocity, force and normal force differ in length ({v.size}, {f.size})")
    finite = np.isfinite(v) & np.isfinite(f) & np.isfinite(fn)
    if not finite.all():
        raise FitError(f"{int((~finite).sum())} non-finite samples")
    if (fn <= 0).any():
        raise FitError("normal force must be positive")
    keep = np.abs(v) > min_speed
    return v[keep], f[keep], fn[keep]


def _initial(model: str, v: np.ndarray, g: np.ndarray, stick_velocity: float) -> list[float]:
    """Starting values from the data: level of |g|, slope of |g| against |v|."""
    a = np.abs(g)
    speed = np.abs(v)
    slope, level = np.polyfit(speed, a, 1) if np.ptp(speed) > 0 else (0.0, a.mean())
    level = float(max(level, 1e-3))
    slope = float(max(slope, 0.0))
    slow = speed < np.quantile(speed, 0.2)
    peak = float(max(a[slow].max() if slow.any() else level, level))
    start = {
        "mu_coulomb": level,
        "mu_static": max(peak, level * 1.05),
        "mu_viscous": slope,
        "stribeck_velocity": float(max(np.quantile(speed, 0.2), 1e-5)),
        "stribeck_exponent": 2.0,
    }
    if model == FrictionModel.STICTION:
        band = speed < stick_velocity
        start["mu_static"] = float(a[band].mean()) if band.any() else level
    return [start[name] for name in PARAMS[model]]


def fit(
    model: str,
    velocity,
    force_n,
    normal_force,
    *,
    stick_velocity: float = DEFAULT_STICK_VELOCITY,
    min_speed: float = 0.0,
    force_resolution: float = DEFAULT_FORCE_RESOLUTION,
    sigma=None,
) -> Fit:
    """Least-squares fit of one law to friction force [N] against velocity [m/s].

    With sigma (the standard error of every point, e.g. of a speed level's mean;
    fit_levels), the residuals are weighted by 1 / sqrt(sigma^2 + r^2 / 12) and the
    covariance is scaled by the weighted residual variance (the errors' scale is
    estimated, their ratios are trusted).

    Residuals are in newtons: F - F_N g(v; theta). The parameter covariance is
    s^2 (J^T J)^-1 with s^2 = (RSS + n r^2 / 12) / (n - p) (r: force_resolution),
    J the Jacobian at the optimum; a
    parameter that the data do not constrain (a singular direction) gets a
    standard error of None.
    """
    if model not in PARAMS:
        raise ValueError(f"unknown friction model {model!r} (one of {', '.join(MODELS)})")
    v, f, fn = _clean(velocity, force_n, normal_force, min_speed)
    if sigma is None:
        weight = np.ones_like(v)
        floor_var = force_resolution**2 / 12.0
    else:
        se = np.broadcast_to(np.asarray(sigma, dtype=float), np.shape(velocity)).ravel()
        se = se[np.abs(np.asarray(velocity, dtype=float).ravel()) > min_speed]
        if not np.all(np.isfinite(se)) or np.any(se < 0):
            raise FitError("standard errors must be finite and >= 0")
        weight = 1.0 / np.sqrt(se**2 + force_resolution**2 / 12.0)
        floor_var = None  # the quantisation variance in weighted units, below
    names = PARAMS[model]
    p = len(names)
    if v.size <= p + 1:
        raise FitError(f"{model}: {v.size} sliding samples, need more than {p + 1}")
    lower = [BOUNDS[n][0] for n in names]
    upper = [BOUNDS[n][1] for n in names]
    x0 = np.clip(_initial(model, v, f / fn, stick_velocity), lower, upper)

    def residual(x):
        params = dict(zip(names, x, strict=True))
        return weight * (f - fn * coefficient(model, v, params, stick_velocity))

    best = None
    starts = [x0]
    if model == FrictionModel.STRIBECK:
        # The exponential term has local minima; a few starts over v_s and k.
        speed = np.abs(v)
        for q in (0.05, 0.5):
            for k in (1.0, 4.0):
                x = x0.copy()
                x[names.index("stribeck_velocity")] = max(np.quantile(speed, q), 1e-5)
                x[names.index("stribeck_exponent")] = k
                starts.append(np.clip(x, lower, upper))
    for x_start in starts:
        res = least_squares(residual, x_start, bounds=(lower, upper), x_scale="jac", max_nfev=60)
        if best is None or res.cost < best.cost:
            best = res
    rss = float(2.0 * best.cost)
    n = v.size
    # the resolution's variance r^2 / 12 per point joins the residuals (module docstring)
    floor = (
        n * floor_var
        if floor_var is not None
        else float(np.sum(weight**2)) * force_resolution**2 / 12.0
    )
    cov = _covariance(best.jac, rss + floor, n, p)
    stderr = {}
    for i, name in enumerate(names):
        var = cov[i, i]
        stderr[name] = float(math.sqrt(var)) if np.isfinite(var) and var >= 0 else None
    aic, aicc, bic = information_criteria(rss + floor, n, p)
    params = {name: float(x) for name, x in zip(names, best.x, strict=True)}
    at_bound = [
        name
        for name in names
        if min(abs(params[name] - BOUNDS[name][0]), abs(params[name] - BOUNDS[name][1]))
        <= 1e-6 * max(1.0, abs(params[name]))
    ]
    return Fit(
        model=model,
        params=params,
        stderr=stderr,
        n=n,
        rss=rss,
        aic=aic,
        aicc=aicc,
        bic=bic,
        converged=bool(best.success),
        covariance=cov,
        at_bound=tuple(at_bound),
        floor=floor,
    )


def _covariance(jac: np.ndarray, rss: float, n: int, p: int) -> np.ndarray:
    """s^2 (J^T J)^-1; directions the data leave free get an infinite variance."""
    dof = max(n - p, 1)
    s2 = rss / dof
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    tol = np.finfo(float).eps * max(jac.shape) * (sv[0] if sv.size else 0.0) * 1e3
    good = sv > tol
    inv = (vt[good].T / sv[good] ** 2) @ vt[good]
    cov = inv * s2
    free = ~good
    if free.any():
        # A parameter loading on a free direction is not identifiable.
        loading = np.abs(vt[free]).max(axis=0) > 1e-6
        for i in np.flatnonzero(loading):
            cov[i, i] = math.inf
    return cov


def information_criteria(rss: float, n: int, p: int) -> tuple[float, float, float]:
    """AIC, AICc and BIC of a Gaussian least-squares fit (the noise variance counts)."""
    k = p + 1
    rss = max(rss, np.finfo(float).tiny * n)
    log_like_term = n * math.log(rss / n)
    aic = log_like_term + 2 * k
    aicc = aic + (2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else math.inf)
    bic = log_like_term + k * math.log(n)
    return aic, aicc, bic


def fit_all(
    velocity,
    force_n,
    normal_force,
    models: Sequence[str] = MODELS,
    **kw,
) -> list[Fit]:
    """Every law that can be fitted to these data (a law with too few samples is skipped)."""
    fits = []
    for model in models:
        try:
            fits.append(fit(model, velocity, force_n, normal_force, **kw))
        except FitError:
            if model == models[0]:
                raise
    return fits


def select(fits: Sequence[Fit], criterion: str = "bic") -> Fit:
    """The fit with the lowest information criterion (ties: the simpler law)."""
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}")
    if not fits:
        raise FitError("no fits to choose from")
    return min(fits, key=lambda f: (f.criterion(criterion), f.k))


@dataclass(frozen=True)
class Asymmetry:
    """One law shared by both directions against one per direction (nested models).

    The direction-specific model has twice the parameters; the likelihood-ratio
    statistic n ln(RSS_shared / RSS_separate) is chi^2 with k degrees of freedom
    when the surface is symmetric: one test for the whole law, no per-parameter
    multiplicity. `symmetric` is the test's decision at ASYMMETRY_LEVEL; both BICs
    are reported."""

    model: str
    shared: Fit
    positive: Fit
    negative: Fit
    lr_statistic: float
    p_value: float
    bic_shared: float
    bic_separate: float
    # (p+ - p-) / mean(p+, p-) per parameter, with its propagated standard error
    relative: dict[str, float | None]
    relative_stderr: dict[str, float | None]

    @property
    def symmetric(self) -> bool:
        """The likelihood-ratio test does not reject the shared law at 5 %. (BIC's
        penalty, ln n per parameter, is only 2.3 for the ten levels of a short run: it
        would call a symmetric surface asymmetric about one time in ten.)"""
        return self.p_value >= ASYMMETRY_LEVEL

    def to_dict(self) -> dict:
        """The test as the summary's JSON entry."""
        return {
            "model": self.model,
            "positive": {"params": self.positive.params, "stderr": self.positive.stderr},
            "negative": {"params": self.negative.params, "stderr": self.negative.stderr},
            "relative_difference": self.relative,
            "relative_difference_stderr": self.relative_stderr,
            "lr_statistic": self.lr_statistic,
            "lr_dof": len(self.shared.params),
            "p_value": self.p_value,
            "bic_shared": self.bic_shared,
            "bic_separate": self.bic_separate,
            "bic_prefers_shared": self.bic_shared <= self.bic_separate,
            "test_level": ASYMMETRY_LEVEL,
            "symmetric": self.symmetric,
        }


def asymmetry(model: str, velocity, force_n, normal_force, sigma=None, **kw) -> Asymmetry:
    """Fit `model` to both directions at once and to v > 0 and v < 0 separately."""
    v = np.asarray(velocity, dtype=float).ravel()
    f = np.asarray(force_n, dtype=float).ravel()
    fn = np.broadcast_to(np.asarray(normal_force, dtype=float), v.shape).ravel()
    se = None if sigma is None else np.broadcast_to(np.asarray(sigma, float), v.shape).ravel()
    pos, neg = v > 0, v < 0

    def part(mask):
        return fit(model, v[mask], f[mask], fn[mask], sigma=None if se is None else se[mask], **kw)

    shared = part(pos | neg)
    fit_pos, fit_neg = part(pos), part(neg)
    n, k = shared.n, shared.k
    rss_shared = max(shared.rss + shared.floor, 1e-300)
    rss_sep = max(fit_pos.rss + fit_neg.rss + fit_pos.floor + fit_neg.floor, 1e-300)
    lr = max(n * math.log(rss_shared / rss_sep), 0.0)
    bic_shared = n * math.log(rss_shared / n) + (k + 1) * math.log(n)
    bic_sep = n * math.log(rss_sep / n) + (2 * k + 1) * math.log(n)
    relative: dict[str, float | None] = {}
    rel_se: dict[str, float | None] = {}
    for name in PARAMS[model]:
        a, b = fit_pos.params[name], fit_neg.params[name]
        sa, sb = fit_pos.stderr[name], fit_neg.stderr[name]
        mean = 0.5 * (a + b)
        if mean > 0:
            relative[name] = (a - b) / mean
            # |d/da| = b / mean^2 and |d/db| = a / mean^2 of (a - b) / mean
            ok = sa is not None and sb is not None
            rel_se[name] = math.hypot(b * sa, a * sb) / mean**2 if ok else None
        else:
            relative[name] = rel_se[name] = None
    return Asymmetry(
        model, shared, fit_pos, fit_neg, lr, float(chi2.sf(lr, k)), bic_shared, bic_sep,
        relative, rel_se,
    )  # fmt: skip


@dataclass(frozen=True)
class Level:
    """One speed segment reduced to its means: an independent observation."""

    velocity: float  # m/s, mean over the segment's steady part
    force: float  # N, mean, signed with the velocity
    normal_force: float  # N
    stderr: float  # N, standard error of the mean force (block means)
    samples: int


def levels(
    velocity, force_n, normal_force, segment, blocks: int = 5, trim: float = 0.2
) -> list[Level]:
    """Per segment (an integer label per sample; < 0 = not in a segment) the means of
    its steady part (the first `trim` of it dropped: acceleration, breakaway) and the
    standard error of the mean force from `blocks` contiguous block means: samples
    within a segment are correlated, blocks of a constant-speed segment nearly not,
    so the levels, not the samples, are the independent observations."""
    v = np.asarray(velocity, float).ravel()
    f = np.asarray(force_n, float).ravel()
    fn = np.broadcast_to(np.asarray(normal_force, float), v.shape).ravel()
    seg = np.asarray(segment).ravel()
    out = []
    for label in sorted(set(int(x) for x in seg[seg >= 0])):
        idx = np.flatnonzero(seg == label)
        idx = idx[int(trim * idx.size) :]
        if idx.size < 2 * blocks:
            continue
        parts = np.array_split(idx, blocks)
        means = np.array([f[p].mean() for p in parts])
        out.append(
            Level(
                float(v[idx].mean()),
                float(f[idx].mean()),
                float(fn[idx].mean()),
                float(means.std(ddof=1) / math.sqrt(blocks)),
                int(idx.size),
            )
        )
    return out


def analyse_levels(
    found: Sequence[Level],
    *,
    criterion: str = "bic",
    models: Sequence[str] = MODELS,
    **kw,
) -> FrictionResult:
    """analyse() on segment means, weighted by their sample counts.

    Every level's mean has the variance s^2 / n_i of its samples' spread s (pooled
    over the levels from their block standard errors): weights from the counts,
    not from each level's own five-block estimate, which scatters by about a third
    and would make the fit trust the levels whose noise it underestimated."""
    if len(found) < 3:
        raise FitError(f"{len(found)} speed levels: need at least 3")
    v = np.array([x.velocity for x in found])
    f = np.array([x.force for x in found])
    fn = np.array([x.normal_force for x in found])
    return analyse(v, f, fn, criterion=criterion, models=models, sigma=level_sigma(found), **kw)


def level_sigma(found: Sequence[Level]) -> np.ndarray:
    """Standard error of every level's mean: s / sqrt(n_i), s pooled over the levels."""
    n = np.array([x.samples for x in found], dtype=float)
    spread = math.sqrt(float(np.mean(np.array([x.stderr for x in found]) ** 2 * n)))
    return spread / np.sqrt(n)


@dataclass(frozen=True)
class FrictionResult:
    """Every law fitted, the one the criterion selects, and the asymmetry test."""

    fits: list[Fit]
    best: Fit
    criterion: str
    asymmetry: Asymmetry | None

    def to_dict(self) -> dict:
        """The result as the summary's JSON entry."""
        return {
            "best_model": self.best.model,
            "criterion": self.criterion,
            "fits": [f.to_dict() for f in self.fits],
            "asymmetry": self.asymmetry.to_dict() if self.asymmetry else None,
        }


def analyse(
    velocity,
    force_n,
    normal_force,
    *,
    criterion: str = "bic",
    models: Sequence[str] = MODELS,
    **kw,
) -> FrictionResult:
    """Fit every law, pick the best, and compare the two directions with the best law."""
    fits = fit_all(velocity, force_n, normal_force, models, **kw)
    best = select(fits, criterion)
    try:
        asym = asymmetry(best.model, velocity, force_n, normal_force, **kw)
    except (FitError, ValueError):
        asym = None  # one direction only
    return FrictionResult(fits, best, criterion, asym)
