"""The bus driver's behaviour without ROS: port, bus cycle, safety, faults, reconnect.

BusDriver owns the port and a Bus. The rclpy node (bus_driver_node) feeds it
validated commands and calls cycle() from its bus thread; everything that
decides what reaches the modules lives here:

- a setpoint is only ever built from a validated Target (commands.validate);
- commands older than the last (re)start (activation, reconnect, e-stop reset)
  are never sent: after a restart the modules hold their measured positions
  until a fresh command arrives;
- stale commands (older than command_timeout_s) are replaced by a hold of the
  measured positions;
- an e-stop latches torque off (re-sent every cycle) until reset_estop();
- a module that misses silent_cycles cycles in a row is declared silent, left
  out of the sync read (so it costs the others nothing) and pinged every
  probe_period_s until it answers;
- LinkDown closes the port; cycle() then tries to reopen it every
  reconnect_period_s and resumes from the measured state.

pace() schedules the cycles (pacing.CyclePacer) and view() copies what the
health policy (health.report) reads, both under the lock the cycle holds.
"""

from __future__ import annotations

import copy
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial
from snake_common.params import check_fields, from_table, table_default

from snake_driver import protocol as p
from snake_driver.bus import POLL_S, Bus, BusStats
from snake_driver.commands import JointLimits, Target, setpoints
from snake_driver.driver_params import DRIVER
from snake_driver.errors import BusTimeout, LinkDown, ModuleError, ProtocolError
from snake_driver.framing import BROADCAST_ID, encode_frame
from snake_driver.health import DriverView
from snake_driver.pacing import CyclePacer
from snake_driver.timing import BusTiming

SETUP_MARGIN_S = 0.05


class ConfigurationError(ProtocolError):
    """The bus does not hold the modules the parameters describe."""


def _default(name: str):
    return table_default(DRIVER, "driver." + name)


@dataclass(frozen=True)
class DriverConfig:
    """The driver.* parameters the core uses: defaults and ranges are those of DRIVER."""

    port: str = _default("port")
    baud: int = _default("baud")
    cycle_rate_hz: float = _default("cycle_rate_hz")
    reply_timeout_s: float = _default("reply_timeout_s")
    retries: int = _default("retries")
    command_timeout_s: float = _default("command_timeout_s")
    module_watchdog_s: float = _default("module_watchdog_s")
    module_watchdog_action: str = _default("module_watchdog_action")
    reconnect_period_s: float = _default("reconnect_period_s")
    silent_cycles: int = _default("silent_cycles")
    probe_period_s: float = _default("probe_period_s")

    def __post_init__(self):
        check_fields(self, "driver.", DRIVER)

    @classmethod
    def from_params(cls, values: dict) -> DriverConfig:
        """From the driver.* parameters (each field f is driver.f)."""
        return from_table(cls, values, "driver.")


@dataclass
class Snapshot:
    """What one cycle produced, for the node to publish."""

    stamp: float
    states: dict[int, p.ModuleState]  # latest good state of every module that ever answered
    fresh: set[int]  # modules read in this cycle
    silent: set[int]
    estop: bool
    holding: bool  # stale or no command: holding the measured positions
    rx_errors: dict[int, int]  # frames each module rejected, unwrapped from its 16-bit counter


def open_port(url: str, baud: int, log: logging.Logger | None = None):
    """Open a pyserial port by URL, exclusive, in low-latency mode where it exists."""
    try:
        port = serial.serial_for_url(url, baudrate=baud, timeout=POLL_S, exclusive=True)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise LinkDown(f"cannot open {url}: {exc}") from exc
    if hasattr(port, "set_low_latency_mode"):
        try:
            port.set_low_latency_mode(True)
        except (OSError, ValueError) as exc:
            # A pseudo-terminal or an adapter without ASYNC_LOW_LATENCY: the udev
            # rule's latency_timer is then what keeps replies prompt.
            if log is not None:
                log.info(f"low-latency mode not available on {url}: {exc}")
    port.reset_input_buffer()
    return port


class BusDriver:
    """The robot's bus driver core: modules discovered, commands sent, states read, per cycle."""

    def __init__(
        self,
        config: DriverConfig,
        limits: JointLimits,
        log: logging.Logger,
        clock: Callable[[], float] = time.monotonic,
        opener: Callable[..., object] = open_port,
    ):
        limits.check_encodable()
        self.config = config
        self.limits = limits
        self.log = log
        self.clock = clock
        self.opener = opener
        self.timing = BusTiming(baud=config.baud)
        self.ids = list(range(1, limits.module_count + 1))
        self.lock = threading.RLock()  # one user of the port at a time
        self.bus: Bus | None = None
        self.port = None
        self.active = False
        self.link_up = False
        self.estop_latched = False
        self.target: Target | None = None  # what the modules are told (None: hold measured)
        self.command: Target | None = None
        self.command_time = -float("inf")
        self.restart_time = -float("inf")
        self.states: dict[int, p.ModuleState] = {}
        self.silent: set[int] = set()
        self.last_probe = -float("inf")
        self.last_reconnect_try = -float("inf")
        self.link_lost_at: float | None = None
        self.link_losses = 0
        self.reconnects = 0
        self.rejected_commands = 0
        self.command_holds = 0  # command streams that went stale while commanding
        self.holding = True
        self.pacer = CyclePacer(1.0 / config.cycle_rate_hz, clock())
        self.identities: dict[int, p.Identity] = {}
        self.stats = BusStats()  # survives reconnects
        self.rx_errors: dict[int, int] = {}
        self._rx_raw: dict[int, int] = {}
        self._commanding = False

    # --- lifecycle --------------------------------------------------------------------
    def open(self) -> None:
        """Open the port, find exactly the configured modules, set their watchdog."""
        with self.lock:
            self._open_port()
            try:
                self._bring_up(strict=True)
            except ProtocolError:
                self._close_port()
                raise

    def _open_port(self) -> None:
        self.port = self.opener(self.config.port, self.config.baud, self.log)
        self.bus = Bus(
            self.port, self.timing, self.config.reply_timeout_s, self.config.retries, self.stats
        )
        self.link_up = True

    def _bring_up(self, strict: bool) -> None:
        """Find the modules, arm their watchdogs, read their states.

        One-off transactions, so they get a wider reply margin than the cycle:
        a busy PC must not fail a configure or a reconnect.
        """
        self.bus.reply_margin_s = max(self.config.reply_timeout_s, SETUP_MARGIN_S)
        try:
            self._discover(strict)
            self._setup_modules()
            self._read_all()
        finally:
            if self.bus is not None:
                self.bus.reply_margin_s = self.config.reply_timeout_s

    def _discover(self, strict: bool) -> None:
        found, absent = {}, []
        for module_id in self.ids:
            try:
                found[module_id] = self.bus.ping(module_id)
            except BusTimeout:
                absent.append(module_id)
        if strict:
            extra = self._answers(self.ids[-1] + 1)
            if absent or extra:
                why = f"module(s) {absent} did not answer" if absent else ""
                why += f"{'; ' if why else ''}module {extra} answers beyond N" if extra else ""
                raise ConfigurationError(
                    f"expected modules 1..{len(self.ids)} on {self.config.port}: {why}"
                )
            wrong = [i for i, ident in found.items() if ident.model != p.MODEL_NUMBER]
            if wrong:
                raise ConfigurationError(f"module(s) {wrong} report an unknown model number")
        elif not found:
            raise BusTimeout(self.ids, self.config.reply_timeout_s)
        self.identities = found
        self.silent = set(absent)

    def _answers(self, module_id: int) -> int | None:
        if module_id > p.MAX_MODULE_ID:
            return None
        data = encode_frame(p.ping(module_id))
        got = self.bus.exchange(
            data, [module_id], self.timing.reply_start(1, self.timing.ping_slot_time)
        )
        return module_id if got else None

    def _setup_modules(self) -> None:
        action = p.WatchdogAction[self.config.module_watchdog_action.upper()]
        for module_id in self.live_ids():
            self.bus.command(p.watchdog(module_id, self.config.module_watchdog_s, action))
            self.bus.command(p.clear(module_id))

    def _read_all(self) -> None:
        for module_id in self.live_ids():
            self.states[module_id] = self.bus.read_state(module_id)

    def live_ids(self) -> list[int]:
        """The modules that answer (discovered and not silent)."""
        return [i for i in self.ids if i not in self.silent]

    def activate(self) -> None:
        """Torque on (unless e-stopped), hold where the joints are.

        A port lost while inactive (nothing polled it) gets one reconnect first.
        """
        with self.lock:
            try:
                self._energise()
            except LinkDown as exc:
                if self.link_up:
                    self._lost(exc)
                self.last_reconnect_try = -float("inf")
                self._try_reconnect(self.clock())
                if not self.link_up:
                    raise LinkDown(f"{self.config.port} is not available") from exc
                self._energise()
            self.active = True

    def _energise(self) -> None:
        self._require_link()
        self.restart_time = self.clock()
        self.target = None
        if not self.estop_latched:
            self._torque(True)

    def deactivate(self) -> None:
        """Stop commanding: torque off if the bus is up, the target dropped."""
        with self.lock:
            self.active = False
            self.target = None
            if self.link_up:
                try:
                    self._torque(False)
                except ProtocolError as exc:
                    self.log.warning(f"torque off at deactivate failed: {exc}")

    def close(self) -> None:
        """Deactivate and close the port."""
        with self.lock:
            self.active = False
            self._close_port()

    def _close_port(self) -> None:
        with self.lock:
            if self.port is not None:
                try:
                    self.port.close()
                except (serial.SerialException, OSError) as exc:
                    self.log.warning(f"closing {self.config.port}: {exc}")
            self.port = self.bus = None
            self.link_up = False

    def _require_link(self) -> None:
        if not self.link_up or self.bus is None:
            raise LinkDown(f"{self.config.port} is not open")

    def _torque(self, on: bool) -> None:
        for module_id in self.live_ids():
            self.bus.command(p.torque(module_id, on))

    # --- commands and safety ----------------------------------------------------------
    def set_command(self, target: Target, received: float) -> None:
        """Take a checked command, received at a time."""
        with self.lock:
            self.command = target
            self.command_time = received

    def reject_command(self) -> None:
        """Count a command the validator refused."""
        with self.lock:
            self.rejected_commands += 1

    def estop(self) -> str:
        """Latch torque off; sent now if the bus is up and every cycle after."""
        with self.lock:
            self.estop_latched = True
            self.target = None
            if not self.link_up:
                return "e-stop latched; the bus is down, torque off goes out on reconnect"
            try:
                self.bus.broadcast(p.torque(BROADCAST_ID, False))
            except LinkDown as exc:
                self._lost(exc)
                return "e-stop latched; the bus went down, torque off goes out on reconnect"
            return "e-stop latched: torque off sent to every module"

    def reset_estop(self) -> tuple[bool, str]:
        """Release a latched e-stop; (done, why not)."""
        with self.lock:
            if not self.estop_latched:
                return False, "e-stop is not latched"
            if self.active:
                try:
                    self._require_link()
                    self._torque(True)
                except ProtocolError as exc:
                    return False, f"e-stop stays latched: torque on failed: {exc}"
            self.estop_latched = False
            self.restart_time = self.clock()
            self.target = None
            return True, "e-stop reset; holding the measured positions until a new command"

    def clear_errors(self) -> tuple[bool, str]:
        """Clear every module's error flags; (done, why not)."""
        with self.lock:
            if not self.link_up:
                return False, "the bus is down"
            try:
                self.bus.broadcast(p.clear(BROADCAST_ID))
            except LinkDown as exc:
                self._lost(exc)
                return False, f"the bus went down: {exc}"
            return True, "latched module errors cleared"

    def _measured_target(self) -> Target | None:
        n = self.limits.joints
        if any(k not in self.states for k in range(1, n + 1)):
            return None
        rev = [self.states[k].revolute for k in range(1, n + 1)]
        lin = [self.states[k].linear for k in range(1, n + 1)]
        rev, lin = self.limits.clamp(rev, lin)
        return Target(tuple(rev), tuple(lin))

    def _choose_target(self, now: float) -> bool:
        """Set self.target for this cycle; return True when holding (no fresh command)."""
        fresh = (
            self.command is not None
            and self.command_time >= self.restart_time
            and now - self.command_time <= self.config.command_timeout_s
        )
        if fresh:
            self.target = self.command
            self._commanding = True
            return False
        if self._commanding and self.command_time >= self.restart_time:
            self.command_holds += 1  # the command watchdog tripped: the stream went stale
        if self.target is None or self._commanding:
            # Latch the hold once: re-measuring every cycle would let a loaded joint creep.
            self.target = self._measured_target()
        self._commanding = False
        return True

    # --- the cycle ---------------------------------------------------------------------
    def cycle(self) -> Snapshot | None:
        """One bus cycle; None while the link is down (reconnect attempts inside)."""
        with self.lock:
            now = self.clock()
            if not self.link_up:
                self._try_reconnect(now)
                if not self.link_up:
                    return None
            try:
                return self._cycle(now)
            except LinkDown as exc:
                self._lost(exc)
                return None

    def _cycle(self, now: float) -> Snapshot:
        holding = True
        sps: list[p.Setpoint] = []
        if self.estop_latched:
            self.bus.broadcast(p.torque(BROADCAST_ID, False))
        elif self.active:
            holding = self._choose_target(now)
            if self.target is not None:
                sps = setpoints(self.target, self.limits)
        read = self.live_ids()
        fresh: set[int] = set()
        if read:
            result = self.bus.cycle(sps, read)
            self.states.update(result.states)
            fresh = set(result.states)
            self._count_rx_errors(result.states)
            for module_id in result.missing:
                if self.bus.stats.module(module_id).consecutive_missed >= self.config.silent_cycles:
                    self.silent.add(module_id)
                    self.log.error(
                        f"module {module_id} is silent: no valid reply in "
                        f"{self.config.silent_cycles} cycles; probing every "
                        f"{self.config.probe_period_s} s"
                    )
        elif sps:
            self.bus.broadcast(p.sync_write(sps))
        self._probe(now)
        self.holding = holding
        return Snapshot(
            now,
            dict(self.states),
            fresh,
            set(self.silent),
            self.estop_latched,
            holding,
            dict(self.rx_errors),
        )

    def pace(self, produced: bool) -> float:
        """Account the cycle just finished; return the wait until the next one is due."""
        with self.lock:
            return self.pacer.step(self.clock(), produced)

    def start_pacing(self) -> None:
        """Schedule the cycles from now on (the bus thread starts)."""
        with self.lock:
            self.pacer = CyclePacer(1.0 / self.config.cycle_rate_hz, self.clock())

    def view(self) -> DriverView:
        """A consistent copy of what the health policy reads (taken under the lock)."""
        with self.lock:
            return DriverView(
                port=self.config.port,
                baud=self.config.baud,
                link_up=self.link_up,
                active=self.active,
                estop=self.estop_latched,
                holding=self.holding,
                ids=tuple(self.ids),
                silent=frozenset(self.silent),
                states=dict(self.states),
                rx_errors=dict(self.rx_errors),
                stats=copy.deepcopy(self.stats),
                rejected_commands=self.rejected_commands,
                command_holds=self.command_holds,
                link_losses=self.link_losses,
                reconnects=self.reconnects,
                overruns=self.pacer.overruns,
                cycle_rate_hz=self.pacer.rate(self.clock()),
                cycle_rate_target_hz=self.config.cycle_rate_hz,
                wire_limit_hz=self.timing.max_cycle_rate(len(self.ids)),
            )

    def _count_rx_errors(self, states: dict[int, p.ModuleState]) -> None:
        for module_id, state in states.items():
            last = self._rx_raw.get(module_id, state.rx_errors)
            # The module's counter wraps at 2^16 (and restarts at 0 after a REBOOT).
            step = (state.rx_errors - last) & 0xFFFF
            self.rx_errors[module_id] = self.rx_errors.get(module_id, state.rx_errors) + step
            self._rx_raw[module_id] = state.rx_errors

    def _probe(self, now: float) -> None:
        if not self.silent or now - self.last_probe < self.config.probe_period_s:
            return
        self.last_probe = now
        for module_id in sorted(self.silent):
            if self._answers(module_id) is None:
                continue
            try:
                state = self.bus.read_state(module_id)
            except (BusTimeout, ModuleError) as exc:
                self.log.warning(f"module {module_id} answered a ping but not a state read: {exc}")
                continue
            self.states[module_id] = state
            self.silent.discard(module_id)
            self.bus.stats.module(module_id).consecutive_missed = 0
            self.log.info(f"module {module_id} answers again")
            if (
                self.active
                and not self.estop_latched
                and not state.status & p.Status.TORQUE_ENABLED
            ):
                self.bus.command(p.torque(module_id, True))

    def _lost(self, exc: Exception) -> None:
        self.log.error(f"bus adapter lost ({exc}); reconnecting to {self.config.port}")
        self.link_losses += 1
        self.link_lost_at = self.clock()
        port, self.port = self.port, None
        self.bus = None
        self.link_up = False
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError) as close_exc:
                self.log.warning(f"closing the lost port: {close_exc}")

    def _try_reconnect(self, now: float) -> None:
        if now - self.last_reconnect_try < self.config.reconnect_period_s:
            return
        self.last_reconnect_try = now
        try:
            self._open_port()
            self._bring_up(strict=False)
            self.restart_time = self.clock()
            self.target = None
            self._commanding = False
            if self.active and not self.estop_latched:
                self._torque(True)
            elif self.estop_latched:
                self.bus.broadcast(p.torque(BROADCAST_ID, False))
        except ProtocolError as exc:
            self._close_port()
            self.log.debug(f"reconnect to {self.config.port} failed: {exc}")
            return
        self.reconnects += 1
        down = now - self.link_lost_at if self.link_lost_at is not None else 0.0
        self.log.info(
            f"reconnected to {self.config.port} after {down:.2f} s; holding the measured state"
        )
