"""Robot-in-pipe geometry and the paper's travel-distance model, eq. (1)-(3).

Symbols keep the paper's names: d pipe width, w module width, D = d - w the
width the module centrelines can use (eq. 3), L module length, l linear
protrusion, f anchoring modules, m robot modules, n modules between the rear
and the front anchor.

    (1)  delta = 2 L {1 - cos[asin(D / L)]} + 2 l
    (2)  delta = L cos[asin(D / L)] (2 f - m) + n (L + l)
    (3)  d = D + w

The functions take plain numbers (so the simulator and the analysis can use
them without a plan); Geometry bundles the values of one robot in one pipe,
built from the docs/design.md parameter dict (snake_common.params.resolve output).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from snake_common.params import SHARED, PipeShape, lookup, table_default
from snake_common.pipe_geometry import lateral_clearance

from snake_gait.errors import GeometryError
from snake_gait.params import PLAN_SPECS

# V: robot.revolute_speed (HS-645MG) and robot.linear_speed (L12) are rated at 6 V
RATED_VOLTAGE = 6.0


def effective_width(pipe_width: float, module_width: float) -> float:
    """D = d - w (eq. 3): the lateral room for the module centrelines."""
    return float(pipe_width) - float(module_width)


def spanning_tilt(width: float, module_length: float) -> float:
    """asin(D / L): the tilt at which one module of length L spans the width D."""
    _check_spannable(width, module_length)
    return math.asin(width / module_length)


def predicted_cycle_distance_eq1(module_length: float, width: float, protrusion: float) -> float:
    """Eq. (1): delta = 2 L (1 - cos asin(D/L)) + 2 l, the paper's robot (f = 3, m = 8, n = 2)."""
    _check_spannable(width, module_length)
    _check_nonnegative("l (linear protrusion)", protrusion)
    tilt = math.asin(width / module_length)
    return 2.0 * module_length * (1.0 - math.cos(tilt)) + 2.0 * protrusion


def predicted_cycle_distance_eq2(
    module_length: float,
    width: float,
    protrusion: float,
    anchor_modules: int,
    module_count: int,
    middle_modules: int,
) -> float:
    """Eq. (2): delta = L cos(asin(D/L)) (2 f - m) + n (L + l).

    For m = 2 f + n it reduces to n (L (1 - cos asin(D/L)) + l), which is eq. (1)
    for f = 3, m = 8, n = 2. Geometry that cannot form the pattern (m < 2 f + n)
    raises GeometryError.
    """
    _check_spannable(width, module_length)
    _check_nonnegative("l (linear protrusion)", protrusion)
    f, m, n = int(anchor_modules), int(module_count), int(middle_modules)
    if f < 1 or n < 1:
        raise GeometryError(f"f = {f} and n = {n} must both be at least 1")
    if m < 2 * f + n:
        raise GeometryError(
            f"m = {m} modules are too few for f = {f} anchoring modules at each end "
            f"and n = {n} between them (2 f + n = {2 * f + n})"
        )
    tilt = math.asin(width / module_length)
    return module_length * math.cos(tilt) * (2 * f - m) + n * (module_length + protrusion)


def _check_spannable(width: float, module_length: float) -> None:
    if not (math.isfinite(width) and math.isfinite(module_length)):
        raise GeometryError(f"D = {width} m and L = {module_length} m must be finite")
    if width <= 0.0:
        raise GeometryError(
            f"D = d - w = {width:.6g} m <= 0: the module is as wide as the pipe or wider"
        )
    if width >= module_length:
        raise GeometryError(
            f"D = {width:.6g} m >= L = {module_length:.6g} m: one module cannot span the "
            "pipe, asin(D/L) is undefined"
        )


def _check_nonnegative(name: str, value: float) -> None:
    if not math.isfinite(value) or value < 0.0:
        raise GeometryError(f"{name} = {value} must be finite and >= 0")


@dataclass(frozen=True)
class Geometry:
    """One robot in one pipe: every length and limit the gaits are computed from.

    middle_modules is n; when built from parameters with gait.middle_modules = 0
    (the default) it is N - 2 f rounded down to an even number, so that (for
    even N) m = 2 f + n and eq. (2) reduces to the per-module gain the
    concertina pattern produces.
    """

    module_count: int  # N = m
    module_length: float  # L, m
    module_width: float  # w, m
    pipe_width: float  # d, m
    linear_stroke: float  # m
    revolute_limit: float  # rad
    revolute_speed: float  # rad/s
    linear_speed: float  # m/s
    anchor_modules: int  # f
    middle_modules: int  # n
    linear_protrusion: float  # l, m
    pipe_shape: str = table_default(SHARED, "pipe.shape")  # a PipeShape value
    module_height: float = table_default(SHARED, "robot.module_height")  # h, m (circular side)
    supply_voltage: float = RATED_VOLTAGE  # V, the servos' supply
    linear_supply_voltage: float = RATED_VOLTAGE  # V, the linear actuators' supply

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> Geometry:
        """Build from the docs/design.md parameter dict (plus the optional gait.middle_modules)."""
        n_modules = int(values["robot.module_count"])
        f = int(values["gait.anchor_modules"])
        n = int(lookup(values, "gait.middle_modules", PLAN_SPECS) or 0)
        if n == 0:
            # the largest even n that fits: an odd N leaves one module as a passive extra
            n = n_modules - 2 * f
            n -= n % 2
        return cls(
            module_count=n_modules,
            module_length=float(values["robot.module_length"]),
            module_width=float(values["robot.module_width"]),
            pipe_width=float(values["pipe.diameter"]),
            linear_stroke=float(values["robot.linear_stroke"]),
            revolute_limit=float(values["robot.revolute_limit"]),
            revolute_speed=float(values["robot.revolute_speed"]),
            linear_speed=float(values["robot.linear_speed"]),
            anchor_modules=f,
            middle_modules=n,
            linear_protrusion=float(values["gait.linear_protrusion"]),
            pipe_shape=PipeShape(lookup(values, "pipe.shape")),
            module_height=float(lookup(values, "robot.module_height")),
            supply_voltage=float(lookup(values, "supply_voltage")),
            linear_supply_voltage=float(lookup(values, "linear_supply_voltage")),
        )

    def joint_speeds(self) -> tuple[float, float]:
        """(revolute rad/s, linear m/s) no-load speeds at the supplies: a DC motor's
        no-load speed is proportional to its voltage, omega_max(V) = revolute_speed
        V / 6 V and v_max(V) = linear_speed V_lin / 6 V (both rated at 6 V; the
        simulator's actuators use the same model, docs/gait.md)."""
        for name, volts in (
            ("supply_voltage", self.supply_voltage),
            ("linear_supply_voltage", self.linear_supply_voltage),
        ):
            if not volts > 0.0:
                raise GeometryError(f"{name} = {volts:g} V: the actuators cannot move")
        return (
            self.revolute_speed * self.supply_voltage / RATED_VOLTAGE,
            self.linear_speed * self.linear_supply_voltage / RATED_VOLTAGE,
        )

    @property
    def joint_count(self) -> int:
        """Joints of each kind: N - 1."""
        return self.module_count - 1

    def effective_width(self) -> float:
        """D: the pipe's lateral clearance for the centrelines (d - w, eq. 3, in a
        rectangular pipe; the chord at the side contact in a tube), from the one
        function that the simulator and the analyses use as well."""
        return lateral_clearance(
            self.pipe_shape, self.pipe_width, self.module_width, self.module_height
        )

    def tilt(self) -> float:
        """asin(D/L), the tilt of a middle module spanning the pipe."""
        return spanning_tilt(self.effective_width(), self.module_length)

    def predicted_cycle_distance_eq1(self) -> float:
        """Eq. (1)'s advance per cycle for this geometry."""
        return predicted_cycle_distance_eq1(
            self.module_length, self.effective_width(), self.linear_protrusion
        )

    def predicted_cycle_distance_eq2(self, module_count: int | None = None) -> float:
        """Eq. (2) with m = module_count (default: N, the whole robot)."""
        return predicted_cycle_distance_eq2(
            self.module_length,
            self.effective_width(),
            self.linear_protrusion,
            self.anchor_modules,
            self.module_count if module_count is None else module_count,
            self.middle_modules,
        )

    def _clearance_words(self, width: float) -> str:
        if self.pipe_shape == PipeShape.RECTANGULAR:
            return f"D = d - w = {self.pipe_width:.6g} - {self.module_width:.6g} = {width:.6g} m"
        return (
            f"D = {width:.6g} m (w = {self.module_width:.6g} m, h = {self.module_height:.6g} m "
            f"in a {self.pipe_shape} pipe of d = {self.pipe_width:.6g} m)"
        )

    def check_fits_pipe(self) -> None:
        """The robot lies in the pipe and the protrusion is within the stroke."""
        width = self.effective_width()
        if width <= 0.0:
            raise GeometryError(
                f"{self._clearance_words(width)} <= 0: the modules do not fit into the pipe"
            )
        if self.linear_protrusion > self.linear_stroke + 1e-12:
            raise GeometryError(
                f"l = {self.linear_protrusion:.6g} m is beyond the linear stroke "
                f"{self.linear_stroke:.6g} m"
            )
        if self.linear_protrusion < 0.0:
            raise GeometryError(f"l = {self.linear_protrusion:.6g} m must be >= 0")

    def check_can_anchor(self) -> None:
        """Reject geometry the concertina pattern cannot anchor in, naming the values."""
        self.check_fits_pipe()
        width = self.effective_width()
        if width >= self.module_length:
            raise GeometryError(
                f"{self._clearance_words(width)} >= L = {self.module_length:.6g} m: a module "
                "cannot span the pipe, so the middle modules cannot tilt across it"
            )
        f, n, m = self.anchor_modules, self.middle_modules, self.module_count
        if f < 2:
            raise GeometryError(
                f"f = {f}: an anchor needs at least 2 modules (a foot on the wall and one "
                "module reaching the opposite wall)"
            )
        if n < 2 or n % 2:
            raise GeometryError(
                f"n = {n} middle modules: the pattern needs an even n >= 2, so that both "
                "anchors sit on the same wall when the middle modules are tilted"
            )
        if m < 2 * f + n:
            raise GeometryError(
                f"N = {m} modules are too few for 2 f + n = 2*{f} + {n} = {2 * f + n}"
            )
        middle_joint = 2.0 * self.tilt()
        if middle_joint > self.revolute_limit:
            raise GeometryError(
                f"D/L = {width / self.module_length:.4g}: tilted middle modules need joint "
                f"angles of 2 asin(D/L) = {middle_joint:.4g} rad, beyond "
                f"robot.revolute_limit = {self.revolute_limit:.4g} rad"
            )
