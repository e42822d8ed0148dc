"""Friction laws of the paper (eq. 4-8) as force-velocity characteristics, and their fits.

Every law is written as a friction coefficient g(v) = F_f / F_N, so the normal
force is an input and the fitted parameters carry the names and units of the
friction.* parameters (mu_coulomb, mu_static, mu_viscous [s/m],
stribeck_velocity [m/s], stribeck_exponent).

    coulomb    g = mu_c sgn(v)                                          (5)
    viscous    g = mu_c sgn(v) + mu_v v                                 (5 + 7)
    stiction   g = mu_s sgn(v) for 0 < |v| < v_b, else as viscous       (4 + 5 + 7)
    stribeck   g = [mu_c + (mu_s - mu_c) exp(-|v / v_s|^k)] sgn(v) + mu_v v   (8)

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

import numpy as np
from scipy.optimize import least_squares

MODELS = ("coulomb", "viscous", "stiction", "stribeck")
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
# Bounds of the friction.* parameters in snake_common.params (stribeck_exponent
# 0.1..10, stribeck_velocity >= 1e-6 m/s); the fits respect them.
BOUNDS: dict[str, tuple[float, float]] = {
    "mu_coulomb": (0.0, 10.0),
    "mu_static": (0.0, 10.0),
    "mu_viscous": (0.0, 1000.0),
    "stribeck_velocity": (1e-6, 10.0),
    "stribeck_exponent": (0.1, 10.0),
}
DEFAULT_STICK_VELOCITY = 1e-3  # m/s, v_b: 1/13 of the linear actuator's 13 mm/s
# N, resolution of a force reading; its quantisation variance r^2/12 is added to
# each sample's residual in the information criteria (see the module docstring).
DEFAULT_FORCE_RESOLUTION = 1e-3
CRITERIA = ("bic", "aic", "aicc")


class FitError(ValueError):
    """Data that cannot be fitted: too few samples, non-finite values, no sliding."""


def sgn(v: np.ndarray) -> np.ndarray:
    """Eq. (6): +1, 0, -1."""
    return np.sign(v)


def coefficient(model: str, v, params: dict, stick_velocity: float = DEFAULT_STICK_VELOCITY):
    """g(v) = F_f / F_N of a law; params by friction.* name (without the prefix)."""
    v = np.asarray(v, dtype=float)
    s = sgn(v)
    mu_c = params.get("mu_coulomb", 0.0)
    mu_v = params.get("mu_viscous", 0.0)
    if model == "coulomb":
        return mu_c * s
    if model == "viscous":
        return mu_c * s + mu_v * v
    if model == "stiction":
        band = np.abs(v) < stick_velocity
        return np.where(band, params["mu_static"] * s, mu_c * s + mu_v * v)
    if model == "stribeck":
        mu_s = params["mu_static"]
        v_s = params["stribeck_velocity"]
        k = params["stribeck_exponent"]
        decay = np.exp(-(np.abs(v / v_s) ** k))
        return (mu_c + (mu_s - mu_c) * decay) * s + mu_v * v
    raise ValueError(f"unknown friction model {model!r} (one of {', '.join(MODELS)})")


def force(model: str, v, normal_force, params: dict, **kw) -> np.ndarray:
    """F_f = F_N g(v) [N], signed along sgn(v) as the paper writes it."""
    return np.asarray(normal_force, dtype=float) * coefficient(model, v, params, **kw)


@dataclass(frozen=True)
class Fit:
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

    @property
    def k(self) -> int:
        return len(self.params)

    @property
    def rms(self) -> float:
        return math.sqrt(self.rss / self.n)

    def criterion(self, name: str) -> float:
        return {"aic": self.aic, "aicc": self.aicc, "bic": self.bic}[name]

    def to_dict(self) -> dict:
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
    if model == "stiction":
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
) -> Fit:
    """Least-squares fit of one law to friction force [N] against velocity [m/s].

    Residuals are in newtons: F - F_N g(v; theta). The parameter covariance is
    s^2 (J^T J)^-1 with s^2 = (RSS + n r^2 / 12) / (n - p) (r: force_resolution),
    J the Jacobian at the optimum; a
    parameter that the data do not constrain (a singular direction) gets a
    standard error of None.
    """
    if model not in PARAMS:
        raise ValueError(f"unknown friction model {model!r} (one of {', '.join(MODELS)})")
    v, f, fn = _clean(velocity, force_n, normal_force, min_speed)
    names = PARAMS[model]
    p = len(names)
    if v.size <= p + 1:
        raise FitError(f"{model}: {v.size} sliding samples, need more than {p + 1}")
    lower = [BOUNDS[n][0] for n in names]
    upper = [BOUNDS[n][1] for n in names]
    x0 = np.clip(_initial(model, v, f / fn, stick_velocity), lower, upper)

    def residual(x):
        return f - fn * coefficient(model, v, dict(zip(names, x, strict=True)), stick_velocity)

    best = None
    starts = [x0]
    if model == "stribeck":
        # The exponential term has local minima; a few starts over v_s and k.
        speed = np.abs(v)
        for q in (0.05, 0.5):
            for k in (1.0, 4.0):
                x = x0.copy()
                x[names.index("stribeck_velocity")] = max(np.quantile(speed, q), 1e-5)
                x[names.index("stribeck_exponent")] = k
                starts.append(np.clip(x, lower, upper))
    for x_start in starts:
        res = least_squares(residual, x_start, bounds=(lower, upper), x_scale="jac")
        if best is None or res.cost < best.cost:
            best = res
    rss = float(2.0 * best.cost)
    n = v.size
    floor = n * force_resolution**2 / 12.0
    cov = _covariance(best.jac, rss + floor, n, p)
    stderr = {}
    for i, name in enumerate(names):
        var = cov[i, i]
        stderr[name] = float(math.sqrt(var)) if np.isfinite(var) and var >= 0 else None
    aic, aicc, bic = information_criteria(rss + floor, n, p)
    return Fit(
        model=model,
        params={name: float(x) for name, x in zip(names, best.x, strict=True)},
        stderr=stderr,
        n=n,
        rss=rss,
        aic=aic,
        aicc=aicc,
        bic=bic,
        converged=bool(best.success),
        covariance=cov,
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
    """The best law fitted to each direction separately."""

    model: str
    positive: Fit
    negative: Fit
    # (p+ - p-) / mean(p+, p-) per parameter, with its propagated standard error
    relative: dict[str, float | None]
    relative_stderr: dict[str, float | None]
    symmetric: bool  # every parameter's difference within 2 standard errors

    def to_dict(self) -> dict:
        return {
            "model": self.model,
            "positive": {"params": self.positive.params, "stderr": self.positive.stderr},
            "negative": {"params": self.negative.params, "stderr": self.negative.stderr},
            "relative_difference": self.relative,
            "relative_difference_stderr": self.relative_stderr,
            "symmetric_within_2_sigma": self.symmetric,
        }


def asymmetry(model: str, velocity, force_n, normal_force, **kw) -> Asymmetry:
    """Fit `model` to v > 0 and to v < 0 (mirrored) and compare parameter by parameter."""
    v = np.asarray(velocity, dtype=float).ravel()
    f = np.asarray(force_n, dtype=float).ravel()
    fn = np.broadcast_to(np.asarray(normal_force, dtype=float), v.shape).ravel()
    pos = v > 0
    neg = v < 0
    fit_pos = fit(model, v[pos], f[pos], fn[pos], **kw)
    fit_neg = fit(model, v[neg], f[neg], fn[neg], **kw)
    relative: dict[str, float | None] = {}
    rel_se: dict[str, float | None] = {}
    symmetric = True
    for name in PARAMS[model]:
        a, b = fit_pos.params[name], fit_neg.params[name]
        sa, sb = fit_pos.stderr[name], fit_neg.stderr[name]
        mean = 0.5 * (a + b)
        if mean > 0:
            relative[name] = (a - b) / mean
            if sa is not None and sb is not None:
                # |d/da| = b / mean^2 and |d/db| = a / mean^2 of (a - b) / mean
                rel_se[name] = math.hypot(b * sa, a * sb) / mean**2
            else:
                rel_se[name] = None
        else:
            relative[name] = None
            rel_se[name] = None
        if sa is not None and sb is not None and abs(a - b) > 2 * math.hypot(sa, sb):
            symmetric = False
    return Asymmetry(model, fit_pos, fit_neg, relative, rel_se, symmetric)


@dataclass(frozen=True)
class FrictionResult:
    fits: list[Fit]
    best: Fit
    criterion: str
    asymmetry: Asymmetry | None

    def to_dict(self) -> dict:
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
    except FitError:
        asym = None  # one direction only
    return FrictionResult(fits, best, criterion, asym)
