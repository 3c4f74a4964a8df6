"""Golden frame vectors (protocol/vectors/frames.json, bad_frames.json) built from the codec.

`python tools/gen.py ROOT` writes both files (with --check, lists them when stale).

The examples are fixed (no randomness): for every message, field values at the low end, the high
end and in between, with seqs 0, 255 and values that put zero bytes in the body (COBS at work).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from uktool.wire import generated as g
from uktool.wire.codec import (
    BY_NAME,
    FIELD_RANGES,
    Deframer,
    decode_payload,
    encode,
    encode_frame,
    encode_payload,
    to_fields,
)
from uktool.wire.crc import crc16
from uktool.wire.errors import CodecError


# Where the vector files live in the source tree rooted at `root`.
def vector_dir(root: Path) -> Path:
    """protocol/vectors/ under `root`."""
    return root / "protocol" / "vectors"


# Three example value sets for a message: all-low, all-high, and a mixed pattern.
def _examples(name: str) -> list[dict[str, Any]]:
    lay = BY_NAME[name]
    out = []
    for variant in range(3):
        vals: dict[str, Any] = {}
        for k, (fname, ftype) in enumerate(zip(lay.scalar_names, lay.scalar_types, strict=True)):
            lo, hi = FIELD_RANGES[ftype]
            mid = lo + (hi - lo) * (k + 1) // (len(lay.scalar_names) + 2)
            vals[fname] = (lo, hi, mid)[variant]
        if lay.tail is not None:
            n = (lay.min_len - lay.fixed.size, lay.max_len - lay.fixed.size, 7)[variant]
            vals[lay.tail] = bytes((i * 37 + variant) & 0xFF for i in range(n))
        out.append(vals)
    if not lay.scalar_names and lay.tail is None:
        out = out[:1]
    return out


# Every good frame: name, seq, fields, payload, body, CRC and wire bytes.
def good_frames() -> list[dict[str, Any]]:
    """The entries of frames.json."""
    out = []
    seqs = (0, 255, 0x5A)
    for name in BY_NAME:
        lay = BY_NAME[name]
        for i, vals in enumerate(_examples(name)):
            msg = lay.cls(**vals)
            seq = seqs[i % 3]
            wire = encode(msg, seq)
            payload = encode_payload(msg)
            body = bytes((lay.cls.TYPE, seq)) + payload
            out.append(
                {
                    "name": name,
                    "type": lay.cls.TYPE,
                    "seq": seq,
                    "fields": to_fields(msg),
                    "payload_hex": payload.hex(),
                    "body_hex": body.hex(),
                    "crc16": f"0x{crc16(body):04X}",
                    "wire_hex": wire.hex(),
                }
            )
    return out


# What a Deframer delivers from a stream, and what the message layer makes of each frame.
def outcome(stream: bytes) -> dict[str, Any]:
    """Frames delivered, their message-level result, and the drop counters."""
    d = Deframer()
    frames = []
    for f in d.feed(stream):
        entry: dict[str, Any] = {"type": f.type, "seq": f.seq, "payload_hex": f.payload.hex()}
        try:
            entry["message"] = type(decode_payload(f)).NAME
        except CodecError as exc:
            entry["error"] = type(exc).__name__
        frames.append(entry)
    s = d.stats
    return {
        "frames": frames,
        "bad_crc": s.bad_crc,
        "bad_frame": s.bad_frame,
        "oversize": s.oversize,
    }


# The bad-stream cases of bad_frames.json.
def bad_streams() -> list[dict[str, Any]]:
    """(name, description, stream) cases with the outcome the codec computes."""
    ping = encode(g.Ping(), 3)
    status = encode(g.StatusGet(), 4)
    data = encode(g.UploadData(bytes(range(1, 59))), 9)  # a full 64-byte frame
    bad_crc = bytearray(ping)
    bad_crc[-2] ^= 0x01
    cases = [
        (
            "wrong_crc",
            "PING with one CRC bit flipped, then a good STATUS_GET",
            bytes(bad_crc) + status,
        ),
        (
            "truncated",
            "the first half of a STATUS_GET (its tail lost), then a good PING",
            status[: len(status) // 2] + b"\x00" + ping,
        ),
        (
            "truncated_no_delimiter",
            "a half frame running straight into a good PING: both lost",
            status[: len(status) // 2] + ping,
        ),
        (
            "oversize",
            "70 non-zero bytes then a delimiter, then a good PING",
            bytes([0x41] * 70) + b"\x00" + ping,
        ),
        ("max_size_ok", "a full 64-byte UPLOAD_DATA frame is accepted", data),
        (
            "stray_delimiters",
            "delimiters before, between and after frames are ignored",
            b"\x00\x00" + ping + b"\x00\x00\x00" + status + b"\x00",
        ),
        (
            "garbage_between",
            "line noise between two frames, ended by the next delimiter",
            ping + bytes([0x13, 0x37, 0xFF, 0x80, 0x01]) + b"\x00" + status,
        ),
        ("bad_cobs", "a COBS code byte pointing past the frame end", b"\x09\x02\x03\x00" + ping),
        ("too_short", "a valid COBS frame of 3 body bytes", b"\x04\x02\x03\x04\x00" + ping),
        (
            "bad_length",
            "valid CRC but HELLO with a 2-byte payload: NAK BAD_LENGTH",
            encode_frame(g.Hello.TYPE, 1, b"\x01\x02"),
        ),
        ("unknown_type", "valid CRC, type 0x7F: NAK UNKNOWN_MESSAGE", encode_frame(0x7F, 2, b"")),
    ]
    return [
        {"name": n, "description": d, "stream_hex": s.hex(), "expect": outcome(s)}
        for n, d, s in cases
    ]


# JSON texts of both files.
def render() -> dict[str, str]:
    """File name -> text."""
    head = {"protocol_version": g.PROTOCOL_VERSION, "schema_hash": f"0x{g.SCHEMA_HASH:08X}"}
    return {
        "frames.json": json.dumps({**head, "frames": good_frames()}, indent=1) + "\n",
        "bad_frames.json": json.dumps({**head, "cases": bad_streams()}, indent=1) + "\n",
    }


# Both files' paths under `root` and their texts.
def outputs(root: Path) -> dict[Path, str]:
    """frames.json and bad_frames.json: path -> text."""
    return {vector_dir(root) / name: text for name, text in render().items()}
