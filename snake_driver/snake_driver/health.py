"""bus_driver's health policy: what /diagnostics says about the bus and each module.

DriverView is a copy of the driver's fields taken under its lock
(BusDriver.view()); report() turns it into one status for the bus and one per
module (snake_common.health's Health, the type every node's statuses have). Both
are plain data, no clock and no ROS: the node only publishes the statuses
through snake_common.diagnostics.
"""

from __future__ import annotations

from dataclasses import dataclass

from snake_common.health import Health, Level
from snake_common.robot_peers import RobotPeers

from snake_driver import protocol as p
from snake_driver.bus import BusStats

WARN_STATUS = p.ALERT_STATUS | p.Status.WATCHDOG_HOLD  # module status bits worth a warning


@dataclass(frozen=True)
class DriverView:
    """The driver's state at one instant, consistent because it is read under the lock."""

    port: str
    baud: int
    link_up: bool
    active: bool
    estop: bool
    holding: bool  # stale or no command: the modules hold their measured positions
    ids: tuple[int, ...]
    silent: frozenset[int]
    states: dict[int, p.ModuleState]
    rx_errors: dict[int, int]
    stats: BusStats  # a copy
    rejected_commands: int
    command_holds: int
    link_losses: int
    reconnects: int
    overruns: int
    cycle_rate_hz: float
    cycle_rate_target_hz: float
    wire_limit_hz: float


def bus_level(view: DriverView, peers: str = "") -> tuple[Level, str]:
    """The bus's level and message: the worst condition wins. peers: another node
    publishing the robot's measurements (RobotPeers.message), "" for none."""
    if not view.link_up:
        return Level.ERROR, f"bus adapter lost: {view.port}; reconnecting"
    if view.silent:
        return Level.ERROR, f"silent module(s): {', '.join(map(str, sorted(view.silent)))}"
    if peers:
        return Level.WARN, peers
    if view.estop:
        return Level.WARN, "e-stop latched (torque off)"
    if not view.active:
        return Level.OK, "inactive"
    if view.holding:
        return Level.OK, "holding the measured positions (no fresh command)"
    return Level.OK, "commanding"


def module_level(view: DriverView, module_id: int) -> tuple[Level, str]:
    """A module's level and message: silent, or the alert bits of its last state."""
    if module_id in view.silent:
        return Level.ERROR, "silent: no valid reply"
    state = view.states.get(module_id)
    if state is not None and state.status & WARN_STATUS:
        return Level.WARN, ", ".join(f.name for f in p.Status if state.status & f & WARN_STATUS)
    return Level.OK, "ok"


def report(view: DriverView, peers: RobotPeers | None = None) -> list[Health]:
    """The bus's status, then one per configured module; peers: the other publishers
    of the robot's measurements the node found."""
    stats = view.stats
    peers = peers or RobotPeers("")
    level, message = bus_level(view, peers.message())
    values = {
        "port": view.port,
        "baud": view.baud,
        "link": "up" if view.link_up else "down",
        "active": view.active,
        "cycle_rate_hz": view.cycle_rate_hz,
        "cycle_rate_target_hz": view.cycle_rate_target_hz,
        "wire_limit_hz": view.wire_limit_hz,
        "cycles": stats.cycles,
        "overruns": view.overruns,
        "rtt_last_ms": stats.rtt_last * 1e3,
        "rtt_mean_ms": (stats.rtt_sum / stats.rtt_count if stats.rtt_count else 0.0) * 1e3,
        "rtt_max_ms": stats.rtt_max * 1e3,
        "crc_errors": stats.crc_errors,
        "framing_errors": stats.framing_errors,
        "timeouts": stats.timeouts,
        "retries": stats.retries,
        "module_errors": stats.module_errors,
        "stray_frames": stats.stray_frames,
        "replies": stats.replies,
        "rejected_commands": view.rejected_commands,
        "command_holds": view.command_holds,
        "link_losses": view.link_losses,
        "reconnects": view.reconnects,
        "estop": view.estop,
        "holding": view.holding,
        "other_robot_publishers": peers.value(),
    }
    out = [Health("bus_driver: bus", view.port, level, message, values)]
    for module_id in view.ids:
        ms = stats.module(module_id)
        values = {
            "replies": ms.replies,
            "missed": ms.missed,
            "retries": ms.retries,
            "rx_errors": view.rx_errors.get(module_id, 0),
        }
        state = view.states.get(module_id)
        if state is not None:
            values.update(
                supply_voltage=state.supply_voltage, current=state.current, status=state.status
            )
        level, message = module_level(view, module_id)
        out.append(
            Health(
                f"bus_driver: module {module_id}",
                f"snake module {module_id}",
                level,
                message,
                values,
            )
        )
    return out
