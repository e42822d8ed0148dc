"""Servo dynamics of one module for the emulator: rate-limited position tracking.

Stand-in for the simulator's actuator model (snake_sim) until that lands; the
limits are the same robot.* parameters. Each joint moves toward its setpoint
with a proportional law saturated at the joint's speed, the lower of the
commanded speed limit and the actuator's speed at the present supply voltage:

    v = clip(k (q_sp - q), -v_max, v_max),   v_max = min(v_cmd, v_rated min(1, U / 6 V))

The servo's stall torque scales with supply voltage, tau_max = tau_rated U / 6 V;
a load torque (or force) above it stalls the joint and raises OVERLOAD. The
current is logic + moving + holding parts, each proportional to what drives it.
"""

from __future__ import annotations

from dataclasses import dataclass

RATED_VOLTAGE = 6.0  # V, the voltage of the HS-645MG / L12 data-sheet figures
UNDERVOLTAGE = 3.5  # V, below it the servos do not run (the paper used 4 V and 8 V)
GAIN = 20.0  # 1/s, position loop gain of the module firmware
LOGIC_CURRENT = 0.03  # A, ATmega16, RS422 transceivers, sensor
REVOLUTE_RUN_CURRENT = 0.35  # A at rated speed, no load (HS-645MG running current)
REVOLUTE_STALL_CURRENT = 2.5  # A at stall torque
LINEAR_RUN_CURRENT = 0.2  # A at rated speed, no load (Firgelli L12)
LINEAR_STALL_CURRENT = 0.46  # A at maximum force
MOVING_TOLERANCE = (1e-3, 1e-5)  # rad, m: a joint closer than this to its setpoint is at rest


@dataclass(frozen=True)
class ActuatorLimits:
    revolute_limit: float = 1.5708  # rad, |q| <= this
    linear_stroke: float = 0.05  # m, 0 <= q <= this
    revolute_speed: float = 1.0472  # rad/s at 6 V
    linear_speed: float = 0.013  # m/s
    servo_torque: float = 0.939  # N m at 6 V
    linear_force: float = 42.0  # N

    @classmethod
    def from_params(cls, values: dict) -> ActuatorLimits:
        return cls(
            revolute_limit=values["robot.revolute_limit"],
            linear_stroke=values["robot.linear_stroke"],
            revolute_speed=values["robot.revolute_speed"],
            linear_speed=values["robot.linear_speed"],
            servo_torque=values["robot.servo_torque"],
            linear_force=values["robot.linear_force"],
        )

    def revolute_speed_at(self, voltage: float) -> float:
        return self.revolute_speed * min(1.0, max(voltage, 0.0) / RATED_VOLTAGE)

    def linear_speed_at(self, voltage: float) -> float:
        return self.linear_speed * min(1.0, max(voltage, 0.0) / RATED_VOLTAGE)

    def stall_torque_at(self, voltage: float) -> float:
        return self.servo_torque * max(voltage, 0.0) / RATED_VOLTAGE

    def max_force_at(self, voltage: float) -> float:
        return self.linear_force * min(1.0, max(voltage, 0.0) / RATED_VOLTAGE)


def _track(q: float, target: float, speed: float, dt: float) -> tuple[float, float]:
    velocity = max(-speed, min(speed, GAIN * (target - q)))
    step = velocity * dt
    # The saturated P-law never overshoots in one step when GAIN dt <= 1.
    if abs(step) > abs(target - q):
        step = target - q
    return q + step, velocity


@dataclass
class ModuleServos:
    """The revolute and linear actuator of one module."""

    limits: ActuatorLimits
    revolute: float = 0.0
    linear: float = 0.0
    revolute_setpoint: float = 0.0
    linear_setpoint: float = 0.0
    revolute_speed_cmd: float = 0.0  # 0 = the rated speed
    linear_speed_cmd: float = 0.0
    load_torque: float = 0.0  # N m against the revolute joint
    load_force: float = 0.0  # N against the linear joint
    revolute_velocity: float = 0.0
    linear_velocity: float = 0.0
    overload: bool = False

    def step(self, dt: float, torque_on: bool, voltage: float) -> None:
        self.revolute_velocity = self.linear_velocity = 0.0
        self.overload = False
        if not torque_on or voltage < UNDERVOLTAGE or dt <= 0.0:
            return
        lim = self.limits
        rev_speed = lim.revolute_speed_at(voltage)
        lin_speed = lim.linear_speed_at(voltage)
        if self.revolute_speed_cmd > 0.0:
            rev_speed = min(rev_speed, self.revolute_speed_cmd)
        if self.linear_speed_cmd > 0.0:
            lin_speed = min(lin_speed, self.linear_speed_cmd)
        stalled_rev = abs(self.load_torque) > lim.stall_torque_at(voltage)
        stalled_lin = abs(self.load_force) > lim.max_force_at(voltage)
        self.overload = stalled_rev or stalled_lin
        # Integrate in sub-steps so the P-law stays stable at any emulator tick.
        steps = max(1, int(dt * GAIN / 0.5) + 1)
        h = dt / steps
        for _ in range(steps):
            if not stalled_rev:
                self.revolute, self.revolute_velocity = _track(
                    self.revolute, self.revolute_setpoint, rev_speed, h
                )
            if not stalled_lin:
                self.linear, self.linear_velocity = _track(
                    self.linear, self.linear_setpoint, lin_speed, h
                )

    def moving(self) -> bool:
        return (
            abs(self.revolute_setpoint - self.revolute) > MOVING_TOLERANCE[0]
            or abs(self.linear_setpoint - self.linear) > MOVING_TOLERANCE[1]
        )

    def current(self, torque_on: bool, voltage: float) -> float:
        if not torque_on or voltage < UNDERVOLTAGE:
            return LOGIC_CURRENT
        lim = self.limits
        scale = voltage / RATED_VOLTAGE
        rev_load = min(1.0, abs(self.load_torque) / max(lim.stall_torque_at(voltage), 1e-9))
        lin_load = min(1.0, abs(self.load_force) / max(lim.max_force_at(voltage), 1e-9))
        return (
            LOGIC_CURRENT
            + REVOLUTE_RUN_CURRENT * scale * abs(self.revolute_velocity) / lim.revolute_speed
            + REVOLUTE_STALL_CURRENT * scale * rev_load
            + LINEAR_RUN_CURRENT * scale * abs(self.linear_velocity) / lim.linear_speed
            + LINEAR_STALL_CURRENT * scale * lin_load
        )
