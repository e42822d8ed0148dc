"""Client of the bus_emulator control socket (one JSON object per line each way)."""

from __future__ import annotations

import json
import socket


class EmulatorControlError(RuntimeError):
    """The emulator refused a control command."""


class EmulatorControl:
    """A client of the emulator's control socket (JSON requests, one per line)."""

    def __init__(self, path: str, timeout: float = 5.0):
        self.path = path
        self.timeout = timeout

    def request(self, cmd: str, **fields) -> dict:
        """Send one request and return its answer; EmulatorControlError on failure."""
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
        return self.request("stats")

    def modules(self) -> list[dict]:
        """Each emulated module's state."""
        return self.request("modules")["modules"]

    def faults(self, **faults) -> dict:
        """Set faults by name; the faults now in force."""
        return self.request("faults", **faults)["faults"]

    def unplug(self) -> None:
        """Pull the adapter out."""
        self.request("unplug")

    def replug(self) -> str:
        """Plug the adapter in again; the new pty's path."""
        return self.request("replug")["pty"]
