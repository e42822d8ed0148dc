"""Frames on the wire: COBS between 0x00 delimiters, length, instruction, CRC-16.

A payload (what COBS encodes) is

    ID | LEN | INST | PARAMS (LEN - 3 bytes) | CRC_L | CRC_H

with CRC-16/BUYPASS over ID..PARAMS, little-endian. On the wire a frame is
0x00, COBS(payload), 0x00: COBS removes every 0x00 from the payload, so a
delimiter can never be confused with data (Dynamixel 2.0 gets the same from
byte stuffing, but stuffing makes the wire length data-dependent and our reply
time slots need fixed lengths). A payload is at most 254 bytes, one COBS block,
so the overhead is exactly 3 bytes. The leading delimiter ends any garbage
before a frame, so line noise between frames never costs the next frame.

Everything here is pure: bytes in, frames or typed errors out. StreamParser is
what a receiver (module firmware or driver) runs on the byte stream.
"""

from __future__ import annotations

from dataclasses import dataclass

from snake_driver.crc import crc16
from snake_driver.errors import CrcError, FramingError, ProtocolError

DELIMITER = 0x00
MAX_PAYLOAD = 254  # one COBS block: the encoded size is payload + 1
HEADER_SIZE = 3  # ID, LEN, INST
CRC_SIZE = 2
MIN_PAYLOAD = HEADER_SIZE + CRC_SIZE
MAX_PARAMS = MAX_PAYLOAD - MIN_PAYLOAD
WIRE_OVERHEAD = 3  # two delimiters and the COBS code byte
MAX_WIRE = MAX_PAYLOAD + WIRE_OVERHEAD
BROADCAST_ID = 0xFE


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing of data (at most MAX_PAYLOAD bytes)."""
    if len(data) > MAX_PAYLOAD:
        raise FramingError(f"payload of {len(data)} bytes exceeds {MAX_PAYLOAD}")
    out = bytearray([0])
    code_at = 0
    code = 1
    for byte in data:
        if byte == 0:
            out[code_at] = code
            code_at = len(out)
            out.append(0)
            code = 1
        else:
            out.append(byte)
            code += 1
    out[code_at] = code
    return bytes(out)


def cobs_decode(data: bytes | bytearray) -> bytes:
    """Inverse of cobs_encode; FramingError if data is not valid COBS."""
    out = bytearray()
    index = 0
    size = len(data)
    while index < size:
        code = data[index]
        if code == 0:
            raise FramingError("COBS data contains a 0x00")
        end = index + code
        if end > size:
            raise FramingError("COBS block runs past the end of the frame")
        block = data[index + 1 : end]
        if 0 in block:
            raise FramingError("COBS data contains a 0x00")
        out += block
        index = end
        if code != 0xFF and index < size:
            out.append(0)
    return bytes(out)


@dataclass(frozen=True)
class Frame:
    """One packet: addressee (requests) or sender (status), instruction, parameters."""

    module_id: int
    instruction: int
    params: bytes = b""

    def payload(self) -> bytes:
        """The frame's bytes before COBS: id, length, instruction, params, CRC."""
        if not 0 <= self.module_id <= 0xFF or not 0 <= self.instruction <= 0xFF:
            raise FramingError(f"id {self.module_id} / instruction {self.instruction} not a byte")
        if len(self.params) > MAX_PARAMS:
            raise FramingError(f"{len(self.params)} parameter bytes exceed {MAX_PARAMS}")
        head = bytes((self.module_id, len(self.params) + 3, self.instruction)) + bytes(self.params)
        return head + crc16(head).to_bytes(2, "little")


def encode_frame(frame: Frame) -> bytes:
    """The bytes of frame on the wire, delimiters included."""
    return bytes((DELIMITER,)) + cobs_encode(frame.payload()) + bytes((DELIMITER,))


def wire_size(param_count: int) -> int:
    """Bytes on the wire of a frame with param_count parameter bytes."""
    return param_count + MIN_PAYLOAD + WIRE_OVERHEAD


def decode_payload(payload: bytes) -> Frame:
    """A Frame from a decoded (un-COBSed) payload, or FramingError / CrcError."""
    if len(payload) < MIN_PAYLOAD:
        raise FramingError(f"runt frame of {len(payload)} bytes")
    length = payload[1]
    if length + 2 != len(payload):
        raise FramingError(f"length field {length} does not match {len(payload)} payload bytes")
    body = payload[:-CRC_SIZE]
    received = int.from_bytes(payload[-CRC_SIZE:], "little")
    computed = crc16(body)
    if computed != received:
        raise CrcError(computed, received)
    return Frame(payload[0], payload[2], bytes(payload[HEADER_SIZE:-CRC_SIZE]))


def decode_segment(segment: bytes | bytearray) -> Frame:
    """A Frame from the bytes between two delimiters."""
    if len(segment) > MAX_PAYLOAD + 1:
        raise FramingError(f"segment of {len(segment)} bytes exceeds {MAX_PAYLOAD + 1}")
    return decode_payload(cobs_decode(segment))


class StreamParser:
    """Split a byte stream into frames; every bad segment becomes one error.

    feed() returns, in stream order, a Frame for each valid frame and a
    ProtocolError (FramingError or CrcError, not raised) for each segment that
    is not one, so a caller can count them and carry on. The buffer is bounded
    by MAX_WIRE as a firmware's would be: a segment that grows past it is
    reported once and skipped up to the next delimiter.
    """

    def __init__(self) -> None:
        self._segment = bytearray()
        self._overflow = False

    @property
    def pending(self) -> int:
        """Bytes of an unfinished segment."""
        return len(self._segment)

    def feed(self, data: bytes | bytearray) -> list[Frame | ProtocolError]:
        """The frames (and errors) completed by the bytes received."""
        data = bytes(data)
        events: list[Frame | ProtocolError] = []
        segment = self._segment
        start = 0
        while True:
            end = data.find(DELIMITER, start)
            chunk = data[start:] if end < 0 else data[start:end]
            if not self._overflow:
                segment += chunk
                if len(segment) > MAX_PAYLOAD + 1:
                    self._overflow = True
                    segment.clear()
                    events.append(FramingError("no delimiter within the maximum frame size"))
            if end < 0:
                break
            if not self._overflow and segment:
                try:
                    events.append(decode_segment(segment))
                except ProtocolError as exc:
                    events.append(exc)
            segment.clear()
            self._overflow = False
            start = end + 1
        return events

    def flush(self) -> list[ProtocolError]:
        """End of a receive window: an unfinished segment is a truncated frame."""
        had = bool(self._segment) and not self._overflow
        self._segment.clear()
        self._overflow = False
        return [FramingError("truncated frame (no closing delimiter)")] if had else []
