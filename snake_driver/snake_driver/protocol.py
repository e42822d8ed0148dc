"""The module-bus protocol: instructions, error and status bits, parameter layouts.

All multi-byte fields are little-endian (AVR order). Fixed-point units keep
every packet a fixed size the ATmega16 firmware can parse into a struct:

    angle     int16   1e-4 rad      (+-3.2767 rad)
    position  uint16  1e-6 m        (0..65.535 mm)
    ang. vel  uint16  1e-3 rad/s    (0..65.535 rad/s)
    lin. vel  uint16  1e-6 m/s      (0..65.535 mm/s)
    current   uint16  1e-3 A        voltage uint16 1e-3 V
    range     uint16  1e-3 m        0xFFFF = no reading (out of range / no sensor)

docs/protocol.md is the normative description; this module is its executable form.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import IntEnum, IntFlag

from snake_driver.errors import EncodeError, FramingError, ModuleError
from snake_driver.framing import BROADCAST_ID, MAX_PARAMS, Frame

MAX_MODULE_ID = 0xFD  # 0xFE is broadcast, 0xFF reserved
MODEL_NUMBER = 0x5E01  # "snake module, revision 1"
FIRMWARE_VERSION = 1


class Instruction(IntEnum):
    """The instruction byte of a frame."""

    PING = 0x01
    READ_STATE = 0x02
    TORQUE = 0x03
    WATCHDOG = 0x04
    REBOOT = 0x08
    CLEAR = 0x10
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83


class ErrorBits(IntFlag):
    """The first parameter of every status packet (0 = instruction executed)."""

    INSTRUCTION = 0x01  # unknown instruction
    LENGTH = 0x02  # parameter length wrong for the instruction
    RANGE = 0x04  # a value outside the module's limits (rejected, nothing changed)
    ACCESS = 0x08  # instruction not allowed now (e.g. torque on while in undervoltage)
    ALERT = 0x80  # a hardware condition is latched in the status word; data still valid


class Status(IntFlag):
    """Status word of a module; bit values equal snake_msgs/ModuleState STATUS_*."""

    TORQUE_ENABLED = 0x0001
    MOVING = 0x0002
    WATCHDOG_HOLD = 0x0004
    OVERLOAD = 0x0008
    LIMIT = 0x0010
    UNDERVOLTAGE = 0x0020
    COMM_ERROR = 0x0040
    ESTOP = 0x0080  # set by the driver, never by a module
    SILENT = 0x0100  # set by the driver, never by a module


ALERT_STATUS = Status.OVERLOAD | Status.UNDERVOLTAGE


class Capability(IntFlag):
    """What a module has (its identity's capability bits)."""

    REVOLUTE = 0x01
    LINEAR = 0x02
    RANGE_SENSOR = 0x04


class WatchdogAction(IntEnum):
    """What a module does when its command watchdog expires."""

    HOLD = 0  # setpoint := measured position, torque stays on
    TORQUE_OFF = 1


ANGLE = 1e-4
POSITION = 1e-6
ANGULAR_SPEED = 1e-3
LINEAR_SPEED = 1e-6
CURRENT = 1e-3
VOLTAGE = 1e-3
RANGE = 1e-3
NO_RANGE = 0xFFFF

_SETPOINT = struct.Struct("<BhHHH")  # id, angle, angular speed, position, linear speed
_STATE = struct.Struct("<hHhHHHHHH")
_IDENTITY = struct.Struct("<HBB")
_WATCHDOG = struct.Struct("<HB")
SETPOINT_SIZE = _SETPOINT.size
STATE_SIZE = _STATE.size + 1  # error byte first
IDENTITY_SIZE = _IDENTITY.size + 1


def quantize(value: float, unit: float, lo: int, hi: int, name: str) -> int:
    """round(value / unit) as an integer in [lo, hi]; EncodeError outside."""
    if not math.isfinite(value):
        raise EncodeError(f"{name}: {value} is not finite")
    count = round(value / unit)
    if not lo <= count <= hi:
        raise EncodeError(f"{name}: {value} outside the encodable range [{lo * unit}, {hi * unit}]")
    return count


def quantize_within(value: float, unit: float, lo: float, hi: float, name: str) -> int:
    """Quantize value so that the decoded value stays inside [lo, hi] too.

    Plain rounding can step past a limit that is not a multiple of the unit;
    the count is clamped to the counts whose values lie inside the limits.
    """
    if not math.isfinite(value) or not lo <= value <= hi:
        raise EncodeError(f"{name}: {value} outside [{lo}, {hi}]")
    count = round(value / unit)
    return min(max(count, math.ceil(lo / unit - 1e-9)), math.floor(hi / unit + 1e-9))


@dataclass(frozen=True)
class Setpoint:
    """What one module is told: joint positions and the speeds it may use to get there."""

    module_id: int
    revolute: float = 0.0  # rad
    revolute_speed: float = 0.0  # rad/s, magnitude limit
    linear: float = 0.0  # m
    linear_speed: float = 0.0  # m/s, magnitude limit


@dataclass(frozen=True)
class ModuleState:
    """What one module reports in its state packet (SI units)."""

    module_id: int
    revolute: float
    linear: float
    revolute_setpoint: float
    linear_setpoint: float
    current: float
    supply_voltage: float
    status: int
    rx_errors: int  # wraps at 2^16
    range_m: float  # inf when there is no reading
    error: int = 0


@dataclass(frozen=True)
class Identity:
    """A module's identity: model, firmware version and capabilities."""

    module_id: int
    model: int
    firmware: int
    capabilities: int


# --- requests (PC -> modules) -------------------------------------------------


def _check_id(module_id: int, broadcast: bool = True) -> None:
    if not (1 <= module_id <= MAX_MODULE_ID or (broadcast and module_id == BROADCAST_ID)):
        raise EncodeError(f"module id {module_id} is not 1..{MAX_MODULE_ID} or broadcast")


def ping(module_id: int) -> Frame:
    """A PING frame to a module (or broadcast)."""
    _check_id(module_id)
    return Frame(module_id, Instruction.PING)


def read_state(module_id: int) -> Frame:
    """A READ_STATE frame to one module."""
    _check_id(module_id, broadcast=False)
    return Frame(module_id, Instruction.READ_STATE)


def torque(module_id: int, enable: bool) -> Frame:
    """A TORQUE frame switching a module's actuators on or off."""
    _check_id(module_id)
    return Frame(module_id, Instruction.TORQUE, bytes((1 if enable else 0,)))


def watchdog(module_id: int, timeout_s: float, action: WatchdogAction) -> Frame:
    """timeout_s = 0 disables the module-side watchdog."""
    _check_id(module_id)
    ms = quantize(timeout_s, 1e-3, 0, 0xFFFF, "watchdog timeout")
    return Frame(module_id, Instruction.WATCHDOG, _WATCHDOG.pack(ms, WatchdogAction(action)))


def reboot(module_id: int) -> Frame:
    """A REBOOT frame to a module."""
    _check_id(module_id)
    return Frame(module_id, Instruction.REBOOT)


def clear(module_id: int) -> Frame:
    """A CLEAR frame resetting a module's error flags."""
    _check_id(module_id)
    return Frame(module_id, Instruction.CLEAR)


def sync_read(module_ids: Sequence[int]) -> Frame:
    """One request; module_ids[j] answers in reply slot j."""
    for module_id in module_ids:
        _check_id(module_id, broadcast=False)
    if len(set(module_ids)) != len(module_ids) or len(module_ids) > MAX_PARAMS:
        raise EncodeError(f"sync read ids must be distinct and at most {MAX_PARAMS}")
    return Frame(BROADCAST_ID, Instruction.SYNC_READ, bytes(module_ids))


def encode_setpoint(sp: Setpoint) -> bytes:
    """One module's setpoint as the bytes of a sync write."""
    _check_id(sp.module_id, broadcast=False)
    return _SETPOINT.pack(
        sp.module_id,
        quantize(sp.revolute, ANGLE, -0x7FFF, 0x7FFF, "revolute setpoint"),
        quantize(sp.revolute_speed, ANGULAR_SPEED, 0, 0xFFFF, "revolute speed"),
        quantize(sp.linear, POSITION, 0, 0xFFFF, "linear setpoint"),
        quantize(sp.linear_speed, LINEAR_SPEED, 0, 0xFFFF, "linear speed"),
    )


def sync_write(setpoints: Iterable[Setpoint]) -> Frame:
    """The one frame that carries every module's setpoints."""
    body = b"".join(encode_setpoint(sp) for sp in setpoints)
    if len(body) > MAX_PARAMS:
        raise EncodeError(f"{len(body) // SETPOINT_SIZE} setpoints do not fit one frame")
    return Frame(BROADCAST_ID, Instruction.SYNC_WRITE, body)


def decode_setpoints(params: bytes) -> list[Setpoint]:
    """The setpoints of a sync write's parameters; FramingError if malformed."""
    if len(params) % SETPOINT_SIZE:
        raise FramingError(f"sync write of {len(params)} bytes is not n x {SETPOINT_SIZE}")
    out = []
    for offset in range(0, len(params), SETPOINT_SIZE):
        mid, angle, aspeed, pos, lspeed = _SETPOINT.unpack_from(params, offset)
        out.append(
            Setpoint(
                mid, angle * ANGLE, aspeed * ANGULAR_SPEED, pos * POSITION, lspeed * LINEAR_SPEED
            )
        )
    return out


# --- status packets (module -> PC) --------------------------------------------


def status(module_id: int, error: int = 0, data: bytes = b"") -> Frame:
    """A STATUS reply frame from a module, with its error byte and data."""
    return Frame(module_id, Instruction.STATUS, bytes((error & 0xFF,)) + data)


def encode_state(state: ModuleState) -> bytes:
    """A module state as the bytes of a state reply."""
    range_count = (
        NO_RANGE
        if not math.isfinite(state.range_m)
        else quantize(state.range_m, RANGE, 0, NO_RANGE - 1, "range")
    )
    return _STATE.pack(
        quantize(state.revolute, ANGLE, -0x7FFF, 0x7FFF, "revolute position"),
        quantize(state.linear, POSITION, 0, 0xFFFF, "linear position"),
        quantize(state.revolute_setpoint, ANGLE, -0x7FFF, 0x7FFF, "revolute setpoint"),
        quantize(state.linear_setpoint, POSITION, 0, 0xFFFF, "linear setpoint"),
        quantize(state.current, CURRENT, 0, 0xFFFF, "current"),
        quantize(state.supply_voltage, VOLTAGE, 0, 0xFFFF, "supply voltage"),
        int(state.status) & 0xFFFF,
        state.rx_errors & 0xFFFF,
        range_count,
    )


def state_status(state: ModuleState) -> Frame:
    """The STATUS frame that replies with a module's state."""
    return status(state.module_id, state.error, encode_state(state))


def _status_params(frame: Frame, size: int) -> tuple[int, bytes]:
    if frame.instruction != Instruction.STATUS:
        raise FramingError(f"expected a status packet, got instruction 0x{frame.instruction:02X}")
    if not frame.params:
        raise FramingError("status packet without an error byte")
    error = frame.params[0]
    if error & ~ErrorBits.ALERT:
        raise ModuleError(frame.module_id, ErrorBits(error))
    data = frame.params[1:]
    if len(frame.params) != size:
        raise FramingError(f"status of {len(frame.params)} bytes, expected {size}")
    return error, data


def decode_state(frame: Frame) -> ModuleState:
    """ModuleState from a state status packet; ModuleError if it carries error bits."""
    error, data = _status_params(frame, STATE_SIZE)
    rev, lin, rev_sp, lin_sp, cur, volt, stat, rx, rng = _STATE.unpack(data)
    return ModuleState(
        module_id=frame.module_id,
        revolute=rev * ANGLE,
        linear=lin * POSITION,
        revolute_setpoint=rev_sp * ANGLE,
        linear_setpoint=lin_sp * POSITION,
        current=cur * CURRENT,
        supply_voltage=volt * VOLTAGE,
        status=stat,
        rx_errors=rx,
        range_m=math.inf if rng == NO_RANGE else rng * RANGE,
        error=error,
    )


def encode_identity(identity: Identity) -> bytes:
    """An identity as the bytes of a ping reply."""
    return _IDENTITY.pack(identity.model, identity.firmware, identity.capabilities)


def decode_identity(frame: Frame) -> Identity:
    """The identity in a ping reply frame."""
    _, data = _status_params(frame, IDENTITY_SIZE)
    model, firmware, caps = _IDENTITY.unpack(data)
    return Identity(frame.module_id, model, firmware, caps)


def check_ack(frame: Frame) -> None:
    """An acknowledgement (status with no data): ModuleError if it carries error bits."""
    _status_params(frame, 1)
