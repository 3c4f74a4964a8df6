"""The `.ukt` binary format (protocol/trajectory.md): typed header and segments, encode and decode.

`encode_table` writes version 3: a varint header and one bit-packed stream of exp-Golomb codes in
which both wheels' segments are interleaved in time order. `decode_table` also reads versions 1
and 2 (the 36-byte header and one LEB128 byte stream per wheel). `StreamDecoder` decodes a
version 3 table from bytes fed as they arrive. Decoding never raises anything but `TableError`,
whatever the bytes.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from uktool.errors import InputError

MAGIC = b"UKTB"
FORMAT_VERSION = 3  # what encode_table writes and the firmware takes
READ_VERSIONS = (1, 2, 3)  # what decode_table reads: version 1 has one radius for both wheels
DEVICE_VERSIONS = (FORMAT_VERSION,)
RADIUS_DELTA_UM = (-32_768, 32_767)  # the right radius minus the left, an i16
CRC_BYTES = 4
MIN_HEADER_BYTES = 15  # version 3: 9 fixed bytes and six one-byte varints
MAX_HEADER_BYTES = 39  # version 3: six five-byte varints
MIN_TABLE_BYTES = MIN_HEADER_BYTES + 1 + CRC_BYTES  # a header, one stream byte, the CRC
V2_HEADER_BYTES = 36  # versions 1 and 2
V2_MIN_TABLE_BYTES = V2_HEADER_BYTES + CRC_BYTES
MAX_SHIFT = 40
MAX_K = 15  # largest exp-Golomb order
CHANNELS_BIT = 0x10  # codes2: the streams are the mean and half-difference channels
MAX_HEADER_VARINT_BYTES = 5
PERIOD_US_RANGE = (100, 1_000_000)
COUNTS_PER_REV_RANGE = (1, 65_535)
MAX_U32 = 2**32 - 1
MAX_TICKS = MAX_U32
PAYLOAD_RANGE = (-(2**31), 2**31 - 1)  # stored slope and curve payloads (int32 in version 3)
_V2_HEADER = struct.Struct("<4sBBBBIHhIIIHHHH")
assert _V2_HEADER.size == V2_HEADER_BYTES

SLOPE, CURVE, KEEP, SLOPE_CURVE = 0, 1, 2, 3
KIND_NAMES = ("SLOPE", "CURVE", "KEEP", "SLOPE_CURVE")
LEFT, RIGHT = 0, 1  # wheel indices of StreamDecoder's output and Layout.stream_order
KIND_BITS = 2
_U64 = 2**64


class TableError(InputError):
    """A malformed table; `field` is the name of the check that failed (trajectory.md §8)."""


@dataclass(frozen=True)
class TableHeader:
    """The header's fields (what every format version stores, without lengths or codes).

    `wheel_radius_um` is the left wheel's effective radius, and the right wheel's is
    `wheel_radius_um + right_radius_delta_um` (version 1 tables have delta 0)."""

    period_us: int
    counts_per_rev: int
    wheel_radius_um: int
    track_width_um: int
    total_ticks: int
    slope_shift: int
    curve_shift: int
    right_radius_delta_um: int = 0
    # the two streams are the mean (left + right) / 2 and the half-difference (left - right) / 2
    # of the wheels' travel instead of the wheels themselves (version 3's codes2 bit 4)
    channels: bool = False

    @property
    def stream_names(self) -> tuple[str, str]:
        """What the two segment streams hold: the wheels, or the two channels."""
        return ("mean", "half-difference") if self.channels else ("left", "right")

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
class Codes:
    """The exp-Golomb orders of a version 3 table's fields (0..15 each)."""

    k_ticks: int = 0
    k_slope: int = 0
    k_curve: int = 0


DEFAULT_CODES = Codes()  # every order 0


@dataclass(frozen=True)
class Layout:
    """Where a table's bytes went, as read from a file (or as `table_layout` would write it).

    `codes` and `stream_order` are None for versions 1 and 2; `wheel_bits` is each wheel's
    segment bits (version 1 and 2: 8 x its stream bytes)."""

    version: int
    size_bytes: int
    header_bytes: int
    wheel_bits: tuple[int, int]
    codes: Codes | None = None
    stream_order: str | None = None  # "L"/"R" per segment in stream order (version 3)


@dataclass(frozen=True)
class Table:
    """A whole trajectory table: header and one segment list per stream (index 0 left, 1 right).

    With `header.channels` the two streams are the mean travel (`left`, stream 0) and the
    half-difference (`right`, stream 1): the left wheel is their sum, the right their
    difference (trajectory.md section 4). `layout` says how the bytes it was decoded from were
    laid out (None for a table built in memory); it takes no part in comparisons and
    `encode_table` ignores it."""

    header: TableHeader
    left: tuple[Segment, ...]
    right: tuple[Segment, ...]
    layout: Layout | None = field(default=None, compare=False, repr=False)

    def wheel(self, side: str) -> tuple[Segment, ...]:
        """The segments of stream "left" (0) or "right" (1): the wheels' or, with channels, the
        mean's and the half-difference's."""
        return self.left if side == "left" else self.right


# ---------------------------------------------------------------------------------------------
# Integer codes shared by the versions.


# Append the LEB128 encoding of an unsigned integer below 2**64.
def put_uvarint(out: bytearray, value: int) -> None:
    if not 0 <= value < _U64:
        raise ValueError(f"uvarint out of range: {value}")
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)


# Zigzag-map a signed 64-bit integer to an unsigned one (version 2 payloads, header delta).
def zigzag(value: int) -> int:
    if not -(2**63) <= value < 2**63:
        raise ValueError(f"svarint out of range: {value}")
    return ((value << 1) ^ (value >> 63)) & (_U64 - 1)


# Inverse of zigzag (also of zigzag32).
def unzigzag(u: int) -> int:
    return (u >> 1) ^ -(u & 1)


# Zigzag-map a signed 32-bit integer to 0..2^32 - 1 (version 3 payloads).
def zigzag32(value: int) -> int:
    if not PAYLOAD_RANGE[0] <= value <= PAYLOAD_RANGE[1]:
        raise ValueError(f"payload {value} does not fit in int32")
    return ((value << 1) ^ (value >> 31)) & MAX_U32


# Bits of the exp-Golomb code of order k for an unsigned u.
def exp_golomb_bits(u: int, k: int) -> int:
    return 2 * (u + (1 << k)).bit_length() - 1 - k


# The exp-Golomb code of order k of u as a string of "0"/"1", first bit first.
def exp_golomb_code(u: int, k: int) -> str:
    if not 0 <= u <= MAX_U32 or not 0 <= k <= MAX_K:
        raise ValueError(f"exp-Golomb code of {u} with order {k}")
    m = u + (1 << k)
    return "0" * (m.bit_length() - 1 - k) + format(m, "b")


# ---------------------------------------------------------------------------------------------
# Version 3: the cost model and the writer.


# The unsigned values a segment codes: n - 1, then zigzag(a) and zigzag(b) when the kind has them.
def _fields(seg: Segment) -> tuple[int, int | None, int | None]:
    kind = seg.kind
    a = zigzag32(seg.slope) if kind in (SLOPE, SLOPE_CURVE) else None
    b = zigzag32(seg.curve) if kind in (CURVE, SLOPE_CURVE) else None
    return seg.ticks - 1, a, b


# Bits of one segment in version 3 under the given exp-Golomb orders (the compiler's cost).
def segment_bits(
    kind: int, ticks: int, slope: int = 0, curve: int = 0, codes: Codes = DEFAULT_CODES
) -> int:
    bits = KIND_BITS + exp_golomb_bits(ticks - 1, codes.k_ticks)
    if kind in (SLOPE, SLOPE_CURVE):
        bits += exp_golomb_bits(zigzag32(slope), codes.k_slope)
    if kind in (CURVE, SLOPE_CURVE):
        bits += exp_golomb_bits(zigzag32(curve), codes.k_curve)
    return bits


# The order 0..15 that codes `values` in the fewest bits (the smallest on a tie), and those bits.
def best_order(values: Sequence[int]) -> tuple[int, int]:
    best_k, best = 0, -1
    for k in range(MAX_K + 1):
        base = 1 << k
        bits = sum(2 * (u + base).bit_length() for u in values) - len(values) * (1 + k)
        if best < 0 or bits < best:
            best_k, best = k, bits
    return best_k, max(best, 0)


# The writer's exp-Golomb orders for a set of segments: each field's bits minimised on its own.
def choose_codes(segments: Iterable[Segment]) -> Codes:
    ticks: list[int] = []
    slopes: list[int] = []
    curves: list[int] = []
    for seg in segments:
        n1, a, b = _fields(seg)
        ticks.append(n1)
        if a is not None:
            slopes.append(a)
        if b is not None:
            curves.append(b)
    return Codes(best_order(ticks)[0], best_order(slopes)[0], best_order(curves)[0])


# The bytes of a version 3 header for `h` whose last varint ends at byte H.
def encode_header(h: TableHeader, codes: Codes) -> bytes:
    _check_header_fields(h)
    for k in (codes.k_ticks, codes.k_slope, codes.k_curve):
        if not 0 <= k <= MAX_K:
            raise ValueError(f"exp-Golomb order {k} outside 0..{MAX_K}")
    out = bytearray(MAGIC)
    out += bytes(
        (
            FORMAT_VERSION,
            h.slope_shift,
            h.curve_shift,
            codes.k_ticks | codes.k_slope << 4,
            codes.k_curve | CHANNELS_BIT * h.channels,
        )
    )
    put_uvarint(out, h.period_us)
    put_uvarint(out, h.counts_per_rev)
    put_uvarint(out, zigzag(h.right_radius_delta_um))
    put_uvarint(out, h.wheel_radius_um)
    put_uvarint(out, h.track_width_um)
    put_uvarint(out, h.total_ticks)
    return bytes(out)


# The ranges of trajectory.md's header table; a ValueError names the first field outside.
def _check_header_fields(h: TableHeader) -> None:
    problem = _header_problem(
        h.slope_shift,
        h.curve_shift,
        h.period_us,
        h.counts_per_rev,
        h.right_radius_delta_um,
        h.wheel_radius_um,
        h.track_width_um,
        h.total_ticks,
    )
    if problem:
        raise ValueError(f"header {problem}")


# The first header field outside its version 3 range as "name is problem", or "".
def _header_problem(
    slope_shift: int,
    curve_shift: int,
    period_us: int,
    cpr: int,
    delta_um: int,
    radius_um: int,
    track_um: int,
    total_ticks: int,
) -> str:
    checks = (
        ("slope_shift", 0 <= slope_shift <= MAX_SHIFT, f"{slope_shift} > {MAX_SHIFT}"),
        ("curve_shift", 0 <= curve_shift <= MAX_SHIFT, f"{curve_shift} > {MAX_SHIFT}"),
        (
            "period_us",
            PERIOD_US_RANGE[0] <= period_us <= PERIOD_US_RANGE[1],
            f"{period_us} outside 100..1000000",
        ),
        (
            "counts_per_rev",
            COUNTS_PER_REV_RANGE[0] <= cpr <= COUNTS_PER_REV_RANGE[1],
            f"{cpr} outside 1..65535",
        ),
        (
            "right_radius_delta_um",
            RADIUS_DELTA_UM[0] <= delta_um <= RADIUS_DELTA_UM[1],
            f"{delta_um} outside -32768..32767",
        ),
        ("wheel_radius_um", 1 <= radius_um <= MAX_U32, f"{radius_um} outside 1..2^32-1"),
        (
            "right_radius_delta_um",
            radius_um + delta_um >= 1,
            f"{delta_um}: the right radius is not > 0",
        ),
        ("track_width_um", 1 <= track_um <= MAX_U32, f"{track_um} outside 1..2^32-1"),
        ("total_ticks", 1 <= total_ticks <= MAX_U32, f"{total_ticks} outside 1..2^32-1"),
    )
    for name, ok, problem in checks:
        if not ok:
            return f"{name} is {problem}"
    return ""


# Both wheels' segments in stream order: (wheel, segment) by start tick, left first on a tie.
def interleave(table: Table) -> list[tuple[int, Segment]]:
    total = table.header.total_ticks
    out: list[tuple[int, Segment]] = []
    ends = [0, 0]
    index = [0, 0]
    wheels = (table.left, table.right)
    for side, segs in ((LEFT, table.left), (RIGHT, table.right)):
        for seg in segs:
            if seg.kind not in (SLOPE, CURVE, KEEP, SLOPE_CURVE) or not 1 <= seg.ticks <= MAX_TICKS:
                raise ValueError(f"bad segment {seg}")
        if sum(s.ticks for s in segs) != total:
            raise ValueError(f"{('left', 'right')[side]} durations do not sum to total_ticks")
    while ends[LEFT] < total or ends[RIGHT] < total:
        w = LEFT if ends[LEFT] <= ends[RIGHT] else RIGHT
        seg = wheels[w][index[w]]
        index[w] += 1
        ends[w] += seg.ticks
        out.append((w, seg))
    return out


# The stream of a table as a "0"/"1" string (bit i of the stream first) and each wheel's bits.
def _stream_bits(order: list[tuple[int, Segment]], codes: Codes) -> tuple[str, list[int]]:
    parts: list[str] = []
    wheel_bits = [0, 0]
    for w, seg in order:
        n1, a, b = _fields(seg)
        code = format(seg.kind, "02b") + exp_golomb_code(n1, codes.k_ticks)
        if a is not None:
            code += exp_golomb_code(a, codes.k_slope)
        if b is not None:
            code += exp_golomb_code(b, codes.k_curve)
        wheel_bits[w] += len(code)
        parts.append(code)
    return "".join(parts), wheel_bits


# Bytes of a bit string (bit i of the stream = s[i]); the last byte padded with 0 bits.
def _pack_bits(bits: str) -> bytes:
    nbytes = (len(bits) + 7) // 8
    if not bits:
        return b""
    return int(bits[::-1], 2).to_bytes(nbytes, "little")


# The whole version 3 .ukt file for a table, CRC included (the writer rules of trajectory.md).
def encode_table(table: Table) -> bytes:
    return _encode_v3(table)[0]


# The version 3 bytes of a table and their layout.
def _encode_v3(table: Table) -> tuple[bytes, Layout]:
    order = interleave(table)
    codes = choose_codes(s for _, s in order)
    head = encode_header(table.header, codes)
    bits, wheel_bits = _stream_bits(order, codes)
    body = head + _pack_bits(bits)
    data = body + struct.pack("<I", zlib.crc32(body))
    order_text = "".join("LR"[w] for w, _ in order)
    layout = Layout(
        FORMAT_VERSION, len(data), len(head), (wheel_bits[0], wheel_bits[1]), codes, order_text
    )
    return data, layout


# The layout encode_table gives a table (k's, header bytes, bits per wheel, stream order).
def table_layout(table: Table) -> Layout:
    return _encode_v3(table)[1]


# Size in bytes of the version 3 table of a header and segments under `codes` (no encoding).
def table_size(header: TableHeader, segments: Iterable[Segment], codes: Codes) -> int:
    bits = sum(segment_bits(s.kind, s.ticks, s.slope, s.curve, codes) for s in segments)
    return header_size(header) + (bits + 7) // 8 + CRC_BYTES


# Bytes of a version 3 header holding `h` (9 fixed bytes and six minimal varints).
def header_size(h: TableHeader) -> int:
    values = (
        h.period_us,
        h.counts_per_rev,
        zigzag(h.right_radius_delta_um),
        h.wheel_radius_um,
        h.track_width_um,
        h.total_ticks,
    )
    return 9 + sum(_uvarint_len(v) for v in values)


# Number of bytes of the LEB128 encoding of `value`.
def _uvarint_len(value: int) -> int:
    return max(1, (value.bit_length() + 6) // 7)


# ---------------------------------------------------------------------------------------------
# Versions 1 and 2 (read by the host; written only to measure and for the host-only vector).


# Bytes of one version 2 segment: header varint then its payloads.
def encode_segment_v2(seg: Segment) -> bytes:
    if seg.kind not in (SLOPE, CURVE, KEEP, SLOPE_CURVE) or not 1 <= seg.ticks <= MAX_TICKS:
        raise ValueError(f"bad segment {seg}")
    out = bytearray()
    put_uvarint(out, (seg.ticks << 2) | seg.kind)
    if seg.kind in (SLOPE, SLOPE_CURVE):
        put_uvarint(out, zigzag(seg.slope))
    if seg.kind in (CURVE, SLOPE_CURVE):
        put_uvarint(out, zigzag(seg.curve))
    return bytes(out)


# Byte length of one version 2 segment without building it.
def segment_size_v2(kind: int, ticks: int, slope: int = 0, curve: int = 0) -> int:
    size = _uvarint_len((ticks << 2) | kind)
    if kind in (SLOPE, SLOPE_CURVE):
        size += _uvarint_len(zigzag(slope))
    if kind in (CURVE, SLOPE_CURVE):
        size += _uvarint_len(zigzag(curve))
    return size


# The whole version 2 .ukt file of a table (what uktool wrote before version 3).
def encode_table_v2(table: Table) -> bytes:
    h = table.header
    if h.channels:
        raise ValueError("version 2 has no channel mode")
    left = b"".join(encode_segment_v2(s) for s in table.left)
    right = b"".join(encode_segment_v2(s) for s in table.right)
    for side, segs in (("left", table.left), ("right", table.right)):
        if sum(s.ticks for s in segs) != h.total_ticks:
            raise ValueError(f"{side} durations do not sum to total_ticks")
    head = _V2_HEADER.pack(
        MAGIC,
        2,
        V2_HEADER_BYTES,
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


# ---------------------------------------------------------------------------------------------
# Decoding.


# Parse and validate a .ukt file of version 1, 2 or 3 in the order of trajectory.md; `source`
# names it in errors.
def decode_table(data: bytes, source: str = "table") -> Table:
    return _decode(bytes(data), source, READ_VERSIONS, host=True)


# Decode a table as the device checks it: version 3 only (the host converts older ones before an
# upload), and without the host's own check that the right radius is > 0.
def decode_device_table(data: bytes, source: str = "table") -> Table:
    return _decode(bytes(data), source, DEVICE_VERSIONS, host=False)


# The checks shared by every version up to the version byte, then the version's own decoder.
def _decode(data: bytes, source: str, versions: tuple[int, ...], host: bool) -> Table:
    if len(data) < MIN_TABLE_BYTES:
        raise TableError(
            source, "size", f"{len(data)} bytes, a table has at least {MIN_TABLE_BYTES}"
        )
    if data[:4] != MAGIC:
        raise TableError(source, "magic", f"expected b'UKTB', got {data[:4]!r}")
    version = data[4]
    if version not in versions:
        takes = ", ".join(map(str, versions[:-1])) + (" or " if len(versions) > 1 else "")
        takes += str(versions[-1])
        who = "the device takes" if versions == DEVICE_VERSIONS else "expected"
        raise TableError(source, "version", f"format {version}, {who} {takes}")
    if version == FORMAT_VERSION:
        return _decode_v3(data, source, host)
    return _decode_v12(data, source)


# Read a header varint of at most 5 bytes at `pos` of `data`; None when `data` ends inside it.
def _header_varint(data: bytes, pos: int, source: str, name: str) -> tuple[int, int] | None:
    value = 0
    for i in range(MAX_HEADER_VARINT_BYTES):
        if pos + i >= len(data):
            return None
        byte = data[pos + i]
        value |= (byte & 0x7F) << (7 * i)
        if not byte & 0x80:
            return value, pos + i + 1
    raise TableError(source, "header", f"{name} varint is longer than 5 bytes")


_HEADER_VARINTS = (
    "period_us",
    "counts_per_rev",
    "right_radius_delta_um",
    "wheel_radius_um",
    "track_width_um",
    "total_ticks",
)


# Parse and check a version 3 header from the start of `data` (which may be a prefix of the
# table: None while a varint is still open at its end); returns header, codes and H.
def _parse_header_v3(
    data: bytes, source: str, host: bool = True
) -> tuple[TableHeader, Codes, int] | None:
    if len(data) < 9:
        return None
    slope_shift, curve_shift, codes, codes2 = data[5], data[6], data[7], data[8]
    if codes2 >> 5:
        raise TableError(source, "header", f"codes2 is 0x{codes2:02x}: bits 5-7 must be 0")
    for name, shift in (("slope_shift", slope_shift), ("curve_shift", curve_shift)):
        if shift > MAX_SHIFT:
            raise TableError(source, "header", f"{name} is {shift} > {MAX_SHIFT}")
    pos = 9
    values: list[int] = []
    for name in _HEADER_VARINTS:
        got = _header_varint(data, pos, source, name)
        if got is None:
            return None
        value, pos = got
        if name == "right_radius_delta_um":
            value = unzigzag(value)
        values.append(value)
        problem = _field_problem(name, value)
        if problem:
            raise TableError(source, "header", f"{name} is {problem}")
        if host and name == "wheel_radius_um" and value + values[2] < 1:
            raise TableError(source, "header", _right_radius_problem(values[2]))
    period, cpr, delta, radius, track, total = values
    header = TableHeader(
        period,
        cpr,
        radius,
        track,
        total,
        slope_shift,
        curve_shift,
        delta,
        bool(codes2 & CHANNELS_BIT),
    )
    return header, Codes(codes & 15, codes >> 4, codes2 & 15), pos


# The host's own header check (the device does not use the radii): the right radius is > 0.
def _right_radius_problem(delta_um: int) -> str:
    return f"right_radius_delta_um is {delta_um}: the right radius is not > 0"


# What is wrong with one version 3 header varint's value, or "".
def _field_problem(name: str, value: int) -> str:
    lo, hi = {
        "period_us": PERIOD_US_RANGE,
        "counts_per_rev": COUNTS_PER_REV_RANGE,
        "right_radius_delta_um": RADIUS_DELTA_UM,
    }.get(name, (1, MAX_U32))
    return "" if lo <= value <= hi else f"{value} outside {lo}..{hi}"


# The header and H of a whole version 3 table, with the `size` check of the header's end.
def _whole_header_v3(data: bytes, source: str, host: bool) -> tuple[TableHeader, Codes, int]:
    got = _parse_header_v3(data, source, host)
    if got is None or got[2] > len(data) - CRC_BYTES - 1:
        where = "runs past the end" if got is None else f"ends at byte {got[2]}"
        raise TableError(
            source,
            "size",
            f"{len(data)} bytes: the header {where}, leaving no room for a stream and the CRC",
        )
    return got


# Check the CRC-32 in the last four bytes of a whole table.
def _check_crc(data: bytes, source: str) -> None:
    crc_stored = struct.unpack_from("<I", data, len(data) - CRC_BYTES)[0]
    crc = zlib.crc32(data[:-CRC_BYTES])
    if crc != crc_stored:
        raise TableError(source, "crc", f"CRC32 is 0x{crc:08x}, the table says 0x{crc_stored:08x}")


# Bits of `stream` as a "0"/"1" string, bit i of the stream first.
def _bit_string(stream: bytes) -> str:
    if not stream:
        return ""
    return format(int.from_bytes(stream, "little"), f"0{8 * len(stream)}b")[::-1]


class _Incomplete(Exception):
    """The bits in hand end inside a segment (a whole table: the varint check fails)."""


# Read one exp-Golomb code of order k at bit `pos` of `bits`; returns (u, next position).
def _read_code(bits: str, pos: int, k: int, source: str, where: str) -> tuple[int, int]:
    limit = pos + 33 - k  # the 1 must come within 32 - k zeros
    one = bits.find("1", pos, limit)
    if one < 0:
        if len(bits) >= limit:
            raise TableError(source, "varint", f"{where}: a code of more than {32 - k} zeros")
        raise _Incomplete
    end = one + 1 + (one - pos) + k
    if end > len(bits):
        raise _Incomplete
    u = int(bits[one:end], 2) - (1 << k)
    if u > MAX_U32:
        raise TableError(source, "varint", f"{where}: a code of {u} > 2^32 - 1")
    return u, end


class _StreamState:
    """Where a version 3 stream decoder is: bit position, per-wheel tick sums, segments read."""

    def __init__(self, header: TableHeader, codes: Codes, source: str):
        self.header = header
        self.codes = codes
        self.source = source
        self.pos = 0
        self.ends = [0, 0]
        self.count = [0, 0]
        self.wheel_bits = [0, 0]
        self.order: list[str] = []

    @property
    def complete(self) -> bool:
        """Both wheels have reached total_ticks."""
        total = self.header.total_ticks
        return self.ends[LEFT] == total and self.ends[RIGHT] == total

    # Decode the next segment from `bits` (raises _Incomplete when its bits are not all there).
    def next_segment(self, bits: str) -> tuple[int, Segment]:
        w = LEFT if self.ends[LEFT] <= self.ends[RIGHT] else RIGHT
        where = f"{('left', 'right')[w]} segment {self.count[w]}"
        pos = self.pos
        if pos + KIND_BITS > len(bits):
            raise _Incomplete
        kind = int(bits[pos : pos + KIND_BITS], 2)
        codes, src = self.codes, self.source
        n1, pos = _read_code(bits, pos + KIND_BITS, codes.k_ticks, src, where)
        ticks = n1 + 1
        total = self.header.total_ticks
        if self.ends[w] + ticks > total:  # checked before the payloads are read
            raise TableError(
                src,
                "duration",
                f"{where} ({ticks} ticks from tick {self.ends[w]}) ends past total_ticks {total}",
            )
        slope = curve = 0
        if kind in (SLOPE, SLOPE_CURVE):
            u, pos = _read_code(bits, pos, codes.k_slope, src, where)
            slope = unzigzag(u)
        if kind in (CURVE, SLOPE_CURVE):
            u, pos = _read_code(bits, pos, codes.k_curve, src, where)
            curve = unzigzag(u)
        self.wheel_bits[w] += pos - self.pos
        self.pos = pos
        self.ends[w] += ticks
        self.count[w] += 1
        self.order.append("LR"[w])
        return w, Segment(kind, ticks, slope, curve)

    # The `stream_length` check once complete: fewer than 8 bits left, all of them 0.
    def check_end(self, bits: str) -> None:
        rest = bits[self.pos :]
        if len(rest) >= 8 or "1" in rest:
            raise TableError(
                self.source,
                "stream_length",
                f"{len(rest)} bits after the last segment"
                + (" (8 or more)" if len(rest) >= 8 else ", not all 0"),
            )


# Decode a whole version 3 table (trajectory.md's validation order).
def _decode_v3(data: bytes, source: str, host: bool) -> Table:
    header, codes, start = _whole_header_v3(data, source, host)
    _check_crc(data, source)
    bits = _bit_string(data[start:-CRC_BYTES])
    state = _StreamState(header, codes, source)
    wheels: tuple[list[Segment], list[Segment]] = ([], [])
    while not state.complete:
        try:
            w, seg = state.next_segment(bits)
        except _Incomplete:
            raise TableError(
                source, "varint", f"segment {len(state.order)}: a code runs past the stream's end"
            ) from None
        wheels[w].append(seg)
    state.check_end(bits)
    layout = Layout(
        FORMAT_VERSION,
        len(data),
        start,
        (state.wheel_bits[0], state.wheel_bits[1]),
        codes,
        "".join(state.order),
    )
    return Table(header, tuple(wheels[0]), tuple(wheels[1]), layout)


class StreamDecoder:
    """Decodes a version 3 table from its bytes fed in order, as they arrive.

    `feed(data)` returns the (wheel, Segment) pairs (wheel LEFT 0 or RIGHT 1) whose bits are all
    in, in stream order; `header` is set once the header is in; `complete` once both wheels have
    reached total_ticks; `finish()` says the input has ended and runs the remaining checks (the
    CRC, a truncated stream). The checks and their TableError fields are decode_table's; they run
    as soon as the bytes they need are in, so a stream error is raised before the CRC (which comes
    last) can be checked: a table decode_table accepts yields the same segments, one it refuses is
    refused with the same field unless its CRC is wrong too. `total_len` (the table's size S,
    when known, as in an upload) adds the size checks and ends the stream at S - 4; without it the
    table ends 4 bytes after the byte the last segment ends in. `host=False` leaves out the
    host's own check (the right radius > 0) as decode_device_table does, for a device's twin.
    """

    def __init__(self, total_len: int | None = None, source: str = "stream", host: bool = True):
        self.source = source
        self.host = host
        self.total_len = total_len
        self.header: TableHeader | None = None
        self.codes: Codes | None = None
        self.header_bytes = 0
        self._data = bytearray()
        self._bits = ""
        self._state: _StreamState | None = None
        self._finished = False
        if total_len is not None and total_len < MIN_TABLE_BYTES:
            raise TableError(
                source, "size", f"{total_len} bytes, a table has at least {MIN_TABLE_BYTES}"
            )

    @property
    def complete(self) -> bool:
        """Every segment of both wheels has been decoded."""
        return self._state is not None and self._state.complete

    @property
    def received(self) -> int:
        """Bytes fed so far."""
        return len(self._data)

    @property
    def size_bytes(self) -> int | None:
        """The table's size once known (given, or once the stream is complete)."""
        if self.total_len is not None:
            return self.total_len
        if self.complete and self._state is not None:
            return self.header_bytes + (self._state.pos + 7) // 8 + CRC_BYTES
        return None

    # Take the next bytes of the table; the segments they complete, in stream order.
    def feed(self, data: bytes) -> list[tuple[int, Segment]]:
        if self._finished:
            raise ValueError("StreamDecoder fed after finish()")
        start = len(self._data)
        self._data += data
        if self._state is None and not self._take_header():
            return []
        assert self._state is not None
        stream_end = len(self._data)
        if self.total_len is not None:
            stream_end = min(stream_end, self.total_len - CRC_BYTES)
        elif self.complete:
            stream_end = start  # the bytes after a complete stream: padding is in, the CRC follows
        first = max(start, self.header_bytes)
        if stream_end > first:
            self._bits += _bit_string(bytes(self._data[first:stream_end]))
        out = self._decode_available()
        self._check_not_past_end()
        return out

    # Refuse bytes past the table's end (given, or 4 bytes after a complete stream).
    def _check_not_past_end(self) -> None:
        size = self.size_bytes
        if size is not None and len(self._data) > size:
            field = "size" if self.total_len is not None else "stream_length"
            raise TableError(self.source, field, f"more than the table's {size} bytes")

    # Parse the header once its bytes are in; False while they are not.
    def _take_header(self) -> bool:
        data = bytes(self._data)
        src = self.source
        if len(data) >= 4 and data[:4] != MAGIC:
            raise TableError(src, "magic", f"expected b'UKTB', got {data[:4]!r}")
        if len(data) >= 5 and data[4] != FORMAT_VERSION:
            raise TableError(src, "version", f"format {data[4]}, a stream takes 3 only")
        limit = data if self.total_len is None else data[: self.total_len]
        got = _parse_header_v3(limit, src, self.host)
        if got is None:
            if self.total_len is not None and len(data) >= self.total_len:
                raise TableError(
                    src, "size", f"{self.total_len} bytes: the header runs past the end"
                )
            return False
        self.header, self.codes, self.header_bytes = got
        if self.total_len is not None and self.header_bytes > self.total_len - CRC_BYTES - 1:
            raise TableError(
                src, "size", f"{self.total_len} bytes: the header ends at byte {self.header_bytes}"
            )
        self._state = _StreamState(self.header, self.codes, src)
        return True

    # Decode every segment whose bits are all in.
    def _decode_available(self) -> list[tuple[int, Segment]]:
        state = self._state
        assert state is not None
        out: list[tuple[int, Segment]] = []
        while not state.complete:
            try:
                out.append(state.next_segment(self._bits))
            except _Incomplete:
                break
        if state.complete:
            self._check_tail(final=False)
        return out

    # The padding check once complete: with total_len the bits up to S - 4 (`final`: all of
    # them are in), else the rest of the byte the last segment ends in.
    def _check_tail(self, final: bool) -> None:
        state = self._state
        assert state is not None
        if self.total_len is None:
            pad_end = (state.pos + 7) // 8 * 8
            rest = self._bits[state.pos : pad_end]
            if "1" in rest:
                raise TableError(
                    self.source,
                    "stream_length",
                    f"{len(rest)} bits after the last segment, not all 0",
                )
            return
        if final or len(self._bits) - state.pos >= 8 or "1" in self._bits[state.pos :]:
            state.check_end(self._bits)

    # The input has ended: the checks that need the whole table (truncation, padding, CRC).
    def finish(self) -> Table | None:
        """Run the end-of-table checks; returns None (the segments came from feed())."""
        self._finished = True
        src = self.source
        data = bytes(self._data)
        if self.total_len is not None and len(data) < self.total_len:
            raise TableError(src, "size", f"{len(data)} of {self.total_len} bytes arrived")
        if len(data) < MIN_TABLE_BYTES:
            raise TableError(
                src, "size", f"{len(data)} bytes, a table has at least {MIN_TABLE_BYTES}"
            )
        if self._state is None:
            raise TableError(src, "size", f"{len(data)} bytes: the header runs past the end")
        self._check_not_past_end()
        size = self.size_bytes
        if not self.complete or size is None or len(data) != size:
            # the stream never completed: decode_table finds the CRC, then a truncated code
            _check_crc(data, src)
            raise TableError(src, "varint", "a code runs past the stream's end")
        _check_crc(data, src)
        self._check_tail(final=True)
        return None


# Decode a version 1 or 2 table (the 36-byte header of trajectory.md's older versions).
def _decode_v12(data: bytes, source: str) -> Table:
    if len(data) < V2_MIN_TABLE_BYTES:
        raise TableError(
            source, "size", f"{len(data)} bytes, a version 1 or 2 table has at least 40"
        )
    (
        _magic,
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
    ) = _V2_HEADER.unpack_from(data)
    if header_bytes != V2_HEADER_BYTES:
        raise TableError(
            source, "version", f"format {version} with a {header_bytes}-byte header, expected 36"
        )
    _check_header_v12(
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
    expected = V2_MIN_TABLE_BYTES + len_left + len_right
    if len(data) != expected:
        raise TableError(source, "size", f"{len(data)} bytes, the header says {expected}")
    _check_crc(data, source)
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
    start = V2_HEADER_BYTES
    left = _decode_v2_stream(source, "left", data[start : start + len_left], n_left, total_ticks)
    start += len_left
    right = _decode_v2_stream(
        source, "right", data[start : start + len_right], n_right, total_ticks
    )
    layout = Layout(version, len(data), V2_HEADER_BYTES, (8 * len_left, 8 * len_right))
    return Table(header, left, right, layout)


# Range checks of a version 1 or 2 header (trajectory.md, older versions), the `header` error.
def _check_header_v12(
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


# Decode one version 2 wheel stream of `count` segments that must fill `stream` and last
# `total_ticks`.
def _decode_v2_stream(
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
