"""CRC-16/BUYPASS, the CRC of Dynamixel Protocol 2.0.

Parameters (Rocksoft model): width 16, poly 0x8005, init 0x0000, refin false,
refout false, xorout 0x0000, check 0xFEE8 (the CRC of b"123456789"). A 256-entry
table of uint16 (512 bytes) sits in the ATmega16's flash (PROGMEM); the update
per byte is `crc = (crc << 8) ^ TABLE[(crc >> 8) ^ byte]`.
"""

from __future__ import annotations

POLY = 0x8005
INIT = 0x0000
CHECK = 0xFEE8


def _table() -> tuple[int, ...]:
    table = []
    for index in range(256):
        crc = index << 8
        for _ in range(8):
            crc = ((crc << 1) ^ POLY) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


TABLE = _table()


def crc16(data: bytes | bytearray | memoryview, crc: int = INIT) -> int:
    """CRC-16/BUYPASS of data, continuing from crc."""
    table = TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[(crc >> 8) ^ byte]
    return crc


def crc16_bitwise(data: bytes | bytearray | memoryview, crc: int = INIT) -> int:
    """The same CRC computed bit by bit: an independent check of the table."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ POLY) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc
