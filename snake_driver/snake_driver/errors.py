"""The driver's exception hierarchy: every failure on the module bus is a ProtocolError.

Callers catch the narrowest type they can act on (a CrcError is retried, a
LinkDown starts a reconnect) and the root type at the boundary.
"""

from __future__ import annotations

import enum


class ProtocolError(Exception):
    """Root of every module-bus error."""


class FramingError(ProtocolError):
    """Bytes that do not form a frame: bad COBS, wrong length, oversize, truncated."""


class CrcError(ProtocolError):
    """A frame whose CRC-16 does not match its contents."""

    def __init__(self, expected: int, received: int):
        super().__init__(f"CRC mismatch: computed 0x{expected:04X}, frame carries 0x{received:04X}")
        self.expected = expected
        self.received = received


class EncodeError(ProtocolError, ValueError):
    """A value that the wire format cannot carry (out of the encodable range, NaN)."""


class BusTimeout(ProtocolError, TimeoutError):
    """An expected reply did not arrive within its timeout."""

    def __init__(self, module_ids, timeout_s: float):
        ids = ", ".join(str(i) for i in module_ids)
        super().__init__(f"no valid reply from module(s) {ids} within {timeout_s * 1e3:.1f} ms")
        self.module_ids = tuple(module_ids)
        self.timeout_s = timeout_s


class ModuleError(ProtocolError):
    """A module answered with error bits set in its status packet."""

    def __init__(self, module_id: int, error: int):
        # error is a protocol.ErrorBits flag (named by its own members; errors.py
        # imports nothing from protocol, which raises these) or a plain int.
        members = type(error) if isinstance(error, enum.Flag) else ()
        names = ", ".join(f.name for f in members if error & f) or f"0x{int(error):02X}"
        super().__init__(f"module {module_id} reports {names}")
        self.module_id = module_id
        self.error = error


class LinkDown(ProtocolError):
    """The serial port failed (adapter unplugged, device gone, port closed)."""
