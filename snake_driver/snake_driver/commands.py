"""Joint commands in, module setpoints out: the limits every setpoint must pass.

A command names every joint exactly once (rev_1..rev_{N-1}, lin_1..lin_{N-1},
any order) with finite positions inside the joint limits and, if velocities
are given, speeds within the speed limits (snake_common.joint_commands, the
check the simulator makes too). Anything else is refused whole with a
CommandError and changes nothing. Setpoints are quantized so that the value a
module decodes is inside the limits too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from snake_common.joint_commands import JointBounds, Reason, check
from snake_common.params import from_table, joint_names

from snake_driver import protocol as p


class CommandError(ValueError):
    """A joint command or joint limits that are refused (names, lengths, NaN, limits).

    reason is the joint_commands.Reason of a refused command (None for limits
    the wire cannot carry).
    """

    def __init__(self, message: str, reason: Reason | None = None):
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class JointLimits:
    """The robot's joint limits (robot.* parameters) that commands are checked against."""

    module_count: int
    revolute_limit: float
    linear_stroke: float
    revolute_speed: float
    linear_speed: float

    @classmethod
    def from_params(cls, values: dict) -> JointLimits:
        """From the robot.* parameter values."""
        return from_table(cls, values, "robot.")

    @property
    def joints(self) -> int:
        """Joints of each kind (revolute, linear): N - 1."""
        return self.module_count - 1

    def names(self) -> list[str]:
        """The joint names, revolute block then linear block."""
        return joint_names(self.module_count)

    @property
    def bounds(self) -> JointBounds:
        """The limits as the shared validator's JointBounds."""
        return JointBounds(
            self.revolute_limit, self.linear_stroke, self.revolute_speed, self.linear_speed
        )

    def check_encodable(self) -> None:
        """The wire format must be able to carry every value inside these limits."""
        if self.revolute_limit > 0x7FFF * p.ANGLE:
            raise CommandError(f"revolute limit {self.revolute_limit} rad exceeds the wire range")
        if self.linear_stroke > 0xFFFF * p.POSITION:
            raise CommandError(f"linear stroke {self.linear_stroke} m exceeds the wire range")
        if self.revolute_speed > 0xFFFF * p.ANGULAR_SPEED:
            raise CommandError(f"revolute speed {self.revolute_speed} exceeds the wire range")
        if self.linear_speed > 0xFFFF * p.LINEAR_SPEED:
            raise CommandError(f"linear speed {self.linear_speed} exceeds the wire range")

    def clamp(self, revolute: Sequence[float], linear: Sequence[float]):
        """Measured positions pulled inside the limits (to hold them as setpoints)."""
        r = self.revolute_limit
        return (
            [min(max(q, -r), r) for q in revolute],
            [min(max(q, 0.0), self.linear_stroke) for q in linear],
        )


@dataclass(frozen=True)
class Target:
    """A checked joint command: revolute and linear setpoints."""

    revolute: tuple[float, ...]
    linear: tuple[float, ...]


def validate(
    names: Sequence[str],
    positions: Sequence[float],
    velocities: Sequence[float],
    limits: JointLimits,
) -> Target:
    """A Target from one command (snake_common.joint_commands.check), or CommandError."""
    verdict = check(names, positions, velocities, limits.names(), limits.bounds)
    if not verdict.accepted:
        raise CommandError(verdict.message, verdict.reason)
    return Target(verdict.revolute, verdict.linear)


def setpoints(target: Target, limits: JointLimits) -> list[p.Setpoint]:
    """One setpoint per module (the tail's carries no joint but feeds its watchdog).

    Positions and speeds go through quantize_within, so the decoded values a
    module sees are never outside the limits; the speed sent is the joint's
    speed limit (the module tracks the streamed positions up to it).
    """
    r, s = limits.revolute_limit, limits.linear_stroke
    rev_speed = p.quantize_within(
        limits.revolute_speed, p.ANGULAR_SPEED, 0.0, limits.revolute_speed, "speed"
    )
    lin_speed = p.quantize_within(
        limits.linear_speed, p.LINEAR_SPEED, 0.0, limits.linear_speed, "speed"
    )
    out = []
    for k in range(1, limits.module_count + 1):
        if k < limits.module_count:
            rev = p.quantize_within(target.revolute[k - 1], p.ANGLE, -r, r, f"rev_{k}") * p.ANGLE
            lin = (
                p.quantize_within(target.linear[k - 1], p.POSITION, 0.0, s, f"lin_{k}") * p.POSITION
            )
            out.append(
                p.Setpoint(k, rev, rev_speed * p.ANGULAR_SPEED, lin, lin_speed * p.LINEAR_SPEED)
            )
        else:
            out.append(p.Setpoint(k))
    return out
