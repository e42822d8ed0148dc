"""Parameters only the gait uses (docs/design.md's shared table is snake_common.params).

The same ParamSpec table serves the core (GaitSettings.from_params) and the
gait_planner node (declared with descriptors through snake_common.ros_params).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from snake_common.params import SHARED, ParamSpec, resolve

from snake_gait.curves import CurveShape

PLAN_SPECS = (
    ParamSpec(
        "gait.middle_modules",
        0,
        "n, modules between the rear and the front anchor; 0 = N - 2 f",
        min=0,
        max=62,
        integer=True,
    ),
    ParamSpec(
        "gait.anchor_preload",
        0.08,
        "extra tilt of a pressing anchor's curve modules (all but the first), so they press",
        "rad",
        min=0.0,
        max=0.5,
    ),
    ParamSpec(
        "gait.release_clearance",
        0.03,
        "tilt taken from a released anchor's curve modules (all but the first): lift-off",
        "rad",
        min=0.0,
        max=0.5,
    ),
    ParamSpec(
        "gait.speed_scale",
        1.0,
        "fraction of robot.revolute_speed / robot.linear_speed the trajectories may use",
        min=0.01,
        max=1.0,
    ),
    ParamSpec("gait.min_phase_s", 0.2, "shortest phase duration", "s", min=0.01, max=600.0),
    # The anchoring curves' own parameters (eq. 9-12; sources and defaults in docs/gait.md)
    ParamSpec(
        "gait.curve.triangular_terms",
        4,
        "Fourier terms kept of the triangular curve, eq. (9); w = pi/P from the module length",
        min=1,
        max=50,
        integer=True,
    ),
    ParamSpec(
        "gait.curve.cycloid_ratio",
        1.0,
        "d / r of the cycloid, eq. (11), amplitude d = D/2: 1 is eq. (10) (r = D/2), "
        "< 1 shortens, > 1 expands",
        min=0.05,
        max=1.5,
    ),
    ParamSpec(
        "gait.curve.gaussian_shift",
        0.12,
        "b of the Gaussian, eq. (12): where along the anchor it reaches the far wall",
        "m",
        min=0.01,
        max=1.0,
    ),
    ParamSpec(
        "gait.curve.gaussian_spread",
        0.035,
        "c of the Gaussian, eq. (12): its width, which sets the angle at the far wall",
        "m",
        min=0.002,
        max=1.0,
    ),
)

NODE_SPECS = (
    ParamSpec(
        "gait.closed_loop",
        True,
        "start a phase only when joint_states has reached the previous phase's end",
    ),
    ParamSpec(
        "gait.phase_tolerance_rad",
        0.03,
        "closed loop: revolute joints count as arrived within this",
        "rad",
        min=1e-4,
        max=0.5,
    ),
    ParamSpec(
        "gait.phase_tolerance_m",
        0.002,
        "closed loop: linear joints count as arrived within this",
        "m",
        min=1e-5,
        max=0.05,
    ),
    ParamSpec(
        "gait.phase_timeout_s",
        10.0,
        "closed loop: abort when the joints have not arrived this long after a phase's end",
        "s",
        min=0.1,
        max=600.0,
    ),
)

ALL_SPECS = PLAN_SPECS + NODE_SPECS


@dataclass(frozen=True)
class GaitSettings:
    """Gait choices that are not geometry (pattern, curve, preload, timing)."""

    pattern: str = "concertina"
    anchor_curve: str = "triangular"
    anchor_preload: float = 0.08
    release_clearance: float = 0.03
    speed_scale: float = 1.0
    min_phase_s: float = 0.2
    curve: CurveShape = field(default_factory=CurveShape)

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> GaitSettings:
        """From a dict holding gait.pattern, gait.anchor_curve and (optionally) PLAN_SPECS."""
        get = {spec.name: spec.coerce(values.get(spec.name, spec.default)) for spec in PLAN_SPECS}
        return cls(
            pattern=str(values.get("gait.pattern", "concertina")),
            anchor_curve=str(values.get("gait.anchor_curve", "triangular")),
            anchor_preload=float(get["gait.anchor_preload"]),
            release_clearance=float(get["gait.release_clearance"]),
            speed_scale=float(get["gait.speed_scale"]),
            min_phase_s=float(get["gait.min_phase_s"]),
            curve=CurveShape(
                triangular_terms=int(get["gait.curve.triangular_terms"]),
                cycloid_ratio=float(get["gait.curve.cycloid_ratio"]),
                gaussian_shift=float(get["gait.curve.gaussian_shift"]),
                gaussian_spread=float(get["gait.curve.gaussian_spread"]),
            ),
        )


def resolve_gait(overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """snake_common.params.resolve over the shared table plus the gait's own names."""
    return resolve(overrides or {}, SHARED + ALL_SPECS)
