"""Wire time of the bus cycle, from the frame sizes of the protocol.

UART 8N1: 10 bit times per byte. A full cycle for N modules at baud B is one
sync write (all setpoints), one sync read request, the modules' return delay
and N reply slots (each a state packet plus a guard gap):

    T_cycle(N, B) = 10/B * [W(9N) + W(N) + N (W(19) + g)] + t_rd
                  = 10/B * (16 + N (37 + g)) + t_rd

with W(p) = p + 8 the wire size of a frame with p parameter bytes, g the guard
in byte times and t_rd the return delay. N = 8, g = 2, t_rd = 100 us:
3.38 ms at 1 Mbaud (296 cycles/s), 28.6 ms at 115200 baud (35 cycles/s).
"""

from __future__ import annotations

from dataclasses import dataclass

from snake_driver.framing import wire_size
from snake_driver.protocol import IDENTITY_SIZE, SETPOINT_SIZE, STATE_SIZE

BITS_PER_BYTE = 10
DEFAULT_BAUD = 1_000_000
RETURN_DELAY_S = 100e-6  # a module starts slot 0 this long after a request's last byte
GUARD_BYTES = 2  # idle byte times between reply slots (driver enable/disable, clock skew)
# Baud rates an ATmega16 at 16 MHz makes exactly (UBRR = 16e6 / (16 B) - 1 integral,
# or with U2X / (8 B)); 115200 is 2.1 % off with U2X, still inside the UART's tolerance.
EXACT_BAUDS = (250_000, 500_000, 1_000_000)


@dataclass(frozen=True)
class BusTiming:
    """Wire timing of the bus at a baud rate: byte, frame and reply slot times."""

    baud: int = DEFAULT_BAUD
    return_delay_s: float = RETURN_DELAY_S
    guard_bytes: int = GUARD_BYTES

    @property
    def byte_time(self) -> float:
        """Seconds per byte on the wire."""
        return BITS_PER_BYTE / self.baud

    def frame_time(self, param_count: int) -> float:
        """Seconds a frame with param_count parameter bytes takes."""
        return wire_size(param_count) * self.byte_time

    @property
    def slot_time(self) -> float:
        """One reply slot of a sync read: a state packet and the guard."""
        return (wire_size(STATE_SIZE) + self.guard_bytes) * self.byte_time

    @property
    def ping_slot_time(self) -> float:
        """One reply slot of a ping: an identity packet and the guard."""
        return (wire_size(IDENTITY_SIZE) + self.guard_bytes) * self.byte_time

    def reply_start(self, slot: int, slot_time: float | None = None) -> float:
        """Start of reply slot `slot`, after the last byte of the request."""
        return self.return_delay_s + slot * (self.slot_time if slot_time is None else slot_time)

    def sync_read_window(self, modules: int) -> float:
        """From the end of a sync read request to the end of the last reply."""
        return self.return_delay_s + modules * self.slot_time

    def setpoint_frame_time(self, modules: int) -> float:
        """Seconds the sync write of `modules` setpoints takes."""
        return self.frame_time(modules * SETPOINT_SIZE)

    def cycle_time(self, modules: int) -> float:
        """Wire time of one full cycle: setpoints out, states back."""
        return (
            self.setpoint_frame_time(modules)
            + self.frame_time(modules)
            + self.sync_read_window(modules)
        )

    def max_cycle_rate(self, modules: int) -> float:
        """The highest cycle rate for `modules` modules, Hz."""
        return 1.0 / self.cycle_time(modules)
