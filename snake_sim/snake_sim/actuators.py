"""Actuator limits at a supply voltage, and the currents their loads draw.

The servo (Hitec HS-645MG) is a DC motor behind a gear train. Stall torque is
k_t V / R and no-load speed is V / k_e, both proportional to the supply voltage
V (the datasheet's 4.8 V -> 6 V steps, 0.77 -> 0.94 N m and 0.24 -> 0.20 s/60
deg, are within 3 % of proportional). So tau_max(V) = tau_6V V / 6 V and
omega_max(V) = omega_6V V / 6 V. The linear actuator (Firgelli L12, a DC motor
too) scales the same way from its rated voltage, or not at all when that is 0
(an actuator on its own regulated supply).

Currents: supply current of a DC motor is proportional to its torque; a moving
servo also draws its no-load current in proportion to its speed. Constants are
datasheet-like figures at 6 V (HS-645MG: 9 mA idle, 450 mA running, ~2.5 A
stall; L12: ~0.46 A at its maximum force); they scale with V like the torque.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SERVO_RATED_VOLTAGE = 6.0
SERVO_MIN_VOLTAGE = 4.8  # below the HS-645MG's operating range: flag undervoltage
ELECTRONICS_CURRENT = 0.03  # A: module microcontroller and line driver
SERVO_IDLE_CURRENT = 0.009
SERVO_RUN_CURRENT_6V = 0.45
SERVO_STALL_CURRENT_6V = 2.5
LINEAR_RUN_CURRENT = 0.10
LINEAR_STALL_CURRENT = 0.46


@dataclass(frozen=True)
class Limits:
    """The actuators' torque, force and speed limits at the supply voltage."""

    tau_max: float  # N m
    omega_max: float  # rad/s
    force_max: float  # N, linear actuator
    speed_max: float  # m/s, linear actuator
    voltage: float
    linear_scale: float

    @property
    def servo_scale(self) -> float:
        """The servos' supply over their rated voltage."""
        return self.voltage / SERVO_RATED_VOLTAGE


def limits(
    voltage: float,
    servo_torque_6v: float,
    revolute_speed_6v: float,
    linear_force: float,
    linear_speed: float,
    linear_rated_voltage: float,
    linear_voltage: float | None = None,
) -> Limits:
    """Stall torque/force and no-load speeds at the supplies: both proportional to
    the motor's voltage. The linear actuators follow linear_voltage (their own
    supply; the servo supply when None, as the bus driver's emulated modules)."""
    scale = voltage / SERVO_RATED_VOLTAGE
    lin_v = voltage if linear_voltage is None else linear_voltage
    lin = lin_v / linear_rated_voltage if linear_rated_voltage > 0 else 1.0
    return Limits(
        tau_max=servo_torque_6v * scale,
        omega_max=revolute_speed_6v * scale,
        force_max=linear_force * lin,
        speed_max=linear_speed * lin,
        voltage=voltage,
        linear_scale=lin,
    )


def motor_speed(no_load: float, stall: float, load: np.ndarray) -> np.ndarray:
    """DC motor: speed falls linearly from no_load at zero load to 0 at stall.

    load is the effort the motor delivers along its direction of motion (an
    aiding load, load < 0, does not speed it up: the gear train's friction
    holds it at no-load speed, docs/sim.md "Actuators")."""
    load = np.asarray(load, dtype=float)
    if stall <= 0:
        return np.zeros_like(load)
    return no_load * np.clip(1.0 - np.maximum(load, 0.0) / stall, 0.0, 1.0)


def module_currents(
    lim: Limits,
    torque: np.ndarray,
    rev_speed: np.ndarray,
    lin_force: np.ndarray,
    lin_speed: np.ndarray,
) -> np.ndarray:
    """Supply current of each joint-carrying module (the tail adds electronics only)."""
    scale = lim.servo_scale
    tau_frac = np.abs(torque) / lim.tau_max if lim.tau_max > 0 else np.zeros_like(torque)
    omega_frac = np.abs(rev_speed) / lim.omega_max if lim.omega_max > 0 else 0 * rev_speed
    force_frac = np.abs(lin_force) / lim.force_max if lim.force_max > 0 else 0 * lin_force
    speed_frac = np.abs(lin_speed) / lim.speed_max if lim.speed_max > 0 else 0 * lin_speed
    servo = SERVO_IDLE_CURRENT + scale * (
        SERVO_STALL_CURRENT_6V * np.clip(tau_frac, 0, 1)
        + SERVO_RUN_CURRENT_6V * np.clip(omega_frac, 0, 1)
    )
    linear = lim.linear_scale * (
        LINEAR_STALL_CURRENT * np.clip(force_frac, 0, 1)
        + LINEAR_RUN_CURRENT * np.clip(speed_frac, 0, 1)
    )
    joints = ELECTRONICS_CURRENT + servo + linear
    return np.concatenate((joints, [ELECTRONICS_CURRENT]))
