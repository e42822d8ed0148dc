"""bus_driver's own parameters (driver.*), in the shared ParamSpec form."""

from __future__ import annotations

from snake_common.params import ParamSpec

from snake_driver.protocol import WatchdogAction


def _p(name, default, description, unit="", **kw) -> ParamSpec:
    return ParamSpec(name, default, description, unit, **kw)


DRIVER = (
    _p(
        "driver.port",
        "/dev/snake_bus",
        "serial port: device path or pyserial URL (socket://, rfc2217://)",
    ),
    _p("driver.baud", 1_000_000, "bus baud rate", "baud", min=9600, max=4_000_000, integer=True),
    _p("driver.cycle_rate_hz", 100.0, "bus cycles per second", "Hz", min=1.0, max=1000.0),
    _p(
        "driver.reply_timeout_s",
        0.01,
        "margin over the wire time before an expected reply counts as missing",
        "s",
        min=0.0005,
        max=1.0,
    ),
    _p(
        "driver.retries",
        2,
        "unicast retries of a missing reply per cycle",
        min=0,
        max=10,
        integer=True,
    ),
    _p(
        "driver.command_timeout_s",
        0.5,
        "joint_commands older than this are stale: hold the measured position",
        "s",
        min=0.01,
        max=60.0,
    ),
    _p(
        "driver.module_watchdog_s",
        0.2,
        "module-side watchdog: act when no valid setpoint for this long (0 = off)",
        "s",
        min=0.0,
        max=65.0,
    ),
    _p(
        "driver.module_watchdog_action",
        WatchdogAction.HOLD.name.lower(),
        "what a module does when its watchdog expires",
        choices=tuple(a.name.lower() for a in WatchdogAction),
    ),
    _p(
        "driver.reconnect_period_s",
        0.2,
        "time between reopen attempts of a lost port",
        "s",
        min=0.01,
        max=10.0,
    ),
    _p(
        "driver.silent_cycles",
        3,
        "missed cycles in a row before a module is declared silent",
        min=1,
        max=1000,
        integer=True,
    ),
    _p("driver.probe_period_s", 0.5, "ping period of a silent module", "s", min=0.01, max=60.0),
    _p("driver.range_min", 0.04, "head sensor minimum range", "m", min=0.0, max=100.0),
    _p("driver.range_max", 0.30, "head sensor maximum range", "m", min=0.0, max=100.0),
    _p("driver.range_fov", 0.05, "head sensor field of view", "rad", min=0.0, max=3.1416),
    _p(
        "driver.autostart",
        False,
        "configure and activate at start-up (robot profile), retrying every second",
    ),
)


def range_check(values: dict) -> str | None:
    """Why the driver's range parameters are inconsistent, or None."""
    if values["driver.range_min"] > values["driver.range_max"]:
        return "driver.range_min must not exceed driver.range_max"
    return None
