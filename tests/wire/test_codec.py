"""COBS, CRC, frame and message codec: reference cross-checks, round trips, hostile input."""

from __future__ import annotations

import contextlib

import cobs.cobs as ref_cobs
import crcmod.predefined
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uktool.wire import cobs, codec
from uktool.wire import generated as g
from uktool.wire.crc import crc16, crc32
from uktool.wire.errors import CodecError, CrcError, FieldValueError, FrameError

REF_CRC16 = crcmod.predefined.mkCrcFun("x-25")  # X-25 = MCRF4XX with a final XOR of 0xFFFF
REF_CRC32 = crcmod.predefined.mkCrcFun("crc-32")


def test_crc_check_values():
    assert crc16(b"123456789") == 0x6F91
    assert crc32(b"123456789") == 0xCBF43926


@given(st.binary(max_size=300))
def test_crc16_matches_crcmod(data):
    assert crc16(data) == REF_CRC16(data) ^ 0xFFFF


@given(st.binary(max_size=300))
def test_crc32_matches_crcmod(data):
    assert crc32(data) == REF_CRC32(data)


@given(st.binary(max_size=700))
def test_cobs_matches_reference_package(data):
    enc = cobs.encode(data)
    assert enc == ref_cobs.encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + 1 + len(data) // 254
    assert cobs.decode(enc) == data


@given(st.binary(max_size=100))
def test_cobs_decode_rejects_like_reference(data):
    try:
        ref = ref_cobs.decode(data)
    except ref_cobs.DecodeError:
        ref = None
    try:
        ours = cobs.decode(data)
    except CodecError:
        ours = None
    if data:  # the reference decodes b"" to b""; a frame is never empty
        assert ours == ref


def _message_strategy(name: str):
    lay = codec.BY_NAME[name]
    kwargs = {
        n: st.integers(*codec.FIELD_RANGES[t])
        for n, t in zip(lay.scalar_names, lay.scalar_types, strict=True)
    }
    if lay.tail is not None:
        n_min, n_max = lay.min_len - lay.fixed.size, lay.max_len - lay.fixed.size
        kwargs[lay.tail] = st.binary(min_size=n_min, max_size=n_max)
    return st.builds(lay.cls, **kwargs)


ANY_MESSAGE = st.one_of([_message_strategy(n) for n in codec.BY_NAME])


@settings(max_examples=400)
@given(ANY_MESSAGE, st.integers(0, 255))
def test_every_message_round_trips_within_64_bytes(msg, seq):
    wire = codec.encode(msg, seq)
    assert len(wire) <= 64
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert codec.decode(wire) == (seq, msg)
    assert codec.from_fields(msg.NAME, codec.to_fields(msg)) == msg


def test_every_message_class_is_covered():
    assert {c.NAME for c in g.MESSAGE_CLASSES.values()} == set(g.MESSAGES)


@settings(max_examples=500)
@given(st.binary(max_size=120))
def test_decode_raises_only_codec_errors(data):
    with contextlib.suppress(CodecError):
        codec.decode(data)


@settings(max_examples=300)
@given(ANY_MESSAGE, st.integers(0, 255), st.data())
def test_up_to_three_bit_errors_in_a_body_are_always_caught(msg, seq, data):
    body = cobs.decode(codec.encode(msg, seq)[:-1])
    nbits = len(body) * 8
    flips = data.draw(st.lists(st.integers(0, nbits - 1), min_size=1, max_size=3, unique=True))
    bad = bytearray(body)
    for b in flips:
        bad[b // 8] ^= 1 << (b % 8)
    with pytest.raises(CrcError):
        codec.decode_frame(cobs.encode(bytes(bad)))


def test_oversize_and_short_frames_are_frame_errors():
    with pytest.raises(FrameError):
        codec.decode_frame(cobs.encode(bytes(range(1, 64))) + b"\x00")
    with pytest.raises(FrameError):
        codec.decode_frame(cobs.encode(b"\x02\x00\x01") + b"\x00")


def test_encode_refuses_values_that_do_not_fit():
    with pytest.raises(FieldValueError, match=r"PARAM_SET\.value"):
        codec.encode(g.ParamSet(1, 2**31), 0)
    with pytest.raises(FieldValueError, match="payload of 59"):
        codec.encode(g.UploadData(b"x" * 59), 0)
    with pytest.raises(FieldValueError):
        codec.encode(g.UploadData(b""), 0)


def _stream_parts():
    frame = st.tuples(ANY_MESSAGE, st.integers(0, 255)).map(lambda t: codec.encode(*t))
    garbage = st.binary(min_size=1, max_size=90).map(lambda b: b + b"\x00")
    return st.lists(st.tuples(st.booleans(), frame, garbage), max_size=12)


@settings(max_examples=200)
@given(_stream_parts(), st.lists(st.integers(1, 40), max_size=8))
def test_deframer_resyncs_after_garbage_and_delivers_every_frame(parts, cuts):
    stream = b""
    expected = []
    for with_garbage, frame, garbage in parts:
        if with_garbage:
            stream += garbage
            # A garbage chunk is only ever accepted if it is itself a valid frame.
            with contextlib.suppress(CodecError):
                expected.append(codec.decode_frame(garbage))
        stream += frame
        expected.append(codec.decode_frame(frame))
    d = codec.Deframer()
    got, pos = [], 0
    for c in [*cuts, len(stream)]:  # feed in arbitrary pieces
        got += d.feed(stream[pos : pos + c])
        pos += c
    got += d.feed(stream[pos:])
    assert got == expected
    assert d.stats.frames == len(expected)


def test_deframer_counts_oversize_once_and_recovers():
    d = codec.Deframer()
    ping = codec.encode(g.Ping(), 1)
    assert d.feed(b"\x55" * 500 + b"\x00" + ping) == [codec.decode_frame(ping)]
    assert (d.stats.oversize, d.stats.bad_frame, d.stats.bad_crc) == (1, 1, 0)


def test_full_data_frame_is_exactly_64_bytes():
    assert codec.wire_size(g.UploadData(b"\x00" * 58)) == 64
    assert codec.wire_size(g.UploadData(b"\xff" * 58)) == 64
    assert codec.wire_size(g.Ack()) == 6
