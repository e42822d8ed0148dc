"""The parameters every snake node and tool agrees on (docs/design.md), as pure data.

One table serves the rclpy nodes (descriptors, ranges, validation), the
command-line tools (`--param name:=value`) and the cores (typed configs), so a
name means the same everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, is_dataclass
from enum import StrEnum
from typing import Any

PRESET = float("nan")  # a friction.* value of NaN means "take it from pipe.surface"


KIND_WORDS = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}


class PipeShape(StrEnum):
    """pipe.shape: the pipe's cross-section."""

    RECTANGULAR = "rectangular"
    CIRCULAR = "circular"


class Surface(StrEnum):
    """The surfaces of the paper's friction experiment (each a friction.* preset)."""

    DRY = "dry"
    OIL = "oil"
    LUBRICANT = "lubricant"


class FrictionModel(StrEnum):
    """The friction laws of docs/paper.md: (5), (5)+(7), (4)+(5)+(7), (8)."""

    COULOMB = "coulomb"
    VISCOUS = "viscous"
    STICTION = "stiction"
    STRIBECK = "stribeck"


class GaitPattern(StrEnum):
    """gait.pattern: the gaits of docs/gait.md."""

    CONCERTINA = "concertina"
    RECTILINEAR = "rectilinear"
    ANCHOR_TEST = "anchor_test"  # rear anchor held while the front pushes (docs/gait.md)


class AnchorCurve(StrEnum):
    """The anchoring curves (9), (10)/(11) and (12)."""

    TRIANGULAR = "triangular"
    CYCLOID = "cycloid"
    GAUSSIAN = "gaussian"


def names(closed: type[StrEnum]) -> tuple[str, ...]:
    """The values of a closed set, as a ParamSpec's choices (plain strings for ROS)."""
    return tuple(member.value for member in closed)


class ParameterError(ValueError):
    """A parameter value that is out of range, of the wrong type or unknown."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default, description, unit, and its range or choices."""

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
        """The Python type of the parameter's values (str, bool, int or float)."""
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
        """ParameterError if value is not one of the choices or out of the range."""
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
    _p("pipe.shape", PipeShape.RECTANGULAR.value, "pipe cross-section", choices=names(PipeShape)),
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
        Surface.DRY.value,
        "surface preset for the friction.* defaults",
        choices=names(Surface),
    ),
)
FRICTION_MODELS = names(FrictionModel)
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
    # The creep regime (docs/sim.md, "Creep"): measured by the friction experiment's
    # creep test (docs/experiments.md), 0 = exact Coulomb sticking. Up to the L12's
    # 13 mm/s: a wider ramp would make every speed of the actuator a creep.
    _p(
        "friction.creep_width",
        PRESET,
        "w, creep width: friction ramps as sat(v / w); 0 = off; NaN = preset",
        "m/s",
        min=0.0,
        max=0.013,
    ),
)
GAIT = (
    _p("gait.pattern", GaitPattern.CONCERTINA.value, "gait pattern", choices=names(GaitPattern)),
    _p(
        "gait.anchor_curve",
        AnchorCurve.TRIANGULAR.value,
        "anchoring curve",
        choices=names(AnchorCurve),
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
    """Each parameter's default, by name."""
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


def lookup(values: Mapping[str, Any], name: str, specs: Iterable[ParamSpec] = SHARED) -> Any:
    """values[name], or the table's default where values (a partial set) lacks it.

    The one way to read a parameter that may be absent, so that no fallback
    restates a default (tests/test_restated_defaults.py looks for them).
    """
    if name in values:
        return values[name]
    return table_default(specs, name)


def table_default(specs: Iterable[ParamSpec], name: str) -> Any:
    """The default of `name` in specs: a config dataclass's field default comes from here."""
    for spec in specs:
        if spec.name == name:
            return spec.default
    raise KeyError(f"no parameter {name!r} in the table")


def parameter_of(field_name: str, prefix: str, renamed: Mapping[str, str] | None = None) -> str:
    """The parameter a config field stands for: `prefix + field`, or its entry in renamed."""
    return (renamed or {}).get(field_name, prefix + field_name)


def check_fields(
    config: Any,
    prefix: str,
    specs: Iterable[ParamSpec],
    renamed: Mapping[str, str] | None = None,
) -> None:
    """Check every field f of a config dataclass as the parameter `prefix + f` of specs.

    A config then holds only values its node would accept (the ranges and
    choices are the table's); ParameterError names the parameter otherwise.
    renamed maps the fields whose parameter has another name; a field that holds
    a config dataclass itself is that config's to check.
    """
    table = {spec.name: spec for spec in specs}
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            continue
        name = parameter_of(f.name, prefix, renamed)
        spec = table.get(name)
        if spec is None:
            raise ParameterError(f"{type(config).__name__}.{f.name}: no {name} in the table")
        spec.check(value)


def from_table(
    cls, values: Mapping[str, Any], prefix: str, renamed: Mapping[str, str] | None = None
):
    """A dataclass whose every field f is the value of the parameter `prefix + f`."""
    return cls(**{f.name: values[parameter_of(f.name, prefix, renamed)] for f in fields(cls)})


def parse_assignment(text: str) -> tuple[str, str]:
    """Split the `name:=value` form of `--param` (as ros2 run's -p takes it)."""
    name, sep, value = text.partition(":=")
    if not sep or not name:
        raise ParameterError(f"expected NAME:=VALUE, got {text!r}")
    return name.strip(), value.strip()


def joint_names(module_count: int) -> list[str]:
    """rev_1..rev_{N-1} then lin_1..lin_{N-1}: the order of q in docs/design.md."""
    joints = range(1, module_count)
    return [f"rev_{i}" for i in joints] + [f"lin_{i}" for i in joints]


def split_joints(q):
    """(revolute, linear): the two blocks of a joint vector in joint_names order.

    Works on lists, tuples and numpy arrays (the last axis is the joint axis).
    """
    array = hasattr(q, "shape")
    size = q.shape[-1] if array else len(q)
    if size % 2:
        raise ValueError(f"a joint vector has two blocks of N-1, got {size} values")
    half = size // 2
    if array:
        return q[..., :half], q[..., half:]
    return q[:half], q[half:]


def join_joints(revolute: Iterable[float], linear: Iterable[float]) -> list[float]:
    """One joint vector in joint_names order from its revolute and linear blocks."""
    revolute, linear = list(revolute), list(linear)
    if len(revolute) != len(linear):
        raise ValueError(f"{len(revolute)} revolute but {len(linear)} linear joints")
    return revolute + linear
