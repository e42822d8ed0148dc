"""The time the live view gives its clients, and the log time of what it forwards.

The server advertises Foxglove's Time capability, so a client's clock is the server's. While the
graph runs on a simulated clock (kinematic_sim in fast mode publishes /clock), that is the
latest /clock and the messages are stamped with it, so the plots' axes are sim time like the
messages' headers; without /clock it is wall time. A clock that goes back (a new simulation
started) is reported, so the node can tell the clients to drop what they have buffered.
"""

from __future__ import annotations

from enum import StrEnum

from snake_common.stamps import cdr_stamp_ns


class TimeSource(StrEnum):
    """live_view.time_source: /clock whenever one runs, or always the wall clock."""

    AUTO = "auto"
    WALL = "wall"


AUTO, WALL = TimeSource
SOURCES = tuple(s.value for s in TimeSource)


def clock_ns_from_cdr(data: bytes) -> int:
    """The time in a serialized rosgraph_msgs/Clock in nanoseconds (snake_common.stamps'
    CDR reader); ValueError when the bytes are no such message or the clock is before 0."""
    ns = cdr_stamp_ns(data)
    if ns < 0:
        raise ValueError(f"clock before the epoch: {ns} ns")
    return ns


class ServerTime:
    """Server time from /clock when there is one (source auto), otherwise wall time.

    Pure: every call passes the wall time it happens at (ns), nothing reads a clock.
    Broadcasts are throttled to one per min_interval_ns of wall time; a client needs no more.
    """

    def __init__(self, source: str = AUTO, min_interval_ns: int = 20_000_000):
        if source not in SOURCES:
            raise ValueError(f"time source {source!r} is not one of {SOURCES}")
        self.source = source
        self.min_interval_ns = min_interval_ns
        self.clock_ns: int | None = None  # latest /clock, None while the graph has none
        self._last_sent: int | None = None  # the server time last broadcast
        self._sent_at = -(2**63)  # wall time of that broadcast

    @property
    def simulated(self) -> bool:
        """Whether the graph has a /clock (server time is sim time)."""
        return self.clock_ns is not None

    def on_clock(self, clock_ns: int, wall_ns: int) -> tuple[int | None, bool]:
        """A /clock message: (time to broadcast or None when throttled, clock went back)."""
        if self.source == WALL:
            return None, False
        back = self._last_sent is not None and clock_ns < self._last_sent
        self.clock_ns = clock_ns
        return self._send(clock_ns, wall_ns, force=back), back

    def on_tick(self, wall_ns: int) -> int | None:
        """A periodic tick: the wall time to broadcast while there is no /clock."""
        if self.simulated:
            return None
        return self._send(wall_ns, wall_ns, force=False)

    def clock_lost(self) -> None:
        """The /clock topic lost its publisher: back to wall time."""
        self.clock_ns = None

    def log_time(self, received_ns: int) -> int:
        """The log time of a message received at received_ns (wall): the server's time."""
        return received_ns if self.clock_ns is None else self.clock_ns

    def _send(self, server_ns: int, wall_ns: int, force: bool) -> int | None:
        if not force and wall_ns - self._sent_at < self.min_interval_ns:
            return None
        self._last_sent = server_ns
        self._sent_at = wall_ns
        return server_ns
