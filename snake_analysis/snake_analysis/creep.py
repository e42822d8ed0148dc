"""The friction experiment's creep test: the creep width w from a creep under constant load.

The robot, every joint held, lies in the pipe tilted by a below the surface's
break-away (tan(a) < mu0): the weight's component along the pipe is a constant
load, the same fraction r = tan(a) of the normal force at every contact. A
surface without a creep regime holds it; one with a creep width w creeps down at
the steady speed v where the regularised law (snake_common.friction_laws) balances
it, g_dry(0+) v / w + mu_v v = r, so

    w = mu0 v / (r - mu_v v)

with mu0 = g_dry(0+) and mu_v from the speed sweep's fitted law. v is the slope of
the head's position (from the head distance sensor) against time over the steady
part of the run. Its standard error is the least-squares one with the residuals'
lag-1 autocorrelation rho taken into account (effective sample count
n (1 - rho) / (1 + rho)): sensor noise is white, a slow drift is not. The error of
w is propagated from v, mu0 and mu_v (delta method, mu0 and mu_v with the fit's
covariance) and its interval is Student-t on the effective degrees of freedom.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import t as student_t
from snake_common.params import FrictionModel

from snake_common import friction_laws as laws

TRIM = 0.2  # the first fifth of the run dropped: the start from rest


class CreepError(ValueError):
    """Data from which no creep width follows: too few samples, a load at or above
    break-away, no slope."""


@dataclass(frozen=True)
class Velocity:
    """A mean velocity with its standard error and effective degrees of freedom."""

    value: float  # m/s, along +x
    stderr: float
    dof: float  # effective degrees of freedom
    samples: int


def creep_velocity(t, position, trim: float = TRIM) -> Velocity:
    """Least-squares slope of position [m] against time [s] after the first `trim` of
    the run, with the autocorrelation-corrected standard error."""
    t = np.asarray(t, dtype=float).ravel()
    x = np.asarray(position, dtype=float).ravel()
    if t.shape != x.shape:
        raise CreepError(f"{t.size} times but {x.size} positions")
    ok = np.isfinite(t) & np.isfinite(x)
    t, x = t[ok], x[ok]
    keep = t >= t.min() + trim * np.ptp(t) if t.size else np.zeros(0, bool)
    t, x = t[keep], x[keep]
    if t.size < 10 or np.ptp(t) <= 0:
        raise CreepError(f"{t.size} position samples in the creep run's steady part: need 10")
    tc = t - t.mean()
    slope = float(np.dot(tc, x - x.mean()) / np.dot(tc, tc))
    resid = x - x.mean() - slope * tc
    rho = float(np.dot(resid[1:], resid[:-1]) / max(np.dot(resid, resid), 1e-300))
    rho = min(max(rho, 0.0), 0.99)
    n_eff = max(t.size * (1.0 - rho) / (1.0 + rho), 3.0)
    var = float(np.dot(resid, resid)) / (t.size - 2) / float(np.dot(tc, tc))
    stderr = math.sqrt(var * t.size / n_eff)
    return Velocity(slope, stderr, n_eff - 2.0, int(t.size))


@dataclass(frozen=True)
class CreepEstimate:
    """The creep speed a friction law predicts on a slope, against the measured velocity."""

    velocity: Velocity  # of the robot along +x
    slope_deg: float
    mu0: float  # g_dry(0+) of the fitted law
    mu_viscous: float  # s/m
    width: float  # m/s
    stderr: float  # m/s

    @property
    def load_ratio(self) -> float:
        """tan(slope): the downhill force over the normal force."""
        return math.tan(math.radians(self.slope_deg))

    @property
    def downhill(self) -> float:
        """The creep speed down the slope (negative: it moved uphill, i.e. noise)."""
        return -math.copysign(1.0, self.slope_deg) * self.velocity.value

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        """The confidence interval of the creep width at a level (Student t)."""
        q = float(student_t.ppf(0.5 + level / 2.0, max(self.velocity.dof, 1.0)))
        return self.width - q * self.stderr, self.width + q * self.stderr

    @property
    def detected(self) -> bool:
        """The 95 % interval excludes w = 0: the surface creeps."""
        return self.interval()[0] > 0.0

    def to_dict(self) -> dict:
        """The estimate as the summary's JSON entry."""
        lo, hi = self.interval()
        return {
            "creep_width_m_s": self.width,
            "creep_width_stderr_m_s": self.stderr,
            "creep_width_ci95_m_s": [lo, hi],
            "detected": self.detected,
            "creep_velocity_m_s": self.downhill,
            "creep_velocity_stderr_m_s": self.velocity.stderr,
            "velocity_dof": self.velocity.dof,
            "samples": self.velocity.samples,
            "slope_deg": self.slope_deg,
            "load_ratio": self.load_ratio,
            "mu0": self.mu0,
            "mu_viscous": self.mu_viscous,
        }


def creep_width(
    velocity: Velocity,
    slope_deg: float,
    mu0: float,
    mu_viscous: float = 0.0,
    cov=None,
) -> CreepEstimate:
    """w = mu0 v / (r - mu_v v), r = tan(slope), with its propagated standard error.

    cov: the 2 x 2 covariance of (mu0, mu_viscous) from the sweep's fit (None: exact)."""
    if not (math.isfinite(slope_deg) and slope_deg != 0.0 and abs(slope_deg) < 90.0):
        raise CreepError(f"the creep test needs a slope, got {slope_deg} deg")
    r = math.tan(math.radians(abs(slope_deg)))
    if not (mu0 > 0 and math.isfinite(mu0)):
        raise CreepError(f"the surface's mu0 must be positive, got {mu0}")
    if r >= mu0:
        raise CreepError(
            f"the creep test's load ratio tan({abs(slope_deg):g} deg) = {r:.3g} is not below "
            f"break-away mu0 = {mu0:.3g}: the robot slides, it does not creep"
        )
    v = -math.copysign(1.0, slope_deg) * velocity.value
    den = r - mu_viscous * v
    if den <= 0:
        raise CreepError("the creep speed is beyond the viscous law's balance: not a creep")
    width = mu0 * v / den
    grad = np.array([mu0 * r / den**2, v / den, mu0 * v**2 / den**2])  # d/d(v, mu0, mu_v)
    c = np.zeros((3, 3))
    c[0, 0] = velocity.stderr**2
    if cov is not None:
        c[1:, 1:] = np.asarray(cov, dtype=float)
    stderr = float(math.sqrt(max(grad @ c @ grad, 0.0)))
    return CreepEstimate(velocity, float(slope_deg), float(mu0), float(mu_viscous), width, stderr)


def law_at_rest(best) -> tuple[float, float, np.ndarray]:
    """(mu0, mu_v, their 2 x 2 covariance) of a fitted law (snake_analysis.friction.Fit):
    mu0 = g_dry(0+), the dry coefficient the creep ramp scales (mu_c, or mu_s for
    Stribeck); a parameter the law lacks counts as exact (covariance 0)."""
    names = list(best.params)
    mu0 = float(laws.dry(best.model, 0.0, best.params))
    mu_v = float(laws.viscous(best.model, best.params))
    which = ("mu_static" if best.model == FrictionModel.STRIBECK else "mu_coulomb",
             "mu_viscous" if mu_v > 0 or "mu_viscous" in names else None)  # fmt: skip
    cov = np.zeros((2, 2))
    for i, a in enumerate(which):
        for j, b in enumerate(which):
            if a in names and b in names:
                value = best.covariance[names.index(a), names.index(b)]
                cov[i, j] = value if np.isfinite(value) else 0.0
    return mu0, mu_v, cov
