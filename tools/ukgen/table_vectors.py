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
    HEADER_BYTES,
    KEEP,
    SLOPE,
    SLOPE_CURVE,
    Segment,
    Table,
    TableHeader,
    encode_table,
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
    }


# The compiled tables: the paper circle and a short figure-eight, from synthetic profiles.
def compiled_tables() -> dict[str, tuple[str, Table]]:
    from uktool.trajectory import synthetic
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    robot = {"wheel_radius_m": 0.0325, "track_width_m": 0.2, "counts_per_rev": 1440}
    circle = compile_profile(synthetic.constant(0.075, 0.125, 26.0, **robot), CompileOptions())
    eight = compile_profile(
        synthetic.figure_eight(8.0, lap_s=8.0, size_m=0.4, **robot), CompileOptions()
    )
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
    }


# The JSON document of one valid table with its per-tick executor output.
def table_vector(name: str, description: str, table: Table) -> dict:
    data = encode_table(table)
    h = table.header
    run = replay(table)
    ex = TableExecutor(table)
    for _ in range(h.total_ticks):
        ex.step()
    after = ex.step()
    left_bytes = struct.unpack_from("<H", data, 32)[0]
    right_bytes = struct.unpack_from("<H", data, 34)[0]
    return {
        "name": name,
        "description": description,
        "hex": data.hex(),
        "size_bytes": len(data),
        "crc32": zlib.crc32(data[:-4]),
        "header": {
            "format_version": data[4],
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
            "left_bytes": left_bytes,
            "right_bytes": right_bytes,
        },
        "segments": {side: [s.as_json() for s in table.wheel(side)] for side in ("left", "right")},
        **_outputs(table, run),
        "after_end": {
            side: {"rate_q16": out[0], "position_q16": out[1]}
            for side, out in zip(("left", "right"), after, strict=True)
        },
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


# Replace the CRC of a table with the right one for its bytes (to reach the checks after it).
def _fix_crc(body: bytes) -> bytes:
    return body[:-4] + struct.pack("<I", zlib.crc32(body[:-4]))


# Malformed tables, each with the first check of trajectory.md §8 that must refuse it.
def bad_tables() -> dict[str, tuple[str, str, bytes]]:
    good = encode_table(hand_tables()["step_and_hold"][1])
    header = bytearray(good)
    bad: dict[str, tuple[str, str, bytes]] = {
        "bad_short": ("39 bytes: shorter than a header and a CRC", "size", good[:39]),
        "bad_magic": ("magic UKTA", "magic", b"UKTA" + good[4:]),
        "bad_version": ("format version 3", "version", good[:4] + b"\x03" + good[5:]),
    }
    header[6] = 41
    bad["bad_shift"] = ("slope_shift 41 (> 40)", "header", bytes(header))
    bad["bad_extra_byte"] = ("one byte more than the header's lengths say", "size", good + b"\x00")
    flipped = bytearray(good)
    flipped[HEADER_BYTES] ^= 0x01
    bad["bad_crc"] = ("one flipped bit in the left stream", "crc", bytes(flipped))
    # left stream of step_and_hold: 04 <slope varint...>, 0x24 = 9 ticks SLOPE, 00
    trunc = bytearray(good)
    trunc[HEADER_BYTES + 1] |= 0x80  # the slope varint of segment 0 now never ends in time
    bad["bad_varint"] = (
        "a varint that runs past the end of the left stream",
        "varint",
        _fix_crc(_run_on(bytes(trunc))),
    )
    zero = bytearray(good)
    zero[HEADER_BYTES] = 0x00  # segment 0 becomes SLOPE of 0 ticks
    bad["bad_zero_ticks"] = ("a segment of 0 ticks", "duration", _fix_crc(bytes(zero)))
    short = encode_table(
        Table(_header(9), (Segment(SLOPE, 1, slope=1), Segment(SLOPE, 8)), (Segment(SLOPE, 9),))
    )
    short = bytearray(short)
    struct.pack_into("<I", short, 24, 10)
    bad["bad_duration_sum"] = (
        "left segments last 9 ticks, total_ticks is 10",
        "duration",
        _fix_crc(bytes(short)),
    )
    extra = _with_left_stream(good, _left_stream(good) + b"\x04\x02", count_delta=0)
    bad["bad_stream_length"] = (
        "two bytes after the declared left segments",
        "stream_length",
        _fix_crc(extra),
    )
    return bad


# Set continuation bits on every byte of the left stream so its last varint cannot end.
def _run_on(data: bytes) -> bytes:
    out = bytearray(data)
    n_left = struct.unpack_from("<H", data, 32)[0]
    for k in range(HEADER_BYTES + 1, HEADER_BYTES + n_left):
        out[k] |= 0x80
    return bytes(out)


# The left stream's bytes of a table.
def _left_stream(data: bytes) -> bytes:
    n_left = struct.unpack_from("<H", data, 32)[0]
    return data[HEADER_BYTES : HEADER_BYTES + n_left]


# A copy of a table with another left stream (lengths updated, CRC left to the caller).
def _with_left_stream(data: bytes, stream: bytes, count_delta: int) -> bytes:
    n_left = struct.unpack_from("<H", data, 32)[0]
    out = bytearray(data[:HEADER_BYTES] + stream + data[HEADER_BYTES + n_left :])
    struct.pack_into("<H", out, 32, len(stream))
    segs = struct.unpack_from("<H", out, 28)[0] + count_delta
    struct.pack_into("<H", out, 28, segs)
    return bytes(out)


# Every vector document by file name.
def build_vectors() -> dict[str, dict]:
    docs = {}
    for name, (desc, table) in {**hand_tables(), **compiled_tables()}.items():
        docs[f"{name}.json"] = table_vector(name, desc, table)
    for name, (desc, check, data) in bad_tables().items():
        docs[f"{name}.json"] = {
            "name": name,
            "description": desc,
            "hex": data.hex(),
            "size_bytes": len(data),
            "expect_error": check,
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
