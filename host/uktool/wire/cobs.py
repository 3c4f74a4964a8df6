"""Consistent Overhead Byte Stuffing: removes every 0x00 from a frame body, one byte of overhead."""

from __future__ import annotations

from uktool.wire.errors import CobsError


# Encode bytes so that the result contains no zero byte.
def encode(data: bytes) -> bytes:
    """COBS-encode `data` (the delimiter is not added)."""
    out = bytearray()
    block = bytearray()
    full = False  # the last block emitted was a full 254-byte one (code 0xFF, no implied zero)
    for byte in data:
        full = False
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
                full = True
    if not full:
        out.append(len(block) + 1)
        out += block
    return bytes(out)


# Decode one COBS frame (without its delimiter); raises CobsError if it is malformed.
def decode(data: bytes) -> bytes:
    """Inverse of encode(); every malformed input raises CobsError."""
    out = bytearray()
    i, n = 0, len(data)
    if n == 0:
        raise CobsError("empty COBS frame")
    while i < n:
        code = data[i]
        if code == 0:
            raise CobsError(f"zero byte inside a COBS frame at offset {i}")
        end = i + code
        if end > n:
            raise CobsError(f"COBS block at offset {i} runs {end - n} bytes past the frame end")
        block = data[i + 1 : end]
        if 0 in block:
            raise CobsError(f"zero byte inside a COBS frame at offset {i + 1 + block.index(0)}")
        out += block
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)
