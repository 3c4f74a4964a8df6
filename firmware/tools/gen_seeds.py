#!/usr/bin/env python3
"""Seed corpora for the libFuzzer targets from protocol/vectors.

Usage: gen_seeds.py VECTORS_DIR FUZZ_BUILD_DIR
frames: every golden frame, every bad stream, and whole sessions (HELLO with the right schema hash,
a pipelined upload of each golden table, RUN, STOP, ESTOP; and the same with an ESTOP right behind
the first chunk). table: every golden table.
"""

import json
import sys
import zlib
from pathlib import Path


# CRC-16/MCRF4XX of a byte string.
def crc16(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc


# COBS-encode a body (< 254 bytes) and add the delimiter.
def cobs(body: bytes) -> bytes:
    out, block = bytearray(), bytearray()
    for b in body:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
    out += bytes([len(block) + 1]) + block
    return bytes(out) + b"\0"


# One wire frame.
def frame(msg_type: int, seq: int, payload: bytes = b"") -> bytes:
    body = bytes([msg_type, seq & 0xFF]) + payload
    return cobs(body + crc16(body).to_bytes(2, "little"))


# A session that uploads and runs one table (with `early_estop`, an ESTOP right behind the first
# chunk, while that chunk waits on the EEPROM).
def session(version: int, schema: int, table: bytes, early_estop: bool = False) -> bytes:
    out, seq = bytearray(frame(0x01, 0, bytes([version]) + schema.to_bytes(4, "little"))), 1
    crc = int.from_bytes(table[-4:], "little")
    out += frame(0x10, seq, len(table).to_bytes(2, "little") + crc.to_bytes(4, "little"))
    seq += 1
    for off in range(0, len(table), 58):
        out += frame(0x11, seq, table[off:off + 58])
        seq += 1
        if early_estop and off == 0:
            out += frame(0x22, seq)
            seq += 1
    for t, p in ((0x12, b""), (0x03, b""), (0x20, crc.to_bytes(4, "little")), (0x02, b""),
                 (0x21, b""), (0x22, b""), (0x23, b"")):
        out += frame(t, seq, p)
        seq += 1
    return bytes(out)


# A JSON file's content, or {} when it does not exist.
def load(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


# Write the corpora.
def main() -> int:
    vectors, build = Path(sys.argv[1]), Path(sys.argv[2])
    frames_dir, table_dir = build / "seeds_frames", build / "seeds_table"
    for d in (frames_dir, table_dir):
        d.mkdir(parents=True, exist_ok=True)
    fdoc = load(vectors / "frames.json")
    for i, f in enumerate(fdoc.get("frames", [])):
        (frames_dir / f"frame_{i:03d}").write_bytes(bytes.fromhex(f["wire_hex"]))
    bdoc = load(vectors / "bad_frames.json")
    for i, c in enumerate(bdoc.get("cases", [])):
        (frames_dir / f"bad_{i:03d}").write_bytes(bytes.fromhex(c["stream_hex"]))
    version = int(fdoc.get("protocol_version", 1))
    schema = fdoc.get("schema_hash", 0)
    schema = int(schema, 16) if isinstance(schema, str) else int(schema)
    for path in sorted((vectors / "tables").glob("**/*.json")):
        t = json.loads(path.read_text())
        data = bytes.fromhex(t["hex"])
        (table_dir / path.stem).write_bytes(data)
        if "expect_error" not in t and zlib.crc32(data[:-4]) == int.from_bytes(data[-4:], "little"):
            (frames_dir / f"session_{path.stem}").write_bytes(session(version, schema, data))
            (frames_dir / f"estop_{path.stem}").write_bytes(session(version, schema, data, True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
