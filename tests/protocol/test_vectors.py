"""Golden vectors: fresh, complete, byte-exact, and checked against independent references."""

from __future__ import annotations

import json
import struct

import cobs.cobs as ref_cobs
import crcmod.predefined
import pytest

from ukgen import wire_vectors as vectors
from ukgen.run import stale
from uktool.source_tree import SOURCE_ROOT
from uktool.wire import codec
from uktool.wire import generated as g

FRAMES = json.loads((vectors.vector_dir(SOURCE_ROOT) / "frames.json").read_text())
BAD = json.loads((vectors.vector_dir(SOURCE_ROOT) / "bad_frames.json").read_text())
REF_CRC16 = crcmod.predefined.mkCrcFun("x-25")
PACK = {"u8": "B", "i8": "b", "u16": "H", "i16": "h", "u32": "I", "i32": "i"}


def test_vector_files_are_fresh():
    assert stale(vectors.outputs(SOURCE_ROOT)) == [], "run `python tools/gen.py`"


def test_vectors_carry_the_schema_hash():
    assert FRAMES["schema_hash"] == f"0x{g.SCHEMA_HASH:08X}" == BAD["schema_hash"]


def test_every_message_has_golden_frames():
    assert {f["name"] for f in FRAMES["frames"]} == set(g.MESSAGES)
    assert {0, 255} <= {f["seq"] for f in FRAMES["frames"]}


@pytest.mark.parametrize("vec", FRAMES["frames"], ids=lambda v: f"{v['name']}-{v['seq']}")
def test_golden_frame_decodes_and_reencodes_byte_for_byte(vec):
    wire = bytes.fromhex(vec["wire_hex"])
    seq, msg = codec.decode(wire)
    assert (seq, msg.NAME, msg.TYPE) == (vec["seq"], vec["name"], vec["type"])
    assert codec.to_fields(msg) == vec["fields"]
    assert codec.encode(codec.from_fields(vec["name"], vec["fields"]), seq) == wire


@pytest.mark.parametrize("vec", FRAMES["frames"], ids=lambda v: f"{v['name']}-{v['seq']}")
def test_golden_frame_matches_independent_construction(vec):
    # Pack the payload straight from the definition's offsets with struct, CRC with crcmod,
    # stuff with the `cobs` package: none of the codec's own code.
    _id, _kind, _reply, _lo, _hi, fields, _ro, _sl = g.MESSAGES[vec["name"]]
    payload = bytearray()
    for name, ftype, offset, *_ in fields:
        assert len(payload) == offset
        value = vec["fields"][name]
        if ftype == "bytes":
            payload += bytes.fromhex(value)
        else:
            payload += struct.pack("<" + PACK[ftype], value)
    assert payload.hex() == vec["payload_hex"]
    body = bytes([vec["type"], vec["seq"]]) + payload
    crc = REF_CRC16(body) ^ 0xFFFF
    assert f"0x{crc:04X}" == vec["crc16"]
    wire = ref_cobs.encode(body + struct.pack("<H", crc)) + b"\x00"
    assert wire == bytes.fromhex(vec["wire_hex"])


# What each bad stream must give, stated here by hand from the receiver rules of spec.md §2.
EXPECTED_BAD = {
    "wrong_crc": (["STATUS_GET"], 1, 0),
    "truncated": (["PING"], 0, 1),
    "truncated_no_delimiter": ([], 1, 0),
    "oversize": (["PING"], 0, 1),
    "max_size_ok": (["UPLOAD_DATA"], 0, 0),
    "stray_delimiters": (["PING", "STATUS_GET"], 0, 0),
    "garbage_between": (["PING", "STATUS_GET"], 0, 1),
    "bad_cobs": (["PING"], 0, 1),
    "too_short": (["PING"], 0, 1),
    "bad_length": (["PayloadLengthError"], 0, 0),
    "unknown_type": (["UnknownMessageError"], 0, 0),
}


@pytest.mark.parametrize("case", BAD["cases"], ids=lambda c: c["name"])
def test_bad_stream_outcome(case):
    stream = bytes.fromhex(case["stream_hex"])
    assert vectors.outcome(stream) == case["expect"]
    names, bad_crc, bad_frame = EXPECTED_BAD[case["name"]]
    got = [f.get("message", f.get("error")) for f in case["expect"]["frames"]]
    assert (got, case["expect"]["bad_crc"], case["expect"]["bad_frame"]) == (
        names,
        bad_crc,
        bad_frame,
    )


def test_all_bad_cases_are_listed():
    assert {c["name"] for c in BAD["cases"]} == set(EXPECTED_BAD)
    assert (
        len(
            bytes.fromhex(next(c for c in BAD["cases"] if c["name"] == "max_size_ok")["stream_hex"])
        )
        == 64
    )
