"""The parameters every snake node and tool agrees on (DESIGN.md), as pure data.

One table serves the rclpy nodes (descriptors, ranges, validation), the
command-line tools (`--param name:=value`) and the cores (typed configs), so a
name means the same everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

PRESET = float("nan")  # a friction.* value of NaN means "take it from pipe.surface"


KIND_WORDS = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}


class ParameterError(ValueError):
    """A parameter value that is out of range, of the wrong type or unknown."""


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: Any
    description: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    integer: bool = False

    @property
    def kind(self) -> type:
        if self.choices is not None or isinstance(self.default, str):
            return str
        if isinstance(self.default, bool):
            return bool
        return int if self.integer else float

    def coerce(self, value: Any) -> Any:
        """Return value as this parameter's type, or raise ParameterError naming it."""
        kind = self.kind
        try:
            if kind is bool:
                if isinstance(value, str):
                    if value.lower() not in ("true", "false"):
                        raise ValueError(value)
                    value = value.lower() == "true"
                value = bool(value)
            elif kind is int:
                if isinstance(value, float) and not value.is_integer():
                    raise ValueError(value)
                value = int(value)
            elif kind is float:
                if isinstance(value, bool):
                    raise ValueError(value)
                value = float(value)
            else:
                value = str(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{self.name}: {value!r} is not {KIND_WORDS[kind]}") from None
        self.check(value)
        return value

    def check(self, value: Any) -> None:
        if self.choices is not None and value not in self.choices:
            raise ParameterError(f"{self.name}: {value!r} is not one of {', '.join(self.choices)}")
        if isinstance(value, float) and math.isnan(value):
            if not (isinstance(self.default, float) and math.isnan(self.default)):
                raise ParameterError(f"{self.name}: NaN is not allowed")
            return
        if isinstance(value, float) and math.isinf(value):
            raise ParameterError(f"{self.name}: {value} is not finite")
        if self.min is not None and value < self.min:
            raise ParameterError(f"{self.name}: {value} is below the minimum {self.min}")
        if self.max is not None and value > self.max:
            raise ParameterError(f"{self.name}: {value} is above the maximum {self.max}")


def _p(name, default, description, unit="", **kw) -> ParamSpec:
    return ParamSpec(name, default, description, unit, **kw)


ROBOT = (
    _p("robot.module_count", 8, "N, number of modules", min=3, max=64, integer=True),
    _p("robot.module_length", 0.13, "L, module length", "m", min=0.01, max=1.0),
    _p("robot.module_width", 0.08, "w, module width", "m", min=0.005, max=1.0),
    _p("robot.module_height", 0.047, "h, module height", "m", min=0.001, max=1.0),
    _p("robot.module_mass", 0.271, "mass of one module", "kg", min=0.001, max=50.0),
    _p("robot.linear_stroke", 0.05, "stroke of a linear joint", "m", min=0.0, max=0.5),
    _p(
        "robot.revolute_limit", 1.5708, "|q| limit of a revolute joint", "rad", min=0.01, max=3.1416
    ),
    _p("robot.revolute_speed", 1.0472, "revolute speed at 6 V", "rad/s", min=0.001, max=100.0),
    _p("robot.linear_speed", 0.013, "linear joint speed", "m/s", min=0.0001, max=10.0),
    _p(
        "robot.servo_torque",
        0.939,
        "revolute servo stall torque at 6 V",
        "N m",
        min=0.0,
        max=1000.0,
    ),
    _p("robot.linear_force", 42.0, "linear actuator maximum force", "N", min=0.0, max=10000.0),
    _p("supply_voltage", 8.0, "servo supply voltage", "V", min=0.0, max=24.0),
    _p(
        "linear_supply_voltage",
        6.0,
        "linear actuator supply voltage (its own supply, rated 6 V)",
        "V",
        min=0.0,
        max=24.0,
    ),
)
PIPE = (
    _p("pipe.shape", "rectangular", "pipe cross-section", choices=("rectangular", "circular")),
    _p(
        "pipe.diameter",
        0.12,
        "d, pipe width (rectangular) or diameter (circular)",
        "m",
        min=0.01,
        max=10.0,
    ),
    _p("pipe.slope_deg", 0.0, "pipe axis above horizontal", "deg", min=-90.0, max=90.0),
    _p(
        "pipe.surface",
        "dry",
        "surface preset for the friction.* defaults",
        choices=("dry", "oil", "lubricant"),
    ),
)
FRICTION_MODELS = ("coulomb", "viscous", "stiction", "stribeck")
FRICTION = (
    _p(
        "friction.model",
        "",
        "friction law; empty = the surface preset's",
        choices=("", *FRICTION_MODELS),
    ),
    _p("friction.mu_coulomb", PRESET, "mu_c, F_c = mu_c F_N; NaN = preset", min=0.0, max=10.0),
    _p("friction.mu_static", PRESET, "mu_s, F_s = mu_s F_N; NaN = preset", min=0.0, max=10.0),
    _p(
        "friction.mu_viscous",
        PRESET,
        "mu_v, F_v = mu_v F_N v; NaN = preset",
        "s/m",
        min=0.0,
        max=1000.0,
    ),
    _p(
        "friction.stribeck_velocity",
        PRESET,
        "v_s of eq. (8); NaN = preset",
        "m/s",
        min=1e-6,
        max=10.0,
    ),
    _p("friction.stribeck_exponent", PRESET, "k of eq. (8); NaN = preset", min=0.1, max=10.0),
)
GAIT = (
    _p(
        "gait.pattern",
        "concertina",
        "gait pattern",
        choices=("concertina", "rectilinear", "anchor_test"),
    ),
    _p(
        "gait.anchor_curve",
        "triangular",
        "anchoring curve",
        choices=("triangular", "cycloid", "gaussian"),
    ),
    _p("gait.anchor_modules", 3, "f, anchoring modules", min=1, max=31, integer=True),
    _p(
        "gait.linear_protrusion",
        0.05,
        "l, linear protrusion (<= robot.linear_stroke)",
        "m",
        min=0.0,
        max=0.5,
    ),
    _p("gait.rate_hz", 100.0, "command stream rate", "Hz", min=1.0, max=2000.0),
)

SHARED = ROBOT + PIPE + FRICTION + GAIT
BY_NAME = {spec.name: spec for spec in SHARED}


def defaults(specs: Iterable[ParamSpec] = SHARED) -> dict[str, Any]:
    return {spec.name: spec.default for spec in specs}


def resolve(overrides: Mapping[str, Any], specs: Iterable[ParamSpec] = SHARED) -> dict[str, Any]:
    """Defaults updated with validated overrides; an unknown name is an error."""
    table = {spec.name: spec for spec in specs}
    values = {name: spec.default for name, spec in table.items()}
    for name, value in overrides.items():
        if name not in table:
            raise ParameterError(f"unknown parameter {name!r}")
        values[name] = table[name].coerce(value)
    return values


def parse_assignment(text: str) -> tuple[str, str]:
    """Split the `name:=value` form of `--param` (as ros2 run's -p takes it)."""
    name, sep, value = text.partition(":=")
    if not sep or not name:
        raise ParameterError(f"expected NAME:=VALUE, got {text!r}")
    return name.strip(), value.strip()


def joint_names(module_count: int) -> list[str]:
    """rev_1..rev_{N-1} then lin_1..lin_{N-1}: the order of q in DESIGN.md."""
    joints = range(1, module_count)
    return [f"rev_{i}" for i in joints] + [f"lin_{i}" for i in joints]
