"""bus_emulator: the robot's modules on a pseudo-terminal, for the driver to talk to.

The process creates a pty, prints its path (one line on stdout), keeps an
optional stable symlink to it, and runs the module side of the protocol
(firmware.ModuleBus) with the bytes paced at the configured baud rate: a
request counts as received when its last byte would have arrived, and every
reply is written when its last byte would have left the module in its slot.

Faults (CLI flags at start, or the control socket at run time): byte
corruption and drop at a rate in each direction, silent modules, extra
latency, unplug (the link and the pty disappear, as when a USB adapter is
pulled) and replug (a new pty behind the same link). The control socket is a
Unix stream socket speaking one JSON object per line (docs/bus_driver.md).
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import heapq
import json
import math
import os
import random
import select
import signal
import socket
import sys
import time
import tty
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from snake_common.params import ROBOT, ParameterError, parse_assignment, resolve

from snake_driver.emulator_client import Command
from snake_driver.firmware import ModuleBus
from snake_driver.servo import ActuatorLimits
from snake_driver.timing import DEFAULT_BAUD, BusTiming

TICK_S = 0.002  # longest sleep of the loop: servo integration step and control latency


@dataclass
class Faults:
    """The faults the emulator injects: byte corruption and drops, silent modules, latency."""

    corrupt_rate: float = 0.0  # per byte, both directions
    drop_rate: float = 0.0  # per byte, both directions
    silent: list[int] = field(default_factory=list)  # modules that never answer
    latency_ms: float = 0.0  # extra delay of every reply (adapter, USB)

    def update(self, values: dict) -> None:
        """Set the faults given by name; ValueError on an unknown one or a bad value, and
        then none is set (a request is taken whole or not at all)."""
        checked = {}
        for key, value in values.items():
            if key not in {f.name for f in fields(self)}:
                raise ValueError(f"unknown fault {key!r}")
            if key == "silent":
                value = sorted(int(v) for v in value)
            elif not 0.0 <= float(value) <= (1.0 if key.endswith("rate") else 10_000.0):
                raise ValueError(f"{key} {value} out of range")
            else:
                value = float(value)
            checked[key] = value
        for key, value in checked.items():
            setattr(self, key, value)


@dataclass
class Counters:
    """What the emulator passed, corrupted and dropped, for the control socket's stats."""

    bytes_to_modules: int = 0
    frames_to_modules: int = 0  # non-empty segments sent by the driver
    corrupted_frames_to_modules: int = 0
    corrupted_bytes_to_modules: int = 0  # corrupted or dropped
    replies: int = 0
    corrupted_replies: int = 0
    corrupted_bytes_to_driver: int = 0
    silent_drops: int = 0
    overruns: int = 0  # reply bytes the pty would not take (nobody reading)
    unplugs: int = 0
    replugs: int = 0


class Corrupter:
    """Byte faults on one direction, counting which frames they hit."""

    def __init__(self, rng: random.Random):
        self.rng = rng
        self._dirty = False  # the segment being received has a fault
        self._carry = False  # a fault on a leading delimiter hits the next segment
        self._length = 0

    def apply(self, data: bytes, corrupt: float, drop: float) -> tuple[bytes, int, int, int]:
        """Return (faulty bytes, bytes hit, segments seen, segments hit)."""
        out = bytearray()
        hits = frames = dirty_frames = 0
        rng = self.rng
        for byte in data:
            r = rng.random() if corrupt or drop else 1.0
            hit = r < corrupt + drop
            if hit:
                hits += 1
                if r >= corrupt:
                    pass  # dropped
                else:
                    out.append(byte ^ rng.randrange(1, 256))
            else:
                out.append(byte)
            if byte == 0:
                if self._length:
                    frames += 1
                    dirty_frames += self._dirty or hit
                    self._dirty, self._carry = self._carry, False
                else:
                    self._carry = self._carry or hit
                self._length = 0
            else:
                self._length += 1
                self._dirty = self._dirty or hit or self._carry
                self._carry = False
        return bytes(out), hits, frames, dirty_frames


class Emulator:
    """The module bus emulated on a pseudo-terminal, with a control socket for faults."""

    def __init__(self, args: argparse.Namespace, robot: dict):
        self.timing = BusTiming(baud=args.baud)
        self.limits = ActuatorLimits.from_params(robot)
        self.bus = ModuleBus(
            robot["robot.module_count"],
            self.limits,
            self.timing,
            supply_voltage=robot["supply_voltage"],
            range_m=args.range,
            now=time.monotonic(),
        )
        self.link = Path(args.link) if args.link else None
        self.control_path = Path(args.control) if args.control else None
        self.faults = Faults(args.corrupt_rate, args.drop_rate, list(args.silent), args.latency_ms)
        rng = random.Random(args.seed)
        self.inbound = Corrupter(rng)
        self.outbound = random.Random(rng.random())
        self.counters = Counters()
        self.master: int | None = None
        self.slave: int | None = None
        self.pty_path = ""
        self.rx_clock = 0.0
        self.tx_clock = 0.0
        self.pending: list[tuple[float, int, bytes]] = []
        self._seq = 0
        self.running = True
        self.control: socket.socket | None = None
        self.clients: dict[socket.socket, bytearray] = {}

    # --- the pseudo-terminal -----------------------------------------------------
    def plug(self) -> None:
        """Open a new pseudo-terminal (and its link): the adapter plugged in."""
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self.master, self.slave = master, slave
        self.pty_path = os.ttyname(slave)
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + ".tmp")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self.pty_path)
            tmp.replace(self.link)
        self.rx_clock = self.tx_clock = time.monotonic()
        print(self.pty_path, flush=True)

    def unplug(self) -> None:
        """Close the pseudo-terminal and remove its link: the adapter pulled out."""
        if self.link is not None:
            with contextlib.suppress(FileNotFoundError):
                self.link.unlink()
        for fd in (self.master, self.slave):
            if fd is not None:
                os.close(fd)
        self.master = self.slave = None
        self.pending.clear()
        self.bus.parser.flush()
        self.counters.unplugs += 1

    # --- bytes in and out ----------------------------------------------------------
    def read_requests(self, now: float) -> None:
        """Read the driver's bytes (with the inbound faults) and hand them to the module bus."""
        try:
            data = os.read(self.master, 4096)
        except BlockingIOError:
            return
        except OSError as exc:
            if exc.errno == errno.EIO:  # no process has the slave open; we keep ours
                return
            raise
        if not data:
            return
        c = self.counters
        c.bytes_to_modules += len(data)
        faulty, hits, frames, dirty = self.inbound.apply(
            data, self.faults.corrupt_rate, self.faults.drop_rate
        )
        c.corrupted_bytes_to_modules += hits
        c.frames_to_modules += frames
        c.corrupted_frames_to_modules += dirty
        # Paced: the last byte arrives len * byte_time after the first (or after the
        # previous chunk, if the line is still busy with it).
        self.rx_clock = max(self.rx_clock, now) + len(data) * self.timing.byte_time
        self.bus.step(now)
        for reply in self.bus.receive(faulty, self.rx_clock):
            if reply.module_id in self.faults.silent:
                c.silent_drops += 1
                continue
            self.schedule(reply.start, reply.data)

    def schedule(self, start: float, data: bytes) -> None:
        """Queue a reply for the wire at start, with the configured faults applied."""
        c = self.counters
        c.replies += 1
        out = bytearray()
        hits = 0
        rng = self.outbound
        corrupt, drop = self.faults.corrupt_rate, self.faults.drop_rate
        for byte in data:
            r = rng.random() if corrupt or drop else 1.0
            if r < corrupt:
                out.append(byte ^ rng.randrange(1, 256))
                hits += 1
            elif r < corrupt + drop:
                hits += 1
            else:
                out.append(byte)
        c.corrupted_bytes_to_driver += hits
        c.corrupted_replies += hits > 0
        begin = max(start, self.tx_clock)
        self.tx_clock = begin + len(data) * self.timing.byte_time
        due = self.tx_clock + self.faults.latency_ms * 1e-3
        self._seq += 1
        heapq.heappush(self.pending, (due, self._seq, bytes(out)))

    def write_due(self, now: float) -> None:
        """Write the replies whose time has come."""
        while self.pending and self.pending[0][0] <= now:
            _, _, data = heapq.heappop(self.pending)
            try:
                written = os.write(self.master, data)
            except BlockingIOError:
                written = 0
            self.counters.overruns += len(data) - written

    # --- control socket ----------------------------------------------------------------
    def open_control(self) -> None:
        """Listen on the control socket, if one was asked for."""
        if self.control_path is None:
            return
        with contextlib.suppress(FileNotFoundError):
            self.control_path.unlink()
        self.control = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.control.bind(str(self.control_path))
        self.control.listen(4)
        self.control.setblocking(False)

    def serve_control(self, ready: list) -> None:
        """Accept control clients and answer their complete requests."""
        if self.control is not None and self.control in ready:
            client, _ = self.control.accept()
            client.setblocking(False)
            self.clients[client] = bytearray()
        for client in [c for c in self.clients if c in ready]:
            try:
                data = client.recv(65536)
            except BlockingIOError:
                continue
            if not data:
                self.clients.pop(client).clear()
                client.close()
                continue
            buffer = self.clients[client]
            buffer += data
            while b"\n" in buffer:
                line, _, rest = bytes(buffer).partition(b"\n")
                buffer[:] = rest
                client.setblocking(True)
                client.sendall(json.dumps(self.command(line)).encode() + b"\n")
                client.setblocking(False)

    def command(self, line: bytes) -> dict:
        """Answer one JSON control request."""
        try:
            request = json.loads(line)
            name = request.pop("cmd")
            if name == Command.STATS:
                return {"ok": True, **self.stats()}
            if name == Command.FAULTS:
                self.faults.update(request)
                return {"ok": True, "faults": asdict(self.faults)}
            if name == Command.UNPLUG:
                if self.master is not None:
                    self.unplug()
                return {"ok": True}
            if name == Command.REPLUG:
                if self.master is None:
                    self.plug()
                    self.counters.replugs += 1
                return {"ok": True, "pty": self.pty_path}
            if name == Command.MODULES:
                return {"ok": True, "modules": self.modules()}
            if name == Command.SET:
                return self.set_environment(request)
            if name == Command.CLEAR_APPLIED:
                for module in self.bus.modules:
                    module.applied.clear()
                return {"ok": True}
            return {"ok": False, "error": f"unknown command {name!r}"}
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            return {"ok": False, "error": f"{type(exc).__name__}: {exc}"}

    def set_environment(self, request: dict) -> dict:
        """Set supply voltage, range reading and loads of the modules."""
        for module in self.bus.modules:
            if "supply_voltage" in request:
                module.supply_voltage = float(request["supply_voltage"])
            if "range_m" in request:
                module.range_m = float(request["range_m"])
        for key, attr in (("load_torque", "load_torque"), ("load_force", "load_force")):
            for module_id, value in request.get(key, {}).items():
                setattr(self.bus.module(int(module_id)).servos, attr, float(value))
        return {"ok": True}

    def stats(self) -> dict:
        """The counters and link state, for the control socket."""
        out = asdict(self.counters)
        out.update(
            pty=self.pty_path if self.master is not None else None,
            plugged=self.master is not None,
            frames_received=self.bus.frames_received,
            rx_errors=self.bus.errors_received,
            faults=asdict(self.faults),
            baud=self.timing.baud,
        )
        return out

    def modules(self) -> list[dict]:
        """Each module's state, for the control socket."""
        out = []
        for m in self.bus.modules:
            s = m.servos
            out.append(
                {
                    "id": m.module_id,
                    "revolute": s.revolute,
                    "linear": s.linear,
                    "revolute_setpoint": s.revolute_setpoint,
                    "linear_setpoint": s.linear_setpoint,
                    "torque_on": m.torque_on,
                    "watchdog_hold": m.watchdog_hold,
                    "watchdog_s": m.watchdog_s,
                    "rx_errors": m.rx_errors,
                    "limit_violations": m.limit_violations,
                    "applied": [list(a) for a in m.applied],
                }
            )
        return out

    # --- main loop --------------------------------------------------------------------------
    def run(self) -> None:
        """Serve the bus and the control socket until running is cleared."""
        self.open_control()
        self.plug()
        while self.running:
            now = time.monotonic()
            wait = TICK_S
            if self.pending:
                wait = min(wait, max(0.0, self.pending[0][0] - now))
            watch = [*self.clients]
            if self.control is not None:
                watch.append(self.control)
            if self.master is not None:
                watch.append(self.master)
            try:
                ready, _, _ = select.select(watch, [], [], wait)
            except InterruptedError:
                continue
            now = time.monotonic()
            if self.master is not None and self.master in ready:
                self.read_requests(now)
            if self.master is not None:
                self.write_due(now)
            self.bus.step(now)
            self.serve_control(ready)
        self.close()

    def close(self) -> None:
        """Unplug and close the control socket and its clients."""
        if self.master is not None:
            self.unplug()
        for client in self.clients:
            client.close()
        if self.control is not None:
            self.control.close()
            with contextlib.suppress(FileNotFoundError):
                self.control_path.unlink()


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The emulator's command line."""
    parser = argparse.ArgumentParser(
        prog="bus_emulator", description="The robot's module bus, emulated on a pseudo-terminal."
    )
    parser.add_argument("--baud", type=int, default=DEFAULT_BAUD, help="line rate for pacing")
    parser.add_argument("--link", help="stable symlink to the pty (removed on unplug)")
    parser.add_argument("--control", help="Unix socket for fault injection and inspection")
    parser.add_argument("--corrupt-rate", type=float, default=0.0, help="per-byte corruption")
    parser.add_argument("--drop-rate", type=float, default=0.0, help="per-byte drop")
    parser.add_argument("--silent", type=int, action="append", default=[], help="silent module")
    parser.add_argument("--latency-ms", type=float, default=0.0, help="extra reply latency")
    parser.add_argument("--range", type=float, default=0.2, help="head sensor distance, m")
    parser.add_argument("--seed", type=int, default=None, help="fault random seed")
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="a robot.* parameter or supply_voltage (docs/design.md)",
    )
    args = parser.parse_args(argv)
    for rate in (args.corrupt_rate, args.drop_rate):
        if not 0.0 <= rate <= 1.0:
            parser.error(f"rate {rate} is not in [0, 1]")
    if args.baud <= 0:
        parser.error("--baud must be positive")
    if not math.isfinite(args.range) or args.range < 0:
        parser.error("--range must be a finite distance >= 0")
    return args


def main(argv: list[str] | None = None) -> int:
    """bus_emulator: run the emulator until SIGINT/SIGTERM; return the exit status."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        robot = resolve(dict(parse_assignment(a) for a in args.param), ROBOT)
    except ParameterError as exc:
        print(f"bus_emulator: {exc}", file=sys.stderr)
        return 2
    emulator = Emulator(args, robot)

    def stop(_signum, _frame):
        emulator.running = False

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    emulator.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
