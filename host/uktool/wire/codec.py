"""Frames and messages: encode to wire bytes, decode from them. Pure functions, no I/O.

wire = COBS(type | seq | payload | crc16 little-endian) + 0x00, at most 64 bytes. Message layouts
come from the generated module (protocol/uktool-protocol.yaml). Decoding raises only CodecError
subclasses, whatever the input.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, fields
from typing import Any

from uktool.wire import cobs, generated
from uktool.wire.crc import crc16
from uktool.wire.errors import (
    CodecError,
    CrcError,
    FieldValueError,
    FrameError,
    PayloadLengthError,
    UnknownMessageError,
)

MAX_FRAME_BYTES: int = generated.PROTOCOL["max_frame_bytes"]
MAX_BODY_BYTES: int = generated.PROTOCOL["max_body_bytes"]
MAX_PAYLOAD_BYTES: int = generated.PROTOCOL["max_payload_bytes"]
MIN_BODY_BYTES = 4  # type, seq, crc16
_STRUCT_CODES = {"u8": "B", "i8": "b", "u16": "H", "i16": "h", "u32": "I", "i32": "i"}
FIELD_RANGES = {
    "u8": (0, 0xFF),
    "i8": (-0x80, 0x7F),
    "u16": (0, 0xFFFF),
    "i16": (-0x8000, 0x7FFF),
    "u32": (0, 0xFFFFFFFF),
    "i32": (-0x80000000, 0x7FFFFFFF),
}


@dataclass(frozen=True)
class Frame:
    """A decoded frame body: type id, sequence number and raw payload."""

    type: int
    seq: int
    payload: bytes


@dataclass(frozen=True)
class Layout:
    """How one message's fields sit in its payload."""

    name: str
    cls: type
    kind: str
    reply: str | None
    fixed: struct.Struct  # the scalar fields, in order
    scalar_names: tuple[str, ...]
    scalar_types: tuple[str, ...]
    tail: str | None  # name of the trailing bytes field, if any
    min_len: int
    max_len: int
    read_only: bool
    sessionless: bool


# Build the layout of every message from the generated tables.
def _layouts() -> dict[int, Layout]:
    out = {}
    for name, (mid, kind, reply, lo, hi, flds, ro, sl) in generated.MESSAGES.items():
        scalars = [f for f in flds if f[1] != "bytes"]
        tail = next((f[0] for f in flds if f[1] == "bytes"), None)
        fmt = "<" + "".join(_STRUCT_CODES[f[1]] for f in scalars)
        out[mid] = Layout(
            name,
            generated.MESSAGE_CLASSES[mid],
            kind,
            reply,
            struct.Struct(fmt),
            tuple(f[0] for f in scalars),
            tuple(f[1] for f in scalars),
            tail,
            lo,
            hi,
            ro,
            sl,
        )
    return out


LAYOUTS: dict[int, Layout] = _layouts()
BY_NAME: dict[str, Layout] = {lay.name: lay for lay in LAYOUTS.values()}


# Frame body -> wire bytes (COBS + delimiter).
def encode_frame(type_id: int, seq: int, payload: bytes) -> bytes:
    """Wire bytes of one frame; raises FieldValueError if it cannot be sent."""
    if not (0 <= type_id <= 0xFF and 0 <= seq <= 0xFF):
        raise FieldValueError(f"frame type {type_id} / seq {seq} must be 0..255")
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise FieldValueError(f"payload of {len(payload)} bytes is over {MAX_PAYLOAD_BYTES}")
    body = bytes((type_id, seq)) + payload
    return cobs.encode(body + crc16(body).to_bytes(2, "little")) + b"\x00"


# Wire bytes of one frame (delimiter optional) -> Frame; CodecError on anything malformed.
def decode_frame(wire: bytes) -> Frame:
    """Check size, COBS and CRC of one frame and return its parts."""
    data = bytes(wire[:-1]) if wire[-1:] == b"\x00" else bytes(wire)
    if len(data) + 1 > MAX_FRAME_BYTES:
        raise FrameError(f"frame of {len(data) + 1} bytes is over {MAX_FRAME_BYTES}")
    body = cobs.decode(data)
    if len(body) < MIN_BODY_BYTES:
        raise FrameError(f"frame body of {len(body)} bytes is under {MIN_BODY_BYTES}")
    if crc16(body) != 0:  # reflected CRC without final XOR: residue over data + crc is 0
        got = int.from_bytes(body[-2:], "little")
        raise CrcError(f"CRC 0x{got:04X} does not match 0x{crc16(body[:-2]):04X}")
    return Frame(body[0], body[1], body[2:-2])


# Message object -> payload bytes.
def encode_payload(msg: Any) -> bytes:
    """Pack a message dataclass into its payload; FieldValueError on out-of-range values."""
    lay = LAYOUTS.get(getattr(msg, "TYPE", -1))
    if lay is None or not isinstance(msg, lay.cls):
        raise FieldValueError(f"{msg!r} is not a protocol message")
    values = []
    for name, ftype in zip(lay.scalar_names, lay.scalar_types, strict=True):
        v = getattr(msg, name)
        lo, hi = FIELD_RANGES[ftype]
        if not isinstance(v, int) or not lo <= v <= hi:
            raise FieldValueError(f"{lay.name}.{name}: {v!r} does not fit {ftype} ({lo}..{hi})")
        values.append(v)
    out = lay.fixed.pack(*values)
    if lay.tail is not None:
        out += bytes(getattr(msg, lay.tail))
    if not lay.min_len <= len(out) <= lay.max_len:
        raise FieldValueError(
            f"{lay.name}: payload of {len(out)} bytes, allowed {lay.min_len}..{lay.max_len}"
        )
    return out


# Frame -> message object.
def decode_payload(frame: Frame) -> Any:
    """Unpack a frame's payload into its message dataclass."""
    lay = LAYOUTS.get(frame.type)
    if lay is None:
        raise UnknownMessageError(f"unknown message type 0x{frame.type:02X}")
    n = len(frame.payload)
    if not lay.min_len <= n <= lay.max_len:
        raise PayloadLengthError(
            f"{lay.name} payload of {n} bytes, allowed {lay.min_len}..{lay.max_len}"
        )
    values = dict(zip(lay.scalar_names, lay.fixed.unpack_from(frame.payload), strict=True))
    if lay.tail is not None:
        values[lay.tail] = bytes(frame.payload[lay.fixed.size :])
    return lay.cls(**values)


# Message + seq -> wire bytes.
def encode(msg: Any, seq: int) -> bytes:
    """Wire bytes of `msg` sent with sequence number `seq`."""
    return encode_frame(msg.TYPE, seq, encode_payload(msg))


# Wire bytes -> (seq, message).
def decode(wire: bytes) -> tuple[int, Any]:
    """Decode one complete frame (delimiter optional) into its seq and message."""
    frame = decode_frame(wire)
    return frame.seq, decode_payload(frame)


# Wire size of a message, for window accounting.
def wire_size(msg: Any) -> int:
    """Bytes `msg` takes on the wire, delimiter included."""
    return len(encode(msg, 0))


# A message's fields as a plain dict (bytes as hex), for vectors and logs.
def to_fields(msg: Any) -> dict[str, Any]:
    """Field name -> value, with bytes fields as lowercase hex strings."""
    return {
        f.name: (
            getattr(msg, f.name).hex()
            if isinstance(getattr(msg, f.name), bytes)
            else getattr(msg, f.name)
        )
        for f in fields(msg)
    }


# Inverse of to_fields: build a message from its name and a plain dict.
def from_fields(name: str, values: dict[str, Any]) -> Any:
    """Message `name` with `values` (bytes fields given as hex)."""
    lay = BY_NAME.get(name)
    if lay is None:
        raise UnknownMessageError(f"unknown message {name!r}")
    kwargs = dict(values)
    if lay.tail is not None:
        kwargs[lay.tail] = bytes.fromhex(kwargs[lay.tail])
    try:
        return lay.cls(**kwargs)
    except TypeError as exc:
        raise FieldValueError(f"{name}: {exc}") from None


@dataclass
class DeframerStats:
    """Counters of what a Deframer dropped, as STATUS counts them on the device."""

    frames: int = 0
    bad_crc: int = 0
    bad_frame: int = 0  # bad COBS, too short
    oversize: int = 0  # more than 63 bytes without a delimiter (also counted in bad_frame)


class Deframer:
    """Splits a byte stream at 0x00 delimiters into valid frames, dropping and counting bad ones."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflowed = False
        self.stats = DeframerStats()
        self.last_error: CodecError | None = None

    # Feed received bytes; return the valid frames completed by them, in order.
    def feed(self, data: bytes) -> list[Frame]:
        """Process `data`; bad frames are counted in `stats`, never raised."""
        out = []
        for byte in data:
            if byte != 0:
                if len(self._buf) < MAX_FRAME_BYTES - 1:
                    self._buf.append(byte)
                elif not self._overflowed:
                    self._overflowed = True
                    self.stats.oversize += 1
                    self.stats.bad_frame += 1
                continue
            frame = self._finish()
            if frame is not None:
                out.append(frame)
        return out

    # A delimiter arrived: decode what was collected.
    def _finish(self) -> Frame | None:
        data, overflowed = bytes(self._buf), self._overflowed
        self._buf.clear()
        self._overflowed = False
        if overflowed or not data:
            return None
        try:
            frame = decode_frame(data)
        except CrcError as exc:
            self.stats.bad_crc += 1
            self.last_error = exc
            return None
        except CodecError as exc:
            self.stats.bad_frame += 1
            self.last_error = exc
            return None
        self.stats.frames += 1
        return frame


# The requests of one upload: UPLOAD_BEGIN, the data chunks in order, UPLOAD_COMMIT.
def upload_requests(table: bytes, max_frame_bytes: int = MAX_FRAME_BYTES) -> list[Any]:
    """Messages that upload `table` in chunks that fit frames of `max_frame_bytes` (INFO)."""
    from uktool.wire.crc import table_crc32

    chunk = min(MAX_PAYLOAD_BYTES, max_frame_bytes - (MAX_FRAME_BYTES - MAX_PAYLOAD_BYTES))
    if chunk < 1:
        raise FieldValueError(f"max_frame_bytes {max_frame_bytes} leaves no room for data")
    if not 0 < len(table) <= 0xFFFF:
        raise FieldValueError(f"table of {len(table)} bytes: must be 1..65535")
    data = [generated.UploadData(bytes(table[i : i + chunk])) for i in range(0, len(table), chunk)]
    return [generated.UploadBegin(len(table), table_crc32(table)), *data, generated.UploadCommit()]
