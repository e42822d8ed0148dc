"""The module side of the protocol: what each ATmega16 does, as pure code.

ModuleFirmware is one module (its instruction handling, limits, watchdog,
servos); ModuleBus is all N modules on one bus receiving the same byte stream,
and turns request bytes at a time into replies scheduled in their time slots.
The bus_emulator process wraps ModuleBus with a pseudo-terminal, baud pacing
and fault injection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from snake_common.params import SHARED, table_default

from snake_driver import protocol as p
from snake_driver.errors import ProtocolError
from snake_driver.framing import BROADCAST_ID, Frame, StreamParser, encode_frame
from snake_driver.servo import BROWNOUT, UNDERVOLTAGE, ActuatorLimits, ModuleServos
from snake_driver.timing import BusTiming

DEFAULT_WATCHDOG_S = 0.25  # a module holds position this long after power-on without commands


@dataclass
class ModuleFirmware:
    """One module's firmware, emulated: servos, watchdog, status and error flags."""

    module_id: int
    limits: ActuatorLimits
    has_joints: bool = True
    has_range: bool = False
    supply_voltage: float = table_default(SHARED, "supply_voltage")
    range_m: float = math.inf
    servos: ModuleServos = field(init=False)
    torque_on: bool = False
    watchdog_s: float = DEFAULT_WATCHDOG_S
    watchdog_action: p.WatchdogAction = p.WatchdogAction.HOLD
    last_command: float = 0.0
    watchdog_hold: bool = False
    limit_flag: bool = False
    rx_errors: int = 0
    rx_errors_reported: int = 0
    applied: list = field(default_factory=list)  # (time, revolute, linear) of accepted setpoints
    limit_violations: int = 0  # setpoints outside the limits that reached the module

    def __post_init__(self) -> None:
        self.servos = ModuleServos(self.limits)

    # --- state -------------------------------------------------------------
    def status_word(self) -> int:
        """The status bits the module reports now."""
        word = 0
        if self.torque_on:
            word |= p.Status.TORQUE_ENABLED
        if self.torque_on and self.servos.moving():
            word |= p.Status.MOVING
        if self.watchdog_hold:
            word |= p.Status.WATCHDOG_HOLD
        if self.servos.overload:
            word |= p.Status.OVERLOAD
        if self.limit_flag:
            word |= p.Status.LIMIT
        if self.supply_voltage < UNDERVOLTAGE:
            word |= p.Status.UNDERVOLTAGE
        if self.rx_errors != self.rx_errors_reported:
            word |= p.Status.COMM_ERROR
        return word

    def state(self) -> p.ModuleState:
        """The module's state as its state reply carries it."""
        s = self.servos
        word = self.status_word()
        return p.ModuleState(
            module_id=self.module_id,
            revolute=s.revolute,
            linear=s.linear,
            revolute_setpoint=s.revolute_setpoint,
            linear_setpoint=s.linear_setpoint,
            current=s.current(self.torque_on, self.supply_voltage, self.has_joints),
            supply_voltage=self.supply_voltage,
            status=word,
            rx_errors=self.rx_errors,
            range_m=self.range_m if self.has_range else math.inf,
            error=p.ErrorBits.ALERT if word & p.ALERT_STATUS else 0,
        )

    def step(self, now: float, dt: float) -> None:
        """Advance the servos by dt; the watchdog acts if commands stopped."""
        if (
            self.watchdog_s > 0.0
            and self.torque_on
            and not self.watchdog_hold
            and now - self.last_command > self.watchdog_s
        ):
            self.watchdog_hold = True
            if self.watchdog_action == p.WatchdogAction.TORQUE_OFF:
                self.torque_on = False
            self.hold()
        self.servos.step(dt, self.torque_on, self.supply_voltage)

    def hold(self) -> None:
        """Setpoints to the measured positions."""
        self.servos.revolute_setpoint = self.servos.revolute
        self.servos.linear_setpoint = self.servos.linear

    def reboot(self, now: float) -> None:
        """The state after a reboot: torque off, defaults, errors cleared."""
        self.torque_on = False
        self.hold()
        self.watchdog_s = DEFAULT_WATCHDOG_S
        self.watchdog_action = p.WatchdogAction.HOLD
        self.watchdog_hold = self.limit_flag = False
        self.rx_errors = self.rx_errors_reported = 0
        self.last_command = now

    # --- instructions ---------------------------------------------------------
    def apply_setpoint(self, sp: p.Setpoint, now: float) -> int:
        """Take a setpoint if it is within the limits; its error bits (0: taken)."""
        lim = self.limits
        # The firmware holds its limits as counts of the wire units, computed at boot.
        within = abs(round(sp.revolute / p.ANGLE)) <= math.floor(
            lim.revolute_limit / p.ANGLE + 1e-9
        ) and 0 <= round(sp.linear / p.POSITION) <= math.floor(
            lim.linear_stroke / p.POSITION + 1e-9
        )
        if not within:
            # Defence in depth: the driver never sends this; the module refuses it anyway.
            self.limit_violations += 1
            self.limit_flag = True
            return p.ErrorBits.RANGE
        self.last_command = now
        self.watchdog_hold = False
        if not self.has_joints:
            return 0
        s = self.servos
        s.revolute_setpoint, s.linear_setpoint = sp.revolute, sp.linear
        s.revolute_speed_cmd, s.linear_speed_cmd = sp.revolute_speed, sp.linear_speed
        if not self.applied or self.applied[-1][1:] != (sp.revolute, sp.linear):
            self.applied.append((now, sp.revolute, sp.linear))
        return 0

    def handle(self, frame: Frame, now: float) -> tuple[Frame, int] | None:
        """Execute a request; return (status packet, reply slot) or None (no reply)."""
        inst = frame.instruction
        broadcast = frame.module_id == BROADCAST_ID
        if inst == p.Instruction.SYNC_WRITE:
            try:
                setpoints = p.decode_setpoints(frame.params)
            except ProtocolError:
                return None
            for sp in setpoints:
                if sp.module_id == self.module_id:
                    self.apply_setpoint(sp, now)
            return None
        if inst == p.Instruction.SYNC_READ:
            if self.module_id in frame.params:
                return p.state_status(self.state()), frame.params.index(self.module_id)
            return None
        if not broadcast and frame.module_id != self.module_id:
            return None
        slot = self.module_id - 1 if broadcast else 0
        error, data = self._execute(frame, now)
        if inst == p.Instruction.PING:
            return p.status(self.module_id, error, data), slot
        if broadcast:
            return None
        return p.status(self.module_id, error, data), 0

    def _execute(self, frame: Frame, now: float) -> tuple[int, bytes]:
        inst, params = frame.instruction, frame.params
        if inst == p.Instruction.PING:
            caps = p.Capability.RANGE_SENSOR if self.has_range else 0
            if self.has_joints:
                caps |= p.Capability.REVOLUTE | p.Capability.LINEAR
            ident = p.Identity(self.module_id, p.MODEL_NUMBER, p.FIRMWARE_VERSION, caps)
            return (0, p.encode_identity(ident)) if not params else (p.ErrorBits.LENGTH, b"")
        if inst == p.Instruction.READ_STATE:
            if params:
                return p.ErrorBits.LENGTH, b""
            state = self.state()
            return state.error, p.encode_state(state)
        if inst == p.Instruction.TORQUE:
            if len(params) != 1 or params[0] > 1:
                return p.ErrorBits.LENGTH if len(params) != 1 else p.ErrorBits.RANGE, b""
            if params[0] and self.supply_voltage < BROWNOUT:
                return p.ErrorBits.ACCESS, b""
            if params[0] and not self.torque_on:
                self.hold()  # energise where the joint is, never jump to an old setpoint
                self.last_command = now
                self.watchdog_hold = False
            self.torque_on = bool(params[0])
            return 0, b""
        if inst == p.Instruction.WATCHDOG:
            if len(params) != 3 or params[2] > p.WatchdogAction.TORQUE_OFF:
                return p.ErrorBits.LENGTH if len(params) != 3 else p.ErrorBits.RANGE, b""
            ms = params[0] | params[1] << 8
            self.watchdog_s = ms * 1e-3
            self.watchdog_action = p.WatchdogAction(params[2])
            self.last_command = now
            return 0, b""
        if inst == p.Instruction.CLEAR:
            self.watchdog_hold = self.limit_flag = False
            self.rx_errors_reported = self.rx_errors
            return 0, b""
        if inst == p.Instruction.REBOOT:
            self.reboot(now)
            return 0, b""
        return p.ErrorBits.INSTRUCTION, b""


@dataclass(frozen=True)
class ScheduledReply:
    """A reply frame due on the wire at a time."""

    start: float  # when its first byte goes on the wire
    module_id: int
    data: bytes


class ModuleBus:
    """N modules listening to one request line and answering on one reply line."""

    def __init__(
        self,
        module_count: int,
        limits: ActuatorLimits,
        timing: BusTiming,
        supply_voltage: float = 8.0,
        range_m: float = math.inf,
        now: float = 0.0,
    ):
        self.timing = timing
        self.modules = [
            ModuleFirmware(
                module_id=i,
                limits=limits,
                has_joints=i < module_count,
                has_range=i == 1,
                supply_voltage=supply_voltage,
                range_m=range_m,
                last_command=now,
            )
            for i in range(1, module_count + 1)
        ]
        # Every module runs the same parser on the same bytes; one instance serves all.
        self.parser = StreamParser()
        self.frames_received = 0
        self.errors_received = 0
        self._time = now

    def receive(self, data: bytes, now: float) -> list[ScheduledReply]:
        """Bytes whose last one reached the modules at `now`; the replies they cause."""
        replies = []
        for event in self.parser.feed(data):
            if isinstance(event, ProtocolError):
                self.errors_received += 1
                for module in self.modules:
                    module.rx_errors = (module.rx_errors + 1) & 0xFFFF
                continue
            self.frames_received += 1
            slot_time = (
                self.timing.ping_slot_time
                if event.instruction == p.Instruction.PING
                else self.timing.slot_time
            )
            for module in self.modules:
                answer = module.handle(event, now)
                if answer is not None:
                    frame, slot = answer
                    start = now + self.timing.reply_start(slot, slot_time)
                    replies.append(ScheduledReply(start, module.module_id, encode_frame(frame)))
        replies.sort(key=lambda r: r.start)
        return replies

    def step(self, now: float) -> None:
        """Advance every module to time now."""
        dt = now - self._time
        self._time = now
        for module in self.modules:
            module.step(now, dt)

    def module(self, module_id: int) -> ModuleFirmware:
        """The module with a 1-based id."""
        return self.modules[module_id - 1]
