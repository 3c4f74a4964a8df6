"""The .ukt format: round trips, varints, CRC, validation order, and fuzzing of the decoder."""

from __future__ import annotations

import json
import struct
import zlib
from dataclasses import replace
from pathlib import Path

import crcmod
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uktool.errors import InputError
from uktool.trajectory.format import (
    CURVE,
    KEEP,
    SLOPE,
    SLOPE_CURVE,
    Segment,
    Table,
    TableError,
    TableHeader,
    decode_device_table,
    decode_table,
    encode_segment,
    encode_table,
    segment_size,
    unzigzag,
    zigzag,
)

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors" / "tables"


# Every golden vector file as (name, document).
def vector_docs() -> list[tuple[str, dict]]:
    return [(p.stem, json.loads(p.read_text())) for p in sorted(VECTORS.glob("*.json"))]


segments = st.builds(
    Segment,
    kind=st.sampled_from([SLOPE, CURVE, KEEP, SLOPE_CURVE]),
    ticks=st.integers(1, 5000),
    slope=st.integers(-(2**40), 2**40),
    curve=st.integers(-(2**40), 2**40),
).map(
    lambda s: Segment(
        s.kind,
        s.ticks,
        s.slope if s.kind in (SLOPE, SLOPE_CURVE) else 0,
        s.curve if s.kind in (CURVE, SLOPE_CURVE) else 0,
    )
)


# A valid table from two segment lists, total_ticks padded so both wheels last equally long.
def make_table(left: list[Segment], right: list[Segment], shifts=(3, 7)) -> Table:
    lt, rt = sum(s.ticks for s in left), sum(s.ticks for s in right)
    total = max(lt, rt)
    left = [*left, Segment(KEEP, total - lt)] if lt < total else left
    right = [*right, Segment(KEEP, total - rt)] if rt < total else right
    header = TableHeader(10_000, 1440, 32_500, 200_000, total, *shifts)
    return Table(header, tuple(left), tuple(right))


def test_zigzag_follows_the_documented_mapping():
    assert [zigzag(v) for v in (0, -1, 1, -2, 2)] == [0, 1, 2, 3, 4]
    assert zigzag(2**63 - 1) == 2**64 - 2 and zigzag(-(2**63)) == 2**64 - 1
    for v in (0, 5, -5, 2**63 - 1, -(2**63)):
        assert unzigzag(zigzag(v)) == v


def test_segment_bytes_are_leb128_of_the_documented_fields():
    # header (3 << 2) | SLOPE = 12, slope 300 -> zigzag 600 -> 0xd8 0x04
    assert encode_segment(Segment(SLOPE, 3, slope=300)) == bytes([12, 0xD8, 0x04])
    assert encode_segment(Segment(KEEP, 31)) == bytes([31 * 4 + 2])
    assert encode_segment(Segment(KEEP, 32)) == bytes([0x82, 0x01])
    assert encode_segment(Segment(SLOPE_CURVE, 1, slope=-1, curve=1)) == bytes([7, 1, 2])


@given(segments)
def test_segment_size_matches_the_encoding(seg):
    assert segment_size(seg.kind, seg.ticks, seg.slope, seg.curve) == len(encode_segment(seg))


@settings(max_examples=60)
@given(
    st.lists(segments, min_size=1, max_size=12),
    st.lists(segments, min_size=1, max_size=12),
    st.integers(0, 40),
    st.integers(0, 40),
)
def test_tables_round_trip_byte_for_byte(left, right, s1, s2):
    table = make_table(left, right, (s1, s2))
    data = encode_table(table)
    assert decode_table(data) == table
    assert encode_table(decode_table(data)) == data
    assert len(data) == 40 + sum(map(len, map(encode_segment, table.left + table.right)))


def test_crc_is_the_ieee_crc32_of_everything_before_it():
    table = make_table([Segment(SLOPE, 10, slope=9)], [Segment(KEEP, 10)])
    data = encode_table(table)
    ieee = crcmod.predefined.mkCrcFun("crc-32")
    assert ieee(b"123456789") == 0xCBF43926 == zlib.crc32(b"123456789")
    assert struct.unpack("<I", data[-4:])[0] == ieee(data[:-4])


def test_header_layout_is_little_endian_at_the_documented_offsets():
    table = make_table([Segment(SLOPE, 300, slope=1)], [Segment(KEEP, 300)], (9, 17))
    data = encode_table(table)
    assert data[:4] == b"UKTB" and data[4] == 2 and data[5] == 36
    assert (data[6], data[7]) == (9, 17)
    fields = struct.unpack_from("<IHhIIIHHHH", data, 8)
    assert fields == (10_000, 1440, 0, 32_500, 200_000, 300, 1, 1, 3, 2)
    right_smaller = replace(table.header, right_radius_delta_um=-650)
    data = encode_table(replace(table, header=right_smaller))
    assert struct.unpack_from("<hI", data, 14) == (-650, 32_500)
    assert decode_table(data).header.wheel_radius_right_um == 31_850


def test_a_version_1_table_reads_with_one_radius_and_the_device_refuses_it():
    table = make_table([Segment(SLOPE, 10, slope=9)], [Segment(KEEP, 10)])
    v2 = encode_table(table)
    v1 = v2[:4] + b"\x01" + v2[5:-4]
    v1 += struct.pack("<I", zlib.crc32(v1))
    old = decode_table(v1, "old.ukt")
    assert old == table and old.header.wheel_radius_right_um == old.header.wheel_radius_um
    assert encode_table(old) == v2  # what an upload of the old file sends
    with pytest.raises(TableError) as err:
        decode_device_table(v1, "old.ukt")
    assert (err.value.field, str(err.value)) == (
        "version",
        "old.ukt: version: format 1, the device takes 2 only",
    )
    bad = bytearray(v1)
    bad[14] = 1  # version 1 has no radius delta: its bytes 14-15 are reserved (0)
    bad[-4:] = struct.pack("<I", zlib.crc32(bad[:-4]))
    with pytest.raises(TableError, match="reserved"):
        decode_table(bytes(bad))


@pytest.mark.parametrize("name,doc", [d for d in vector_docs() if "expect_error" in d[1]])
def test_bad_vectors_fail_the_documented_check(name, doc):
    with pytest.raises(TableError) as err:
        decode_table(bytes.fromhex(doc["hex"]), name)
    assert err.value.field == doc["expect_error"]
    assert isinstance(err.value, InputError) and str(err.value).startswith(f"{name}: ")


@pytest.mark.parametrize("name,doc", [d for d in vector_docs() if "expect_error" not in d[1]])
def test_good_vectors_decode_to_their_fields_and_re_encode(name, doc):
    data = bytes.fromhex(doc["hex"])
    table = decode_table(data, name)
    h = table.header
    for key, value in doc["header"].items():
        got = {
            "format_version": data[4],
            "left_segments": len(table.left),
            "right_segments": len(table.right),
            "left_bytes": len(b"".join(map(encode_segment, table.left))),
            "right_bytes": len(b"".join(map(encode_segment, table.right))),
        }.get(key)
        assert (getattr(h, key) if got is None else got) == value, key
    for side in ("left", "right"):
        assert [s.as_json() for s in table.wheel(side)] == doc["segments"][side]
    assert encode_table(table) == data
    assert zlib.crc32(data[:-4]) == doc["crc32"] and len(data) == doc["size_bytes"]


def test_header_range_errors_name_the_field():
    data = bytearray(encode_table(make_table([Segment(SLOPE, 5, slope=1)], [Segment(KEEP, 5)])))
    struct.pack_into("<I", data, 8, 50)  # period_us 50
    with pytest.raises(TableError, match="period_us is 50") as err:
        decode_table(bytes(data), "t.ukt")
    assert err.value.field == "header"


GOOD = encode_table(
    make_table(
        [
            Segment(SLOPE, 1, slope=70_000),
            Segment(SLOPE, 40, slope=0),
            Segment(SLOPE_CURVE, 9, slope=-3, curve=400),
        ],
        [Segment(CURVE, 50, curve=-9)],
    )
)


# Decode `data`; the only acceptable failure is a TableError.
def decode_or_refuse(data: bytes) -> None:
    try:
        table = decode_table(data, "fuzz")
    except TableError:
        return
    # what was accepted is a valid table (non-minimal varints may re-encode shorter)
    assert decode_table(encode_table(table)) == table
    for side in ("left", "right"):
        assert sum(s.ticks for s in table.wheel(side)) == table.header.total_ticks


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=200))
def test_random_bytes_never_raise_anything_but_table_error(data):
    decode_or_refuse(data)
    decode_or_refuse(b"UKTB\x01\x24" + data)


@settings(max_examples=300)
@given(
    st.lists(st.tuples(st.integers(0, len(GOOD) - 5), st.integers(0, 255)), min_size=1, max_size=6),
    st.booleans(),
    st.integers(0, len(GOOD)),
)
def test_mutated_tables_with_a_fixed_crc_are_refused_cleanly(edits, fix_crc, cut):
    data = bytearray(GOOD)
    for pos, value in edits:
        data[pos] = value
    if fix_crc:
        data[-4:] = struct.pack("<I", zlib.crc32(bytes(data[:-4])))
    decode_or_refuse(bytes(data))
    decode_or_refuse(bytes(data[:cut]))
