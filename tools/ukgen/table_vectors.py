"""Golden trajectory tables for protocol/vectors/tables/: hand-designed, compiled and malformed.

`python tools/gen.py ROOT` (re)writes them; tests check that the files in the tree equal what
this module builds, and replay every one through the decoder and the executor.
"""

from __future__ import annotations

import json
import struct
import zlib
from dataclasses import replace
from pathlib import Path

from uktool.trajectory.executor import TableExecutor, replay
from uktool.trajectory.format import (
    CURVE,
    DEFAULT_CODES,
    FORMAT_VERSION,
    KEEP,
    MAGIC,
    SLOPE,
    SLOPE_CURVE,
    V2_HEADER_BYTES,
    Codes,
    Segment,
    Table,
    TableHeader,
    decode_table,
    encode_header,
    encode_table,
    encode_table_v2,
    exp_golomb_code,
    put_uvarint,
    zigzag,
    zigzag32,
)

Q16 = 1 << 16
FULL_TICKS_MAX = 3000  # longer tables list checkpoints instead of every tick


# A header for a hand-designed table (geometry of a small robot, 100 Hz).
def _header(ticks: int, slope_shift: int = 0, curve_shift: int = 0) -> TableHeader:
    return TableHeader(10_000, 1440, 32_500, 200_000, ticks, slope_shift, curve_shift)


# The hand-designed tables: every kind, sign changes, boundaries, shifts, long varints, the end.
def hand_tables() -> dict[str, tuple[str, Table]]:
    return {
        "step_and_hold": (
            "a one-tick SLOPE step then SLOPE 0 holds; right wheel steps backwards",
            Table(
                _header(10),
                (Segment(SLOPE, 1, slope=3 * Q16 + 1234), Segment(SLOPE, 9, slope=0)),
                (Segment(SLOPE, 1, slope=-2 * Q16 - 77), Segment(SLOPE, 9, slope=0)),
            ),
        ),
        "unequal_radii": (
            "a calibrated robot: the right wheel 0.65 mm (2 %) larger than the left, so the right "
            "wheel turns fewer counts for the same travel",
            Table(
                replace(_header(10), right_radius_delta_um=650),
                (Segment(SLOPE, 1, slope=2 * Q16), Segment(SLOPE, 9, slope=0)),
                (Segment(SLOPE, 1, slope=2 * Q16 - 2570), Segment(SLOPE, 9, slope=0)),
            ),
        ),
        "ramp_through_zero": (
            "ramp up, KEEP continues the slope, ramp down through zero to "
            "negative rates and negative positions (floor of negatives)",
            Table(
                _header(24, slope_shift=8),
                (Segment(SLOPE, 5, slope=300), Segment(KEEP, 3), Segment(SLOPE, 16, slope=-700)),
                (Segment(SLOPE, 8, slope=-250), Segment(SLOPE, 16, slope=260)),
            ),
        ),
        "curves": (
            "SLOPE_CURVE, CURVE (slope continues), KEEP (jerk stops), CURVE negative, with "
            "both shifts set",
            Table(
                _header(40, slope_shift=12, curve_shift=4),
                (
                    Segment(SLOPE_CURVE, 10, slope=50, curve=3000),
                    Segment(CURVE, 10, curve=-6000),
                    Segment(KEEP, 7),
                    Segment(CURVE, 13, curve=2500),
                ),
                (Segment(SLOPE_CURVE, 40, slope=-900, curve=123),),
            ),
        ),
        "one_tick": (
            "the shortest table: one tick, the end follows at once",
            Table(
                _header(1, slope_shift=16),
                (Segment(SLOPE, 1, slope=5),),
                (Segment(SLOPE, 1, slope=-5),),
            ),
        ),
        "long_varints": (
            "durations with 2- and 3-byte headers, payloads of up to 4 bytes, "
            "rates near the top of the format's range (8192 counts per tick)",
            Table(
                _header(8192, slope_shift=20),
                (
                    Segment(SLOPE, 1, slope=2**25),
                    Segment(SLOPE, 4095, slope=0),
                    Segment(SLOPE, 4096, slope=-8000),
                ),
                (
                    Segment(SLOPE_CURVE, 4192, slope=-3, curve=-(2**14)),
                    Segment(SLOPE_CURVE, 4000, slope=2**14, curve=2**7),
                ),
            ),
        ),
        "max_shifts": (
            "both shifts at their maximum of 40",
            Table(
                _header(5, slope_shift=40, curve_shift=40),
                (Segment(SLOPE, 1, slope=1), Segment(SLOPE, 4, slope=0)),
                (Segment(SLOPE_CURVE, 5, slope=0, curve=-1),),
            ),
        ),
        "channels_every_kind": (
            "channel mode: every kind in the mean (first stream) and in the half-difference "
            "(second), entries on the same tick in both channels (ticks 0, 4, 10, 15) and in one "
            "alone (13, 20), KEEP and CURVE keeping a slope while the other channel changes its "
            "own; the half-difference turns negative, so the right wheel runs ahead and the left "
            "one backwards",
            Table(
                replace(_header(30, slope_shift=16, curve_shift=14), channels=True),
                (
                    Segment(SLOPE, 4, slope=3000),
                    Segment(KEEP, 6),
                    Segment(SLOPE_CURVE, 5, slope=-2000, curve=150),
                    Segment(CURVE, 5, curve=-300),
                    Segment(SLOPE, 10, slope=0),
                ),
                (
                    Segment(SLOPE_CURVE, 4, slope=-1500, curve=80),
                    Segment(CURVE, 6, curve=-2500),
                    Segment(KEEP, 3),
                    Segment(SLOPE, 2, slope=900),
                    Segment(SLOPE, 15, slope=-77),
                ),
            ),
        ),
    }


# The compiled tables: the paper circle and a short figure-eight, from synthetic profiles.
def compiled_tables() -> dict[str, tuple[str, Table]]:
    from uktool.trajectory import synthetic
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    robot = {"wheel_radius_m": 0.0325, "track_width_m": 0.2, "counts_per_rev": 1440}
    circle = compile_profile(synthetic.constant(0.075, 0.125, 26.0, **robot), CompileOptions())
    eight_profile = synthetic.figure_eight(8.0, lap_s=8.0, size_m=0.4, **robot)
    eight = compile_profile(eight_profile, CompileOptions())
    eight_channels = compile_profile(eight_profile, CompileOptions(channels=True))
    return {
        "circle_compiled": (
            "examples/circle.yaml's wheel speeds (0.075 left, 0.125 right m/s "
            "for 26 s) compiled at 1 mm/s",
            circle.table,
        ),
        "figure_eight_compiled": (
            "an 8 s Gerono figure-eight compiled at 1 mm/s: mostly SLOPE_CURVE segments",
            eight.table,
        ),
        "figure_eight_channels_compiled": (
            "the same figure-eight compiled in channel mode (the mean and half-difference "
            "travel as the streams)",
            eight_channels.table,
        ),
    }


# The JSON document of one valid table with its per-tick executor output.
def table_vector(name: str, description: str, table: Table) -> dict:
    data = encode_table(table)
    layout = decode_table(data).layout
    assert layout is not None and layout.codes is not None
    h = table.header
    run = replay(table)
    ex = TableExecutor(table)
    for _ in range(h.total_ticks):
        ex.step()
    after = ex.step()
    return {
        "name": name,
        "description": description,
        "hex": data.hex(),
        "size_bytes": len(data),
        "crc32": zlib.crc32(data[:-4]),
        "header": {
            "format_version": data[4],
            "header_bytes": layout.header_bytes,
            "slope_shift": h.slope_shift,
            "curve_shift": h.curve_shift,
            "k_ticks": layout.codes.k_ticks,
            "k_slope": layout.codes.k_slope,
            "k_curve": layout.codes.k_curve,
            "period_us": h.period_us,
            "counts_per_rev": h.counts_per_rev,
            "wheel_radius_um": h.wheel_radius_um,
            "right_radius_delta_um": h.right_radius_delta_um,
            "track_width_um": h.track_width_um,
            "total_ticks": h.total_ticks,
            "channels": h.channels,
        },
        "segments": {side: [s.as_json() for s in table.wheel(side)] for side in ("left", "right")},
        "stream_order": list(layout.stream_order or ""),
        **_outputs(table, run),
        "after_end": {
            side: {"rate_q16": out[0], "position_q16": out[1]}
            for side, out in zip(("left", "right"), after, strict=True)
        },
    }


# The document of a version 2 table (host-only: the host still reads version 2; the firmware,
# which takes version 3 only, does not read this directory).
def v2_vector(name: str, description: str, table: Table) -> dict:
    data = encode_table_v2(table)
    h = table.header
    return {
        "name": name,
        "description": description,
        "hex": data.hex(),
        "size_bytes": len(data),
        "crc32": zlib.crc32(data[:-4]),
        "header": {
            "format_version": 2,
            "header_bytes": V2_HEADER_BYTES,
            "slope_shift": h.slope_shift,
            "curve_shift": h.curve_shift,
            "period_us": h.period_us,
            "counts_per_rev": h.counts_per_rev,
            "wheel_radius_um": h.wheel_radius_um,
            "right_radius_delta_um": h.right_radius_delta_um,
            "track_width_um": h.track_width_um,
            "total_ticks": h.total_ticks,
            "left_segments": len(table.left),
            "right_segments": len(table.right),
            "left_bytes": struct.unpack_from("<H", data, 32)[0],
            "right_bytes": struct.unpack_from("<H", data, 34)[0],
        },
        "segments": {side: [s.as_json() for s in table.wheel(side)] for side in ("left", "right")},
        "as_version_3_hex": encode_table(table).hex(),
    }


# Per-tick outputs: all of them for short tables, else checkpoints around every segment boundary.
def _outputs(table: Table, run: dict) -> dict:
    total = table.header.total_ticks
    if total <= FULL_TICKS_MAX:
        return {"ticks": run}
    marks = {0, 1, total - 2, total - 1}
    for side in ("left", "right"):
        start = 0
        for seg in table.wheel(side):
            marks.update({start - 1, start, start + 1})
            start += seg.ticks
    marks |= set(range(0, total, 1000))
    points = []
    for k in sorted(m for m in marks if 0 <= m < total):
        points.append(
            {
                "tick": k,
                **{
                    side: [run[side]["rate_q16"][k], run[side]["position_q16"][k]]
                    for side in ("left", "right")
                },
            }
        )
    return {"checkpoints": points}


# A table's bytes with the CRC recomputed over everything before it (to reach later checks).
def _fix_crc(body: bytes) -> bytes:
    return body[:-4] + struct.pack("<I", zlib.crc32(body[:-4]))


# A whole version 3 table from raw parts: header bytes, the stream as a "0"/"1" string (bit i of
# the stream first; padded with 0 bits to a byte), then a correct CRC.
def _raw(header: bytes, bits: str) -> bytes:
    bits += "0" * (-len(bits) % 8)
    stream = bytes(int(bits[i : i + 8][::-1], 2) for i in range(0, len(bits), 8))
    return _fix_crc(header + stream + b"\0\0\0\0")


# The header bytes of a hand-made table (the geometry of _header) with the given orders.
def _raw_header(ticks: int, codes: Codes = DEFAULT_CODES, **fields: int) -> bytes:
    return encode_header(replace(_header(ticks), **fields), codes)


# One segment's bits under `codes`: kind, n - 1, then the payloads its kind has.
def _seg_bits(seg: Segment, codes: Codes = DEFAULT_CODES) -> str:
    out = format(seg.kind, "02b") + exp_golomb_code(seg.ticks - 1, codes.k_ticks)
    if seg.kind in (SLOPE, SLOPE_CURVE):
        out += exp_golomb_code(zigzag32(seg.slope), codes.k_slope)
    if seg.kind in (CURVE, SLOPE_CURVE):
        out += exp_golomb_code(zigzag32(seg.curve), codes.k_curve)
    return out


# A header varint of exactly `length` bytes for `value` (non-minimal when longer than needed).
def _long_varint(value: int, length: int) -> bytes:
    out = bytearray()
    for i in range(length):
        byte = (value >> (7 * i)) & 0x7F
        out.append(byte | (0x80 if i < length - 1 else 0))
    return bytes(out)


# The header of _header(ticks) with its varints spelled out: `varints` replaces some of them by
# raw bytes (by field name), `fixed` the bytes 4..8.
def _spelled_header(ticks: int, varints: dict[str, bytes], fixed: bytes = b"") -> bytes:
    h = _header(ticks)
    values = {
        "period_us": h.period_us,
        "counts_per_rev": h.counts_per_rev,
        "right_radius_delta_um": 0,
        "wheel_radius_um": h.wheel_radius_um,
        "track_width_um": h.track_width_um,
        "total_ticks": ticks,
    }
    out = bytearray(MAGIC + (fixed or bytes((FORMAT_VERSION, 0, 0, 0, 0))))
    for name, value in values.items():
        if name in varints:
            out += varints[name]
        else:
            put_uvarint(out, value)
    return bytes(out)


# Malformed tables, each with the first check of trajectory.md's validation order that must
# refuse it (every check, and each way of failing the header, varint and stream checks).
def bad_tables() -> dict[str, tuple[str, str, bytes]]:
    step = hand_tables()["step_and_hold"][1]
    good = encode_table(step)
    hold = Segment(SLOPE, 10, slope=0)  # a one-segment wheel of a 10-tick table
    ok_bits = _seg_bits(hold) + _seg_bits(hold)  # left, then right
    ok_head = _raw_header(10)
    bad: dict[str, tuple[str, str, bytes]] = {
        "bad_short": ("19 bytes: shorter than the smallest table (20)", "size", good[:19]),
        "bad_magic": ("magic UKTA", "magic", b"UKTA" + good[4:]),
        "bad_version": ("format version 4", "version", good[:4] + b"\x04" + good[5:]),
        "bad_version_2_on_device": (
            "a valid version 2 table: the host reads it, the device refuses it (this file's "
            "expect_error is the device's; decode_device_table gives it too)",
            "version",
            encode_table_v2(step),
        ),
    }
    assert bad["bad_version_2_on_device"][2][4] == 2
    codes2 = bytearray(good)
    codes2[8] |= 0x20
    bad["bad_codes2"] = ("codes2 bits 5-7 are not 0", "header", _fix_crc(bytes(codes2)))
    shift = bytearray(good)
    shift[5] = 41
    bad["bad_shift"] = ("slope_shift 41 (> 40)", "header", _fix_crc(bytes(shift)))
    curve_shift = bytearray(good)
    curve_shift[6] = 255
    bad["bad_curve_shift"] = ("curve_shift 255 (> 40)", "header", _fix_crc(bytes(curve_shift)))
    long_head = _spelled_header(10, {"counts_per_rev": _long_varint(1440, 6)})
    bad["bad_header_varint_long"] = (
        "counts_per_rev as a 6-byte varint (at most 5)",
        "header",
        _raw(long_head, ok_bits),
    )
    ranges = {
        "bad_period_low": ("period_us 99 (< 100)", {"period_us": _uv(99)}),
        "bad_period_high": ("period_us 1000001 (> 1000000)", {"period_us": _uv(1_000_001)}),
        "bad_counts_per_rev_zero": ("counts_per_rev 0", {"counts_per_rev": _uv(0)}),
        "bad_counts_per_rev_high": ("counts_per_rev 65536", {"counts_per_rev": _uv(65_536)}),
        "bad_radius_delta": (
            "right_radius_delta_um -32769 (zigzag 65537)",
            {"right_radius_delta_um": _uv(65_537)},
        ),
        "bad_wheel_radius_zero": ("wheel_radius_um 0", {"wheel_radius_um": _uv(0)}),
        "bad_track_high": (
            "track_width_um 2^32 (a 5-byte varint past the u32 range)",
            {"track_width_um": _uv(2**32)},
        ),
        "bad_total_ticks_zero": ("total_ticks 0", {"total_ticks": _uv(0)}),
    }
    for name, (desc, varints) in ranges.items():
        bad[name] = (desc, "header", _raw(_spelled_header(10, varints), ok_bits))
    long_ok = _spelled_header(10, {"period_us": _long_varint(10_000, 5)})
    short_room = _fix_crc(long_ok + b"\0\0\0\0")  # the CRC straight after the header
    bad["bad_header_no_stream"] = (
        "the header (a 5-byte non-minimal period, accepted) leaves no stream byte before the CRC",
        "size",
        short_room,
    )
    open_varint = (long_ok[:-1] + b"\x8a\x80\x80\x80")[:20]
    bad["bad_header_runs_past_end"] = (
        "20 bytes: the header's varints run past the table's end",
        "size",
        open_varint,
    )
    flipped = bytearray(good)
    flipped[len(ok_head)] ^= 0x01
    bad["bad_crc"] = ("one flipped bit in the stream", "crc", bytes(flipped))
    bad["bad_varint_truncated"] = (
        "the stream ends inside the right wheel's n - 1 code",
        "varint",
        _raw(ok_head, _seg_bits(hold) + "00" + "0000000"),
    )
    bad["bad_varint_too_long"] = (
        "an n - 1 code of 33 zeros (z + k > 32 with k_ticks 0)",
        "varint",
        _raw(ok_head, "00" + "0" * 33 + "1" + "0" * 33),
    )
    k_big = Codes(k_ticks=15)
    bad["bad_varint_z_plus_k"] = (
        "k_ticks 15 and an n - 1 code of 18 zeros (z + k = 33 > 32)",
        "varint",
        _raw(_raw_header(10, k_big), "00" + "0" * 18 + "1" + "0" * 33),
    )
    bad["bad_varint_value"] = (
        "an n - 1 code of 32 zeros then 33 ones: u = 2^33 - 2 > 2^32 - 1",
        "varint",
        _raw(ok_head, "00" + "0" * 32 + "1" * 33),
    )
    bad["bad_duration"] = (
        "a left segment of 11 ticks in a 10-tick table (past total_ticks)",
        "duration",
        _raw(ok_head, _seg_bits(Segment(SLOPE, 11, slope=0)) + _seg_bits(hold)),
    )
    bad["bad_duration_before_payload"] = (
        "a left SLOPE of 11 ticks whose slope code then runs past the stream's end: the "
        "duration is checked before the payload is read",
        "duration",
        _raw(ok_head, "00" + exp_golomb_code(10, 0) + "0000000"),
    )
    bad["bad_duration_sum"] = (
        "left 4 + 7 ticks: the second left segment ends past total_ticks 10",
        "duration",
        _raw(
            ok_head,
            _seg_bits(Segment(SLOPE, 4, slope=1)) + _seg_bits(hold) + _seg_bits(Segment(KEEP, 7)),
        ),
    )
    pad_one = ok_bits + "0" * (-len(ok_bits) % 8)
    pad_one = pad_one[:-1] + "1"
    assert len(ok_bits) % 8 != 0, "the padding vector needs a partial last byte"
    bad["bad_padding"] = (
        "the last padding bit of the stream is 1",
        "stream_length",
        _raw(ok_head, pad_one),
    )
    bad["bad_spare_byte"] = (
        "a whole zero byte after the last segment (8 or more spare bits)",
        "stream_length",
        _raw(ok_head, ok_bits + "0" * (-len(ok_bits) % 8) + "0" * 8),
    )
    bad["bad_extra_segment"] = (
        "a further segment after both wheels reached total_ticks",
        "stream_length",
        _raw(ok_head, ok_bits + _seg_bits(hold)),
    )
    return bad


# The minimal LEB128 bytes of `value`.
def _uv(value: int) -> bytes:
    out = bytearray()
    put_uvarint(out, value)
    return bytes(out)


# Every vector document by file name.
def build_vectors() -> dict[str, dict]:
    docs = {}
    for name, (desc, table) in {**hand_tables(), **compiled_tables()}.items():
        docs[f"{name}.json"] = table_vector(name, desc, table)
    desc, table = hand_tables()["step_and_hold"]
    docs["v2/step_and_hold.json"] = v2_vector("step_and_hold", desc, table)
    radius = _spelled_header(10, {"right_radius_delta_um": _uv(zigzag(-32_500))})
    docs["host/bad_right_radius.json"] = {
        "name": "bad_right_radius",
        "description": "right_radius_delta_um -32500 with wheel_radius_um 32500: the right "
        "radius is 0 (host-only: the device does not use the radii and accepts it)",
        "hex": _raw(radius, _seg_bits(Segment(SLOPE, 10, slope=0)) * 2).hex(),
        "size_bytes": len(_raw(radius, _seg_bits(Segment(SLOPE, 10, slope=0)) * 2)),
        "expect_error": "header",
        "device_accepts_it": True,
    }
    for name, (desc, check, data) in bad_tables().items():
        docs[f"{name}.json"] = {
            "name": name,
            "description": desc,
            "hex": data.hex(),
            "size_bytes": len(data),
            "expect_error": check,
            **({"host_reads_it": True} if name == "bad_version_2_on_device" else {}),
        }
    return docs


# The text of a vector file: one top-level key per line, values compact.
def dump(doc: dict) -> str:
    lines = [f" {json.dumps(k)}: {json.dumps(v, separators=(',', ':'))}" for k, v in doc.items()]
    return "{\n" + ",\n".join(lines) + "\n}\n"


# Where the table vectors live in the source tree rooted at `root`.
def vector_dir(root: Path) -> Path:
    """protocol/vectors/tables/ under `root`."""
    return root / "protocol" / "vectors" / "tables"


# Every vector file's path under `root` and its text.
def outputs(root: Path) -> dict[Path, str]:
    """protocol/vectors/tables/*.json: path -> text."""
    return {vector_dir(root) / name: dump(doc) for name, doc in build_vectors().items()}
