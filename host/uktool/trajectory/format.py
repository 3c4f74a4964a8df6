"""The `.ukt` binary format (protocol/trajectory.md): typed header and segments, encode and decode.

Decoding never raises anything but `TableError`, whatever the bytes.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

from uktool.errors import InputError

MAGIC = b"UKTB"
FORMAT_VERSION = 2  # what encode_table writes and the firmware takes
READ_VERSIONS = (1, 2)  # what decode_table reads: version 1 has one radius for both wheels
RADIUS_DELTA_UM = (-32_768, 32_767)  # the right radius minus the left, an i16 in version 2
HEADER_BYTES = 36
CRC_BYTES = 4
MIN_TABLE_BYTES = HEADER_BYTES + CRC_BYTES
MAX_SHIFT = 40
PERIOD_US_RANGE = (100, 1_000_000)
MAX_TICKS = 2**32 - 1
_HEADER = struct.Struct("<4sBBBBIHhIIIHHHH")
assert _HEADER.size == HEADER_BYTES

SLOPE, CURVE, KEEP, SLOPE_CURVE = 0, 1, 2, 3
KIND_NAMES = ("SLOPE", "CURVE", "KEEP", "SLOPE_CURVE")
_U64 = 2**64


class TableError(InputError):
    """A malformed table; `field` is the name of the check that failed (trajectory.md §8)."""


@dataclass(frozen=True)
class TableHeader:
    """The fixed 36-byte header, without the stream lengths (derived when encoding).

    `wheel_radius_um` is the left wheel's effective radius, and the right wheel's is
    `wheel_radius_um + right_radius_delta_um` (version 2; version 1 tables have delta 0)."""

    period_us: int
    counts_per_rev: int
    wheel_radius_um: int
    track_width_um: int
    total_ticks: int
    slope_shift: int
    curve_shift: int
    right_radius_delta_um: int = 0

    @property
    def wheel_radius_left_um(self) -> int:
        """The left wheel's effective radius, µm."""
        return self.wheel_radius_um

    @property
    def wheel_radius_right_um(self) -> int:
        """The right wheel's effective radius, µm."""
        return self.wheel_radius_um + self.right_radius_delta_um


@dataclass(frozen=True)
class Segment:
    """One segment of one wheel: kind, duration in ticks and the stored (unshifted) payloads."""

    kind: int
    ticks: int
    slope: int = 0  # payload `a` of SLOPE / SLOPE_CURVE, before the slope shift
    curve: int = 0  # payload `b` of CURVE / SLOPE_CURVE, before the curve shift

    def as_json(self) -> dict:
        """The segment as the golden vectors spell it."""
        out: dict = {"kind": KIND_NAMES[self.kind], "ticks": self.ticks}
        if self.kind in (SLOPE, SLOPE_CURVE):
            out["slope"] = self.slope
        if self.kind in (CURVE, SLOPE_CURVE):
            out["curve"] = self.curve
        return out


@dataclass(frozen=True)
class Table:
    """A whole trajectory table: header and one segment list per wheel (index 0 left, 1 right)."""

    header: TableHeader
    left: tuple[Segment, ...]
    right: tuple[Segment, ...]

    def wheel(self, side: str) -> tuple[Segment, ...]:
        """The segments of the wheel named "left" or "right"."""
        return self.left if side == "left" else self.right


# Append the LEB128 encoding of an unsigned integer below 2**64.
def put_uvarint(out: bytearray, value: int) -> None:
    if not 0 <= value < _U64:
        raise ValueError(f"uvarint out of range: {value}")
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)


# Zigzag-map a signed 64-bit integer to an unsigned one.
def zigzag(value: int) -> int:
    if not -(2**63) <= value < 2**63:
        raise ValueError(f"svarint out of range: {value}")
    return ((value << 1) ^ (value >> 63)) & (_U64 - 1)


# Inverse of zigzag.
def unzigzag(u: int) -> int:
    return (u >> 1) ^ -(u & 1)


# Bytes of one segment: header varint then its payloads.
def encode_segment(seg: Segment) -> bytes:
    if seg.kind not in (SLOPE, CURVE, KEEP, SLOPE_CURVE) or not 1 <= seg.ticks <= MAX_TICKS:
        raise ValueError(f"bad segment {seg}")
    out = bytearray()
    put_uvarint(out, (seg.ticks << 2) | seg.kind)
    if seg.kind in (SLOPE, SLOPE_CURVE):
        put_uvarint(out, zigzag(seg.slope))
    if seg.kind in (CURVE, SLOPE_CURVE):
        put_uvarint(out, zigzag(seg.curve))
    return bytes(out)


# Byte length of one segment without building it (for the compiler's cost model).
def segment_size(kind: int, ticks: int, slope: int = 0, curve: int = 0) -> int:
    size = _uvarint_len((ticks << 2) | kind)
    if kind in (SLOPE, SLOPE_CURVE):
        size += _uvarint_len(zigzag(slope))
    if kind in (CURVE, SLOPE_CURVE):
        size += _uvarint_len(zigzag(curve))
    return size


# Number of bytes of the LEB128 encoding of `value`.
def _uvarint_len(value: int) -> int:
    return max(1, (value.bit_length() + 6) // 7)


# The whole .ukt file for a table, CRC included.
def encode_table(table: Table) -> bytes:
    h = table.header
    left = b"".join(encode_segment(s) for s in table.left)
    right = b"".join(encode_segment(s) for s in table.right)
    for side, segs in (("left", table.left), ("right", table.right)):
        if sum(s.ticks for s in segs) != h.total_ticks:
            raise ValueError(f"{side} durations do not sum to total_ticks")
    head = _HEADER.pack(
        MAGIC,
        FORMAT_VERSION,
        HEADER_BYTES,
        h.slope_shift,
        h.curve_shift,
        h.period_us,
        h.counts_per_rev,
        h.right_radius_delta_um,
        h.wheel_radius_um,
        h.track_width_um,
        h.total_ticks,
        len(table.left),
        len(table.right),
        len(left),
        len(right),
    )
    body = head + left + right
    return body + struct.pack("<I", zlib.crc32(body))


# Parse and validate a .ukt file in the order of trajectory.md §8; `source` names it in errors.
def decode_table(data: bytes, source: str = "table") -> Table:
    data = bytes(data)
    if len(data) < MIN_TABLE_BYTES:
        raise TableError(source, "size", f"{len(data)} bytes, a table has at least 40")
    (
        magic,
        version,
        header_bytes,
        slope_shift,
        curve_shift,
        period_us,
        cpr,
        delta_um,
        radius_um,
        track_um,
        total_ticks,
        n_left,
        n_right,
        len_left,
        len_right,
    ) = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise TableError(source, "magic", f"expected b'UKTB', got {magic!r}")
    if version not in READ_VERSIONS or header_bytes != HEADER_BYTES:
        raise TableError(
            source,
            "version",
            f"format {version} with a {header_bytes}-byte header, expected 1 or 2 and 36",
        )
    _check_header(
        source,
        slope_shift,
        curve_shift,
        period_us,
        cpr,
        delta_um if version == 1 else 0,
        radius_um,
        radius_um + delta_um,
        track_um,
        total_ticks,
        n_left,
        n_right,
        len_left,
        len_right,
    )
    expected = MIN_TABLE_BYTES + len_left + len_right
    if len(data) != expected:
        raise TableError(source, "size", f"{len(data)} bytes, the header says {expected}")
    crc_stored = struct.unpack_from("<I", data, expected - CRC_BYTES)[0]
    crc = zlib.crc32(data[: expected - CRC_BYTES])
    if crc != crc_stored:
        raise TableError(source, "crc", f"CRC32 is 0x{crc:08x}, the table says 0x{crc_stored:08x}")
    header = TableHeader(
        period_us,
        cpr,
        radius_um,
        track_um,
        total_ticks,
        slope_shift,
        curve_shift,
        delta_um if version == 2 else 0,
    )
    start = HEADER_BYTES
    left = _decode_stream(source, "left", data[start : start + len_left], n_left, total_ticks)
    start += len_left
    right = _decode_stream(source, "right", data[start : start + len_right], n_right, total_ticks)
    return Table(header, left, right)


# Decode a table as the device checks it: only this format version (the firmware refuses a
# version 1 table; the host converts one before an upload).
def decode_device_table(data: bytes, source: str = "table") -> Table:
    data = bytes(data)
    if len(data) >= MIN_TABLE_BYTES and data[:4] == MAGIC and data[4] != FORMAT_VERSION:
        raise TableError(
            source, "version", f"format {data[4]}, the device takes {FORMAT_VERSION} only"
        )
    return decode_table(data, source)


# Range checks of the header fields (trajectory.md §2), raising the `header` error.
def _check_header(
    source: str,
    slope_shift: int,
    curve_shift: int,
    period_us: int,
    cpr: int,
    reserved: int,
    radius_um: int,
    right_radius_um: int,
    track_um: int,
    total_ticks: int,
    n_left: int,
    n_right: int,
    len_left: int,
    len_right: int,
) -> None:
    checks = (
        ("slope_shift", slope_shift <= MAX_SHIFT, f"{slope_shift} > {MAX_SHIFT}"),
        ("curve_shift", curve_shift <= MAX_SHIFT, f"{curve_shift} > {MAX_SHIFT}"),
        (
            "period_us",
            PERIOD_US_RANGE[0] <= period_us <= PERIOD_US_RANGE[1],
            f"{period_us} outside 100..1000000",
        ),
        ("counts_per_rev", cpr >= 1, "0"),
        ("reserved", reserved == 0, f"{reserved}, must be 0"),
        ("wheel_radius_um", radius_um >= 1, "0"),
        (
            "right_radius_delta_um",
            right_radius_um >= 1,
            f"{right_radius_um - radius_um}: the right radius is not > 0",
        ),
        ("track_width_um", track_um >= 1, "0"),
        ("total_ticks", total_ticks >= 1, "0"),
        ("left_segments", n_left >= 1, "0"),
        ("right_segments", n_right >= 1, "0"),
        ("left_bytes", len_left >= 1, "0"),
        ("right_bytes", len_right >= 1, "0"),
    )
    for name, ok, problem in checks:
        if not ok:
            raise TableError(source, "header", f"{name} is {problem}")


# Decode one wheel's stream of `count` segments that must fill `stream` and last `total_ticks`.
def _decode_stream(
    source: str, side: str, stream: bytes, count: int, total_ticks: int
) -> tuple[Segment, ...]:
    pos = 0
    segments = []
    for index in range(count):
        where = f"{side} segment {index}"
        h, pos = _get_uvarint(source, where, stream, pos)
        kind, ticks = h & 3, h >> 2
        if not 1 <= ticks <= MAX_TICKS:
            raise TableError(source, "duration", f"{where} lasts {ticks} ticks")
        slope = curve = 0
        if kind in (SLOPE, SLOPE_CURVE):
            u, pos = _get_uvarint(source, where, stream, pos)
            slope = unzigzag(u)
        if kind in (CURVE, SLOPE_CURVE):
            u, pos = _get_uvarint(source, where, stream, pos)
            curve = unzigzag(u)
        segments.append(Segment(kind, ticks, slope, curve))
    if pos != len(stream):
        raise TableError(
            source,
            "stream_length",
            f"{side} stream: {count} segments use {pos} of {len(stream)} bytes",
        )
    total = sum(s.ticks for s in segments)
    if total != total_ticks:
        raise TableError(
            source, "duration", f"{side} segments last {total} ticks, the header says {total_ticks}"
        )
    return tuple(segments)


# Read one LEB128 varint at `pos`; returns (value, next position).
def _get_uvarint(source: str, where: str, stream: bytes, pos: int) -> tuple[int, int]:
    value = 0
    for i in range(10):
        if pos + i >= len(stream):
            raise TableError(source, "varint", f"{where}: varint runs past the end of the stream")
        byte = stream[pos + i]
        value |= (byte & 0x7F) << (7 * i)
        if not byte & 0x80:
            if value >= _U64:
                raise TableError(source, "varint", f"{where}: varint exceeds 2^64 - 1")
            return value, pos + i + 1
    raise TableError(source, "varint", f"{where}: varint longer than 10 bytes")
