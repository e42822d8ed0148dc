"""Friction laws of the paper, eq. (4)-(8), and the surface presets.

A law gives, for a contact with normal force F_N, the sliding friction
magnitude at speed |v| > 0 and the static capacity at v = 0. The direction is
the balance solver's business (balance.py): at v = 0 the friction is the set
[-capacity, +capacity] (the sgn of eq. 5/6 read as the set [-1, 1], i.e. the
limit of the paper's arctan smoothing as its slope goes to infinity), which
the quasi-static solver can handle exactly because nothing is integrated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from snake_common.params import FrictionModel, lookup

from snake_common import friction_laws as laws
from snake_sim.errors import ConfigError

MODELS = laws.MODELS
WITH_STATIC = frozenset({FrictionModel.STICTION, FrictionModel.STRIBECK})  # eq. (4): mu_static


@dataclass(frozen=True)
class FrictionLaw:
    """A friction law (friction.* parameters): model and coefficients, checked."""

    model: str
    mu_coulomb: float
    mu_static: float
    mu_viscous: float  # s/m: F_v = mu_v F_N v (docs/design.md)
    stribeck_velocity: float  # m/s
    stribeck_exponent: float
    backward_scale: float = 1.0  # friction for v < 0 relative to v > 0; 1 = symmetric
    creep_width: float = 0.0  # m/s, w of the creep regime (docs/sim.md, "Creep"); 0 = off

    def __post_init__(self):
        if self.model not in MODELS:
            raise ConfigError(f"friction model {self.model!r} is not one of {', '.join(MODELS)}")
        for name in ("mu_coulomb", "mu_static", "mu_viscous", "backward_scale", "creep_width"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ConfigError(f"friction {name} must be finite and >= 0, got {value}")
        if self.model in WITH_STATIC and self.mu_static < self.mu_coulomb:
            raise ConfigError("friction mu_static must be >= mu_coulomb for stiction/stribeck")
        if self.model == FrictionModel.STRIBECK and not (
            self.stribeck_velocity > 0 and self.stribeck_exponent > 0
        ):
            raise ConfigError("stribeck_velocity and stribeck_exponent must be > 0")
        if self.creep_width > 0 and self.backward_scale != 1.0:
            # The creep term is a symmetric Huber spring per contact (coupled.py).
            raise ConfigError("a creep width needs a symmetric surface (backward_scale 1)")

    @property
    def params(self) -> dict:
        """The law's parameters by friction.* name, as snake_common.friction_laws takes them."""
        return {
            "mu_coulomb": self.mu_coulomb,
            "mu_static": self.mu_static,
            "mu_viscous": self.mu_viscous,
            "stribeck_velocity": self.stribeck_velocity,
            "stribeck_exponent": self.stribeck_exponent,
        }

    def static_coefficient(self) -> float:
        """mu at v = 0: eq. (4) for stiction/Stribeck, the Coulomb set of eq. (5) otherwise."""
        return self.mu_static if self.model in WITH_STATIC else self.mu_coulomb

    def sliding_coefficient(self, speed: np.ndarray) -> np.ndarray:
        """|F_f| / F_N while sliding at speed = |v| > 0 (eq. 5, 5+7, 4+5+7, 8), without
        the creep regime (the coupled step adds it as its own term)."""
        return laws.sliding(self.model, speed, self.params)

    def dry_coefficient(self, speed: np.ndarray) -> np.ndarray:
        """The rate-independent part of the sliding law: mu_c plus the Stribeck excess
        (the viscous part mu_v |v| enters the coupled step as a quadratic term)."""
        return laws.dry(self.model, speed, self.params)

    def creep_coefficient(self, velocity: np.ndarray) -> np.ndarray:
        """Signed g(v) with the creep regime: g_dry sat(v / w) + mu_v v (docs/sim.md)."""
        return laws.coefficient(self.model, velocity, self.params, creep_width=self.creep_width)

    @property
    def viscous_coefficient(self) -> float:
        """mu_v, s/m, of eq. (7) (0 for the Coulomb law)."""
        return laws.viscous(self.model, self.params)

    def force(self, velocity: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Friction force along x of sliding contacts (v != 0); 0 where v == 0."""
        velocity = np.asarray(velocity, dtype=float)
        scale = np.where(velocity < 0, self.backward_scale, 1.0)
        return -np.sign(velocity) * scale * self.sliding_coefficient(velocity) * normal


# ABS modules on a smooth pipe wall (PVC / acrylic). Values are typical handbook
# figures for a polymer pair, not fitted to any experiment of the paper:
#   dry: ABS on PVC, mu about 0.3-0.5 (Coulomb, eq. 5);
#   oil: boundary/mixed lubrication by a thin light-oil film, mu_c about 0.1,
#        plus a viscous part that adds about a third of mu_c at the actuator's
#        13 mm/s (eq. 5 + 7);
#   lubricant (grease): breakaway well above the sliding level, decaying over a
#        few mm/s (Stribeck, eq. 8, Gaussian exponent k = 2).
PRESETS: dict[str, FrictionLaw] = {
    "dry": FrictionLaw("coulomb", 0.40, 0.45, 0.0, 0.005, 2.0),
    "oil": FrictionLaw("viscous", 0.12, 0.14, 3.0, 0.005, 2.0),
    "lubricant": FrictionLaw("stribeck", 0.08, 0.20, 2.0, 0.004, 2.0),
}

_OVERRIDES = {
    "friction.mu_coulomb": "mu_coulomb",
    "friction.mu_static": "mu_static",
    "friction.mu_viscous": "mu_viscous",
    "friction.stribeck_velocity": "stribeck_velocity",
    "friction.stribeck_exponent": "stribeck_exponent",
    "friction.creep_width": "creep_width",
}


def law_from_params(values: dict, backward_scale: float = 1.0) -> FrictionLaw:
    """The pipe.surface preset, overridden by every friction.* value that is set."""
    surface = lookup(values, "pipe.surface")
    if surface not in PRESETS:
        raise ConfigError(f"pipe.surface {surface!r} is not one of {', '.join(PRESETS)}")
    changes: dict = {"backward_scale": float(backward_scale)}
    model = lookup(values, "friction.model") or ""
    if model:
        changes["model"] = model
    for name, field in _OVERRIDES.items():
        value = lookup(values, name)  # NaN: the preset's
        if value is not None and not math.isnan(float(value)):
            changes[field] = float(value)
    try:
        return replace(PRESETS[surface], **changes)
    except ConfigError as exc:
        raise ConfigError(f"friction for surface {surface!r}: {exc}") from None
