"""The PC side of the module bus: transactions with retries over a serial port.

Bus takes an open port (anything with pyserial's write / read / in_waiting,
e.g. what serial.serial_for_url returns) and owns no thread: the caller runs
cycles at its own rate. Every failure is counted in BusStats and surfaces as
a ProtocolError subtype; a port failure (unplugged adapter) is LinkDown.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import serial

from snake_driver import protocol as p
from snake_driver.errors import (
    BusTimeout,
    CrcError,
    FramingError,
    LinkDown,
    ModuleError,
    ProtocolError,
)
from snake_driver.framing import BROADCAST_ID, Frame, StreamParser, encode_frame
from snake_driver.timing import BusTiming

POLL_S = 0.001  # read timeout of the port: how long one read waits for a first byte


@dataclass
class ModuleStats:
    """Per-module counts of replies, misses and retries."""

    replies: int = 0  # valid replies
    missed: int = 0  # cycles whose state could not be read, retries included
    retries: int = 0
    consecutive_missed: int = 0


@dataclass
class BusStats:
    """Counts and round-trip times of the bus over the driver's life."""

    cycles: int = 0
    replies: int = 0
    crc_errors: int = 0
    framing_errors: int = 0  # bad COBS / length / size, truncated frames
    timeouts: int = 0  # expected replies that did not arrive valid in time
    retries: int = 0
    module_errors: int = 0  # status packets with error bits
    stray_frames: int = 0  # valid frames nobody waited for (late replies)
    rtt_last: float = 0.0
    rtt_max: float = 0.0
    rtt_sum: float = 0.0
    rtt_count: int = 0
    modules: dict[int, ModuleStats] = field(default_factory=dict)

    def module(self, module_id: int) -> ModuleStats:
        """The counts of one module (created on first use)."""
        return self.modules.setdefault(module_id, ModuleStats())

    @property
    def bad_frames(self) -> int:
        """Frames dropped for a bad CRC or framing."""
        return self.crc_errors + self.framing_errors

    def record_rtt(self, rtt: float) -> None:
        """Count one cycle's round-trip time."""
        self.rtt_last = rtt
        self.rtt_max = max(self.rtt_max, rtt)
        self.rtt_sum += rtt
        self.rtt_count += 1


@dataclass(frozen=True)
class CycleResult:
    """What one bus cycle read: the states, the modules that did not answer, the RTT."""

    states: dict[int, p.ModuleState]  # valid states read this cycle
    missing: tuple[int, ...]  # modules whose state could not be read (after retries)
    rtt: float  # from writing the frames to the last sync-read reply


class Bus:
    """The module bus on a serial port: frames out, replies in, with timeouts and retries."""

    def __init__(
        self,
        port,
        timing: BusTiming | None = None,
        reply_margin_s: float = 0.01,
        retries: int = 2,
        stats: BusStats | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.port = port
        self.timing = timing or BusTiming()
        self.reply_margin_s = reply_margin_s
        self.retries = retries
        self.clock = clock
        self.parser = StreamParser()
        self.stats = stats if stats is not None else BusStats()

    # --- port access ------------------------------------------------------------
    def _write(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except (serial.SerialException, OSError) as exc:
            raise LinkDown(f"write failed: {exc}") from exc

    def _read_some(self) -> bytes:
        try:
            waiting = self.port.in_waiting
            return self.port.read(waiting if waiting else 1)
        except (serial.SerialException, OSError) as exc:
            raise LinkDown(f"read failed: {exc}") from exc

    def _count(self, error: ProtocolError) -> None:
        if isinstance(error, CrcError):
            self.stats.crc_errors += 1
        elif isinstance(error, FramingError):
            self.stats.framing_errors += 1

    def drain(self) -> None:
        """Discard what arrived outside a transaction (late replies, noise), counting it."""
        try:
            waiting = self.port.in_waiting
            data = self.port.read(waiting) if waiting else b""
        except (serial.SerialException, OSError) as exc:
            raise LinkDown(f"read failed: {exc}") from exc
        # No flush: a frame still arriving completes on its own, and a truncated
        # one is ended by the next frame's leading delimiter.
        for event in self.parser.feed(data):
            if isinstance(event, ProtocolError):
                self._count(event)
            else:
                self.stats.stray_frames += 1

    # --- transactions -------------------------------------------------------------
    def exchange(self, data: bytes, expect: Sequence[int], window_s: float) -> dict[int, Frame]:
        """Write data and collect one status packet from each id in expect.

        window_s: from the end of the request to the end of the last reply on
        the wire; the deadline adds the request's own wire time and the margin.
        Returns what arrived; missing ids are counted as timeouts by callers.
        """
        self.drain()
        sent = self.clock()
        self._write(data)
        deadline = sent + len(data) * self.timing.byte_time + window_s + self.reply_margin_s
        pending = set(expect)
        got: dict[int, Frame] = {}
        while pending and self.clock() < deadline:
            for event in self.parser.feed(self._read_some()):
                if isinstance(event, ProtocolError):
                    self._count(event)
                elif event.instruction == p.Instruction.STATUS and event.module_id in pending:
                    pending.discard(event.module_id)
                    got[event.module_id] = event
                else:
                    self.stats.stray_frames += 1
        return got

    def request(self, frame: Frame) -> Frame:
        """A unicast request and its status packet, retried; BusTimeout if none comes."""
        slot = (
            self.timing.ping_slot_time
            if frame.instruction == p.Instruction.PING
            else self.timing.slot_time
        )
        data = encode_frame(frame)
        for attempt in range(self.retries + 1):
            if attempt:
                self.stats.retries += 1
            reply = self.exchange(data, [frame.module_id], self.timing.reply_start(1, slot)).get(
                frame.module_id
            )
            if reply is not None:
                self.stats.replies += 1
                return reply
            self.stats.timeouts += 1
        raise BusTimeout([frame.module_id], self.timing.reply_start(1, slot) + self.reply_margin_s)

    def broadcast(self, frame: Frame) -> None:
        """A request to every module (0xFE); no module answers it."""
        if frame.module_id != BROADCAST_ID:
            raise FramingError("broadcast() needs a frame addressed to 0xFE")
        self.drain()
        self._write(encode_frame(frame))

    def ping(self, module_id: int) -> p.Identity:
        """The identity of a module (PING and its reply)."""
        return p.decode_identity(self.request(p.ping(module_id)))

    def command(self, frame: Frame) -> None:
        """A unicast instruction acknowledged by an empty status packet."""
        p.check_ack(self.request(frame))

    def read_state(self, module_id: int) -> p.ModuleState:
        """The state of one module (READ_STATE and its reply)."""
        return p.decode_state(self.request(p.read_state(module_id)))

    def cycle(self, setpoints: Sequence[p.Setpoint], read_ids: Sequence[int]) -> CycleResult:
        """One bus cycle: the setpoint frame, one sync read, unicast retries for gaps."""
        self.stats.cycles += 1
        data = b""
        if setpoints:
            data += encode_frame(p.sync_write(setpoints))
        data += encode_frame(p.sync_read(read_ids))
        started = self.clock()
        frames = self.exchange(data, read_ids, self.timing.sync_read_window(len(read_ids)))
        rtt = self.clock() - started
        states: dict[int, p.ModuleState] = {}
        for module_id in read_ids:
            frame = frames.get(module_id)
            state = self._decode(frame) if frame is not None else None
            if state is None:
                self.stats.timeouts += 1
                state = self._retry(module_id)
            else:
                self.stats.replies += 1
            stats = self.stats.module(module_id)
            if state is None:
                stats.missed += 1
                stats.consecutive_missed += 1
            else:
                stats.replies += 1
                stats.consecutive_missed = 0
                states[module_id] = state
        if len(frames) == len(read_ids):
            self.stats.record_rtt(rtt)
        missing = tuple(i for i in read_ids if i not in states)
        return CycleResult(states, missing, rtt)

    def _decode(self, frame: Frame) -> p.ModuleState | None:
        try:
            return p.decode_state(frame)
        except ModuleError:
            self.stats.module_errors += 1
        except FramingError:
            self.stats.framing_errors += 1
        return None

    def _retry(self, module_id: int) -> p.ModuleState | None:
        data = encode_frame(p.read_state(module_id))
        window = self.timing.reply_start(1)
        for _ in range(self.retries):
            self.stats.retries += 1
            self.stats.module(module_id).retries += 1
            frame = self.exchange(data, [module_id], window).get(module_id)
            state = self._decode(frame) if frame is not None else None
            if state is not None:
                self.stats.replies += 1
                return state
            self.stats.timeouts += 1
        return None
