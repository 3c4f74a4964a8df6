"""The .ukt format: exact bits, round trips, the writer's orders, validation order, the stream
decoder, the older versions the host reads, and fuzzing of the decoders."""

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
    Codes,
    Segment,
    StreamDecoder,
    Table,
    TableError,
    TableHeader,
    best_order,
    choose_codes,
    decode_device_table,
    decode_table,
    encode_segment_v2,
    encode_table,
    encode_table_v2,
    exp_golomb_bits,
    exp_golomb_code,
    segment_bits,
    segment_size_v2,
    table_size,
    unzigzag,
    zigzag,
    zigzag32,
)

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors" / "tables"


# Every golden vector file as (name, document) (the host-only v2/ directory apart).
def vector_docs() -> list[tuple[str, dict]]:
    return [(p.stem, json.loads(p.read_text())) for p in sorted(VECTORS.glob("*.json"))]


segments = st.builds(
    Segment,
    kind=st.sampled_from([SLOPE, CURVE, KEEP, SLOPE_CURVE]),
    ticks=st.one_of(st.integers(1, 5000), st.integers(1, 2**28)),
    slope=st.one_of(st.integers(-3000, 3000), st.integers(-(2**31), 2**31 - 1)),
    curve=st.one_of(st.integers(-3000, 3000), st.integers(-(2**31), 2**31 - 1)),
).map(
    lambda s: Segment(
        s.kind,
        s.ticks,
        s.slope if s.kind in (SLOPE, SLOPE_CURVE) else 0,
        s.curve if s.kind in (CURVE, SLOPE_CURVE) else 0,
    )
)


# A valid table from two segment lists, total_ticks padded so both wheels last equally long.
def make_table(left: list[Segment], right: list[Segment], shifts=(3, 7), delta=0) -> Table:
    lt, rt = sum(s.ticks for s in left), sum(s.ticks for s in right)
    total = max(lt, rt)
    left = [*left, Segment(KEEP, total - lt)] if lt < total else left
    right = [*right, Segment(KEEP, total - rt)] if rt < total else right
    header = TableHeader(10_000, 1440, 32_500, 200_000, total, *shifts, delta)
    return Table(header, tuple(left), tuple(right))


# The table a StreamDecoder makes of `data` fed in pieces of `step` bytes (with or without the
# table's size given up front).
def stream_decode(data: bytes, step: int = 1, total: bool = True) -> Table:
    dec = StreamDecoder(len(data) if total else None, "s")
    got = []
    for k in range(0, len(data), step):
        got += dec.feed(data[k : k + step])
    dec.finish()
    assert dec.complete and dec.header is not None
    left = tuple(s for w, s in got if w == 0)
    return Table(dec.header, left, tuple(s for w, s in got if w == 1))


def test_zigzag_follows_the_documented_mapping():
    assert [zigzag(v) for v in (0, -1, 1, -2, 2)] == [0, 1, 2, 3, 4]
    assert zigzag(2**63 - 1) == 2**64 - 2 and zigzag(-(2**63)) == 2**64 - 1
    values = (0, -1, 1, -2, 2**31 - 1, -(2**31))
    assert [zigzag32(v) for v in values] == [0, 1, 2, 3, 2**32 - 2, 2**32 - 1]
    for v in (0, 5, -5, 2**63 - 1, -(2**63)):
        assert unzigzag(zigzag(v)) == v
    with pytest.raises(ValueError):
        zigzag32(2**31)


def test_exp_golomb_codes_are_the_documented_bits():
    assert [exp_golomb_code(u, 0) for u in range(4)] == ["1", "010", "011", "00100"]
    assert [exp_golomb_code(u, 2) for u in (0, 3, 4, 11, 12)] == [
        "100",
        "111",
        "01000",
        "01111",
        "0010000",
    ]
    # the largest value: 32 zeros, then m = 2^32 in 33 bits
    assert exp_golomb_code(2**32 - 1, 0) == "0" * 32 + "1" + "0" * 32
    for u in (0, 1, 7, 1000, 2**32 - 1):
        for k in (0, 3, 15):
            assert exp_golomb_bits(u, k) == len(exp_golomb_code(u, k))


def test_a_table_is_the_documented_bytes():
    # one tick: left SLOPE 1 slope 5, right SLOPE 1 slope -5; zigzag 10 and 9 code shortest
    # with k_slope 2: "00" kind, "1" (n - 1 = 0, k_ticks 0), then "01110" / "01101"
    table = Table(
        TableHeader(10_000, 1440, 32_500, 200_000, 1, 16, 0),
        (Segment(SLOPE, 1, slope=5),),
        (Segment(SLOPE, 1, slope=-5),),
    )
    data = encode_table(table)
    header = bytes.fromhex("554b5442 03 10 00 20 00 904e a00b 00 f4fd01 c09a0c 01")
    # stream bits 00101110 00101101, the least significant bit of each byte first
    assert data[:-4] == header + bytes([0x74, 0xB4])
    assert struct.unpack("<I", data[-4:])[0] == zlib.crc32(data[:-4])
    layout = decode_table(data).layout
    assert layout is not None
    assert (layout.header_bytes, layout.codes, layout.stream_order) == (21, Codes(0, 2, 0), "LR")
    assert layout.wheel_bits == (8, 8)


def test_v2_segments_are_leb128_of_the_documented_fields():
    # header (3 << 2) | SLOPE = 12, slope 300 -> zigzag 600 -> 0xd8 0x04
    assert encode_segment_v2(Segment(SLOPE, 3, slope=300)) == bytes([12, 0xD8, 0x04])
    assert encode_segment_v2(Segment(KEEP, 31)) == bytes([31 * 4 + 2])
    assert encode_segment_v2(Segment(KEEP, 32)) == bytes([0x82, 0x01])
    assert encode_segment_v2(Segment(SLOPE_CURVE, 1, slope=-1, curve=1)) == bytes([7, 1, 2])


@given(segments)
def test_v2_segment_size_matches_the_encoding(seg):
    size = segment_size_v2(seg.kind, seg.ticks, seg.slope, seg.curve)
    assert size == len(encode_segment_v2(seg))


@settings(max_examples=80, deadline=None)
@given(
    st.lists(segments, min_size=1, max_size=12),
    st.lists(segments, min_size=1, max_size=12),
    st.integers(0, 40),
    st.integers(0, 40),
    st.integers(-32_499, 32_767),  # the right radius stays > 0 (version 2 refuses it otherwise)
)
def test_tables_round_trip_byte_for_byte(left, right, s1, s2, delta):
    table = make_table(left, right, (s1, s2), delta)
    data = encode_table(table)
    decoded = decode_table(data)
    assert decoded == table
    assert encode_table(decoded) == data
    layout = decoded.layout
    assert layout is not None and layout.codes == choose_codes(table.left + table.right)
    assert len(data) == table_size(table.header, table.left + table.right, layout.codes)
    for w, segs in enumerate((table.left, table.right)):
        bits = sum(segment_bits(s.kind, s.ticks, s.slope, s.curve, layout.codes) for s in segs)
        assert bits == layout.wheel_bits[w]
    assert stream_decode(data) == table
    assert stream_decode(data, 3, total=False) == table
    assert decode_table(encode_table_v2(table)) == table


@settings(max_examples=40, deadline=None)
@given(st.lists(segments, min_size=1, max_size=20))
def test_the_writer_picks_each_order_for_the_fewest_bits_smallest_on_a_tie(segs):
    codes = choose_codes(segs)
    fields = {
        "k_ticks": [s.ticks - 1 for s in segs],
        "k_slope": [zigzag32(s.slope) for s in segs if s.kind in (SLOPE, SLOPE_CURVE)],
        "k_curve": [zigzag32(s.curve) for s in segs if s.kind in (CURVE, SLOPE_CURVE)],
    }
    for name, values in fields.items():
        costs = [sum(exp_golomb_bits(u, k) for u in values) for k in range(16)]
        assert getattr(codes, name) == costs.index(min(costs)), name
        assert best_order(values) == (costs.index(min(costs)), min(costs))


def test_the_writer_refuses_payloads_outside_int32():
    for seg in (Segment(SLOPE, 5, slope=2**31), Segment(CURVE, 5, curve=-(2**31) - 1)):
        with pytest.raises(ValueError, match="int32"):
            encode_table(make_table([seg], [Segment(KEEP, 5)]))


def test_crc_is_the_ieee_crc32_of_everything_before_it():
    table = make_table([Segment(SLOPE, 10, slope=9)], [Segment(KEEP, 10)])
    data = encode_table(table)
    ieee = crcmod.predefined.mkCrcFun("crc-32")
    assert ieee(b"123456789") == 0xCBF43926 == zlib.crc32(b"123456789")
    assert struct.unpack("<I", data[-4:])[0] == ieee(data[:-4])


def test_segments_interleave_by_start_tick_left_first_on_a_tie():
    table = make_table(
        [Segment(SLOPE, 3, slope=1), Segment(KEEP, 2), Segment(KEEP, 5)],
        [Segment(SLOPE, 5, slope=2), Segment(KEEP, 5)],
    )
    layout = decode_table(encode_table(table)).layout
    # starts: L0 R0 | L3 | L5 R5 (a tie: left first)
    assert layout is not None and layout.stream_order == "LRLLR"


def test_a_v2_table_reads_with_its_radii_and_converts_to_version_3():
    table = make_table([Segment(SLOPE, 300, slope=1)], [Segment(KEEP, 300)], (9, 17), -650)
    v2 = encode_table_v2(table)
    assert v2[:4] == b"UKTB" and v2[4] == 2 and v2[5] == 36
    fields = struct.unpack_from("<IHhIIIHHHH", v2, 8)
    assert fields == (10_000, 1440, -650, 32_500, 200_000, 300, 1, 1, 3, 2)
    old = decode_table(v2)
    assert old == table and old.header.wheel_radius_right_um == 31_850
    assert old.layout is not None and (old.layout.version, old.layout.header_bytes) == (2, 36)
    assert encode_table(old)[4] == 3
    with pytest.raises(TableError, match="format 2, the device takes 3"):
        decode_device_table(v2)


def test_a_version_1_table_reads_with_one_radius_and_the_device_refuses_it():
    table = make_table([Segment(SLOPE, 10, slope=9)], [Segment(KEEP, 10)])
    v2 = encode_table_v2(table)
    v1 = v2[:4] + b"\x01" + v2[5:-4]
    v1 += struct.pack("<I", zlib.crc32(v1))
    old = decode_table(v1, "old.ukt")
    assert old == table and old.header.wheel_radius_right_um == old.header.wheel_radius_um
    assert encode_table(old) == encode_table(table)  # what an upload of the old file sends
    with pytest.raises(TableError) as err:
        decode_device_table(v1, "old.ukt")
    assert (err.value.field, str(err.value)) == (
        "version",
        "old.ukt: version: format 1, the device takes 3",
    )
    bad = bytearray(v1)
    bad[14] = 1  # version 1 has no radius delta: its bytes 14-15 are reserved (0)
    bad[-4:] = struct.pack("<I", zlib.crc32(bad[:-4]))
    with pytest.raises(TableError, match="reserved"):
        decode_table(bytes(bad))


def test_the_host_only_v2_vector_reads_and_converts_to_its_v3_twin():
    doc = json.loads((VECTORS / "v2" / "step_and_hold.json").read_text())
    v3 = json.loads((VECTORS / "step_and_hold.json").read_text())
    table = decode_table(bytes.fromhex(doc["hex"]))
    assert table == decode_table(bytes.fromhex(v3["hex"]))
    assert encode_table(table).hex() == doc["as_version_3_hex"] == v3["hex"]
    assert doc["header"]["format_version"] == 2
    assert len(table.left) == doc["header"]["left_segments"]


@pytest.mark.parametrize("name,doc", [d for d in vector_docs() if "expect_error" in d[1]])
def test_bad_vectors_fail_the_documented_check(name, doc):
    data = bytes.fromhex(doc["hex"])
    with pytest.raises(TableError) as err:
        decode_device_table(data, name)
    assert err.value.field == doc["expect_error"]
    assert isinstance(err.value, InputError) and str(err.value).startswith(f"{name}: ")
    if doc.get("host_reads_it"):
        decode_table(data, name)
    else:
        with pytest.raises(TableError) as err:
            decode_table(data, name)
        assert err.value.field == doc["expect_error"]
    if doc["expect_error"] == "crc":  # a streaming reader meets the stream before the CRC
        return
    with pytest.raises(TableError) as err:
        stream_decode(data)
    assert err.value.field == doc["expect_error"]


def test_the_host_refuses_a_right_radius_of_0_and_the_device_does_not():
    doc = json.loads((VECTORS / "host" / "bad_right_radius.json").read_text())
    data = bytes.fromhex(doc["hex"])
    with pytest.raises(TableError, match="the right radius is not > 0") as err:
        decode_table(data)
    assert err.value.field == doc["expect_error"] == "header"
    assert doc["device_accepts_it"] and decode_device_table(data).header.wheel_radius_right_um == 0
    with pytest.raises(TableError, match="right radius"):
        stream_decode(data)
    dec = StreamDecoder(len(data), host=False)
    assert len(dec.feed(data)) == 2
    dec.finish()


def test_every_check_has_a_bad_vector():
    checks = {doc["expect_error"] for _, doc in vector_docs() if "expect_error" in doc}
    expected = {"size", "magic", "version", "header", "crc", "varint", "duration", "stream_length"}
    assert checks == expected


@pytest.mark.parametrize("name,doc", [d for d in vector_docs() if "expect_error" not in d[1]])
def test_good_vectors_decode_to_their_fields_and_re_encode(name, doc):
    data = bytes.fromhex(doc["hex"])
    table = decode_device_table(data, name)
    h, layout = table.header, table.layout
    assert layout is not None and layout.codes is not None
    for key, value in doc["header"].items():
        got = {
            "format_version": data[4],
            "header_bytes": layout.header_bytes,
            "k_ticks": layout.codes.k_ticks,
            "k_slope": layout.codes.k_slope,
            "k_curve": layout.codes.k_curve,
        }.get(key)
        assert (getattr(h, key) if got is None else got) == value, key
    for side in ("left", "right"):
        assert [s.as_json() for s in table.wheel(side)] == doc["segments"][side]
    assert list(layout.stream_order or "") == doc["stream_order"]
    assert encode_table(table) == data
    assert zlib.crc32(data[:-4]) == doc["crc32"] and len(data) == doc["size_bytes"]
    for step in (1, 2, 7, len(data)):
        assert stream_decode(data, step) == table
        assert stream_decode(data, step, total=False) == table


def test_the_stream_decoder_yields_each_segment_as_soon_as_its_bits_are_in():
    data = bytes.fromhex(json.loads((VECTORS / "curves.json").read_text())["hex"])
    table = decode_table(data)
    layout = table.layout
    assert layout is not None and layout.codes is not None
    order = list(zip(layout.stream_order or "", _in_stream_order(table), strict=True))
    ends, bit = [], 0
    for _, seg in order:
        bit += segment_bits(seg.kind, seg.ticks, seg.slope, seg.curve, layout.codes)
        ends.append(layout.header_bytes + (bit + 7) // 8)  # bytes needed for this segment
    dec = StreamDecoder(len(data))
    seen = 0
    for k in range(len(data)):
        seen += len(dec.feed(data[k : k + 1]))
        assert seen == sum(1 for e in ends if e <= k + 1), k
    assert dec.complete and seen == len(order)
    dec.finish()


# Both wheels' segments in stream order (by start tick, left first on a tie).
def _in_stream_order(table: Table) -> list[Segment]:
    out = []
    for side, segs in (("L", table.left), ("R", table.right)):
        start = 0
        for seg in segs:
            out.append((start, side, seg))
            start += seg.ticks
    return [seg for _, _, seg in sorted(out, key=lambda x: (x[0], x[1]))]


def test_the_stream_decoder_refuses_bytes_past_the_table():
    data = encode_table(make_table([Segment(SLOPE, 5, slope=1)], [Segment(KEEP, 5)]))
    dec = StreamDecoder(None, "s")
    dec.feed(data)
    assert dec.size_bytes == len(data)
    with pytest.raises(TableError) as err:
        dec.feed(b"\0")
    assert err.value.field == "stream_length"
    dec = StreamDecoder(len(data), "s")
    dec.feed(data[:-1])
    with pytest.raises(TableError) as err:
        dec.finish()
    assert err.value.field == "size"


def test_header_range_errors_name_the_field():
    table = make_table([Segment(SLOPE, 5, slope=1)], [Segment(KEEP, 5)])
    with pytest.raises(ValueError, match="period_us is 50"):
        encode_table(replace(table, header=replace(table.header, period_us=50)))
    data = bytearray(encode_table(table))
    data[9] = 50  # period_us: 10000 was 0x90 0x4e, now a 1-byte 50
    data[-4:] = struct.pack("<I", zlib.crc32(bytes(data[:-4])))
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


# Decode `data`; the only acceptable failure is a TableError, and the stream decoder agrees.
def decode_or_refuse(data: bytes) -> None:
    try:
        table = decode_table(data, "fuzz")
    except TableError as exc:
        if len(data) >= 5 and data[4] == 3 and exc.field != "crc":
            with pytest.raises(TableError) as err:
                stream_decode(data)
            assert err.value.field == exc.field
        return
    # what was accepted is a valid table (non-minimal varints may re-encode shorter)
    assert decode_table(encode_table(table)) == table
    for side in ("left", "right"):
        assert sum(s.ticks for s in table.wheel(side)) == table.header.total_ticks
    if data[4] == 3:
        assert stream_decode(data) == table


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=200))
def test_random_bytes_never_raise_anything_but_table_error(data):
    decode_or_refuse(data)
    decode_or_refuse(b"UKTB\x03" + data)
    decode_or_refuse(b"UKTB\x02\x24" + data)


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
