"""Servo dynamics of one module for the emulator: rate-limited position tracking.

Speed and torque limits and currents come from the simulator's actuator model
(snake_sim.actuators: stall torque and no-load speed proportional to the
supply voltage, currents proportional to torque and speed), so the emulated
modules and kinematic_sim agree. Each joint moves toward its setpoint with a
proportional law saturated at the lower of the commanded speed limit and the
actuator's speed at the present voltage:

    v = clip(k (q_sp - q), -v_max, v_max),   v_max = min(v_cmd, omega_max(U))

A load torque (or force) above the stall torque at U stalls the joint and
raises OVERLOAD.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from snake_common.params import SHARED, check_fields, from_table, table_default
from snake_sim.settings import SIM

from snake_sim import actuators

UNDERVOLTAGE = actuators.SERVO_MIN_VOLTAGE  # status flag, as the simulator raises it
BROWNOUT = 3.5  # V, below it the servos do not run at all (the paper drove them at 4 V)
LINEAR_RATED_VOLTAGE = table_default(SIM, "sim.linear_rated_voltage")  # as the simulator's
GAIN = 20.0  # 1/s, position loop gain of the module firmware
MOVING_TOLERANCE = (1e-3, 1e-5)  # rad, m: a joint closer than this to its setpoint is at rest


def _robot(name: str):
    return table_default(SHARED, "robot." + name)


@dataclass(frozen=True)
class ActuatorLimits:
    """The robot.* limits of the emulated modules: defaults and ranges are the table's."""

    revolute_limit: float = _robot("revolute_limit")  # rad, |q| <= this
    linear_stroke: float = _robot("linear_stroke")  # m, 0 <= q <= this
    revolute_speed: float = _robot("revolute_speed")  # rad/s at 6 V
    linear_speed: float = _robot("linear_speed")  # m/s
    servo_torque: float = _robot("servo_torque")  # N m at 6 V
    linear_force: float = _robot("linear_force")  # N

    def __post_init__(self):
        check_fields(self, "robot.", SHARED)

    @classmethod
    def from_params(cls, values: dict) -> ActuatorLimits:
        """From the robot.* parameter values."""
        return from_table(cls, values, "robot.")

    def at(self, voltage: float) -> actuators.Limits:
        """The simulator's limits at this supply voltage."""
        return actuators.limits(
            max(voltage, 0.0),
            self.servo_torque,
            self.revolute_speed,
            self.linear_force,
            self.linear_speed,
            LINEAR_RATED_VOLTAGE,
        )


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
        """Move towards the setpoints for dt at the limits of the supply voltage."""
        self.revolute_velocity = self.linear_velocity = 0.0
        self.overload = False
        if not torque_on or voltage < BROWNOUT or dt <= 0.0:
            return
        lim = self.limits.at(voltage)
        rev_speed, lin_speed = lim.omega_max, lim.speed_max
        if self.revolute_speed_cmd > 0.0:
            rev_speed = min(rev_speed, self.revolute_speed_cmd)
        if self.linear_speed_cmd > 0.0:
            lin_speed = min(lin_speed, self.linear_speed_cmd)
        stalled_rev = abs(self.load_torque) > lim.tau_max
        stalled_lin = abs(self.load_force) > lim.force_max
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
        """Whether a joint is away from its setpoint."""
        return (
            abs(self.revolute_setpoint - self.revolute) > MOVING_TOLERANCE[0]
            or abs(self.linear_setpoint - self.linear) > MOVING_TOLERANCE[1]
        )

    def current(self, torque_on: bool, voltage: float, has_joints: bool = True) -> float:
        """The module's supply current, A."""
        if not torque_on or voltage < BROWNOUT or not has_joints:
            return actuators.ELECTRONICS_CURRENT
        currents = actuators.module_currents(
            self.limits.at(voltage),
            np.array([self.load_torque]),
            np.array([self.revolute_velocity]),
            np.array([self.load_force]),
            np.array([self.linear_velocity]),
        )
        return float(currents[0])
