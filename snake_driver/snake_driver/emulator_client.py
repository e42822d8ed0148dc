"""Client of the bus_emulator control socket (one JSON object per line each way)."""

from __future__ import annotations

import json
import socket
from enum import StrEnum


class Command(StrEnum):
    """The control socket's commands (the "cmd" of a request; docs/bus_driver.md)."""

    STATS = "stats"  # the counters and link state
    FAULTS = "faults"  # set faults by name, answer the faults in force
    UNPLUG = "unplug"  # pull the adapter out
    REPLUG = "replug"  # plug it in again, answer the new pty
    MODULES = "modules"  # each module's state
    SET = "set"  # supply voltage, range reading, loads
    CLEAR_APPLIED = "clear_applied"  # forget the setpoints the modules applied


class EmulatorControlError(RuntimeError):
    """The emulator refused a control command."""


class EmulatorControl:
    """A client of the emulator's control socket (JSON requests, one per line)."""

    def __init__(self, path: str, timeout: float = 5.0):
        self.path = path
        self.timeout = timeout

    def request(self, cmd: str, **fields) -> dict:
        """Send one request and return its answer; EmulatorControlError on failure,
        ValueError (nothing sent) for a command that is not a Command."""
        cmd = Command(cmd)
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
            sock.settimeout(self.timeout)
            sock.connect(self.path)
            sock.sendall(json.dumps({"cmd": cmd, **fields}).encode() + b"\n")
            buffer = b""
            while not buffer.endswith(b"\n"):
                chunk = sock.recv(65536)
                if not chunk:
                    raise EmulatorControlError(f"emulator closed the control socket on {cmd!r}")
                buffer += chunk
        reply = json.loads(buffer)
        if not reply.pop("ok", False):
            raise EmulatorControlError(reply.get("error", f"{cmd!r} failed"))
        return reply

    def stats(self) -> dict:
        """The emulator's counters."""
        return self.request(Command.STATS)

    def modules(self) -> list[dict]:
        """Each emulated module's state."""
        return self.request(Command.MODULES)["modules"]

    def faults(self, **faults) -> dict:
        """Set faults by name; the faults now in force."""
        return self.request(Command.FAULTS, **faults)["faults"]

    def unplug(self) -> None:
        """Pull the adapter out."""
        self.request(Command.UNPLUG)

    def replug(self) -> str:
        """Plug the adapter in again; the new pty's path."""
        return self.request(Command.REPLUG)["pty"]
