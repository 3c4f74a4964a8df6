"""CRC-16/MCRF4XX for frames (avr-libc's _crc_ccitt_update) and CRC-32 for tables (zlib's)."""

from __future__ import annotations

import zlib


# The 256-entry table of the reflected polynomial 0x8408.
def _crc16_table() -> tuple[int, ...]:
    table = []
    for n in range(256):
        crc = n
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
        table.append(crc)
    return tuple(table)


_TABLE16 = _crc16_table()


# CRC-16/MCRF4XX of `data`, continuing from `crc` (init 0xFFFF, no final XOR).
def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX: check value 0x6F91 for b"123456789"."""
    for byte in data:
        crc = (crc >> 8) ^ _TABLE16[(crc ^ byte) & 0xFF]
    return crc


# CRC-32/ISO-HDLC (the zlib / Ethernet CRC) of `data`, continuing from `crc`.
def crc32(data: bytes, crc: int = 0) -> int:
    """CRC-32 as zlib computes it: check value 0xCBF43926 for b"123456789"."""
    return zlib.crc32(data, crc) & 0xFFFFFFFF


# The CRC-32 that names a trajectory table: over every byte but the last four, which hold it
# (protocol/trajectory.md §1). UPLOAD_BEGIN, STATUS and RUN all carry this value.
def table_crc32(table: bytes) -> int:
    """CRC-32 of table[:-4], i.e. the value stored in the table's own last four bytes."""
    return crc32(table[:-4])
