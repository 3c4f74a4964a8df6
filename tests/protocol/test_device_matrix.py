"""One device behaviour (issue 13, item 8): the Python emulator and the firmware on simavr answer
every request at every payload length (0 .. max + 3) in every state the host can put the device in
the same way, and leave the same state and the same sequence state behind.

Each case: HELLO at a fresh seq s (the link state is known: next_seq = s + 1, nothing
remembered), the request with an all-zero payload of the case's length at s + 1 (in sequence) or
s + 5 (out of sequence), then a STATUS_GET probe at the seq the device expects if the request
advanced the sequence (s + 2, or s + 1 after an out-of-sequence one): STATUS says it did (and
gives the state left behind), NAK SEQ_GAP says it did not and names next_seq. Replies are reduced
to what both targets must agree on (NAK error and next_seq relative to s, INFO session_ok,
STATUS state and fault bits, PARAM_VALUE id and value). The order of checks is spec §3/§4's:
ESTOP acts first, a HELLO of a bad length is refused without touching the sequence, then the
session, the sequence, the state (noop requests are ACKed whatever their payload), the payload
length, and the request's own checks."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from tests.conftest import avr_unavailable, start_robot

from uktool.device.ports import open_stream
from uktool.trajectory.format import Segment, Table, TableHeader, encode_table
from uktool.wire import generated as g
from uktool.wire.codec import LAYOUTS, Deframer, decode_payload, encode_frame
from uktool.wire.crc import table_crc32

S, E = g.State, g.ErrorCode
REQUESTS = sorted(t for t, lay in LAYOUTS.items() if lay.kind == "REQUEST")
STAGED_LEN = 100  # total_len of the upload that holds the device in RECEIVING
KEEP = 2


# A stand-still table that runs for `ticks` (long enough to stay RUNNING through a state's cases).
def long_table(ticks: int = 360_000) -> bytes:
    header = TableHeader(10_000, 1440, 32_500, 200_000, ticks, 0, 0)
    return encode_table(Table(header, (Segment(KEEP, ticks),), (Segment(KEEP, ticks),)))


TABLE = long_table()


class Raw:
    """Raw frames over a port, with the replies (not async messages) read back in order."""

    def __init__(self, url: str):
        self.stream = open_stream(url)
        self.deframer = Deframer()
        self.pending: list = []
        self.seq = 0

    def close(self) -> None:
        self.stream.close()

    # Send one frame and return its reply frame (the first non-async frame that comes back).
    def exchange(self, type_id: int, seq: int, payload: bytes, timeout_s: float = 5.0):
        self.stream.write(encode_frame(type_id, seq & 0xFF, payload))
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            while self.pending:
                frame = self.pending.pop(0)
                if frame.type < 0x80:
                    return frame
            self.pending.extend(self.deframer.feed(self.stream.read(256)))
        raise AssertionError(f"no reply to type {type_id:#x} seq {seq}")

    # Send raw wire bytes, then a STATUS_GET probe at `probe_seq`: (the replies before the
    # probe's, the probe's reply).
    def then_probe(self, wire: bytes, probe_seq: int, timeout_s: float = 5.0):
        self.stream.write(wire)
        self.stream.write(encode_frame(g.StatusGet.TYPE, probe_seq & 0xFF, b""))
        before = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            while self.pending:
                frame = self.pending.pop(0)
                if frame.type >= 0x80:
                    continue
                if frame.seq == probe_seq & 0xFF:
                    return before, frame
                before.append(frame)
            self.pending.extend(self.deframer.feed(self.stream.read(256)))
        raise AssertionError(f"no reply to the probe at seq {probe_seq}")

    # A request on a fresh seq; its decoded reply.
    def request(self, msg) -> object:
        self.seq = (self.seq + 1) & 0xFF
        frame = self.exchange(msg.TYPE, self.seq, _payload(msg))
        return decode_payload(frame)

    # HELLO at `seq` (with the device's schema hash, or another one).
    def hello(self, seq: int, match: bool = True) -> object:
        self.seq = seq & 0xFF
        hello = g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH if match else g.SCHEMA_HASH ^ 1)
        return decode_payload(self.exchange(g.Hello.TYPE, self.seq, _payload(hello)))


# The payload bytes of a message.
def _payload(msg) -> bytes:
    from uktool.wire.codec import encode_payload

    return encode_payload(msg)


# The device's state now (in the open session).
def state_of(raw: Raw) -> int:
    status = raw.request(g.StatusGet())
    assert isinstance(status, g.Status), status
    return status.state


# Put the device into `want` (a session is open); the table is stored unless want is IDLE.
def enter(raw: Raw, want: int) -> None:
    now = state_of(raw)
    if now == want:
        return
    if now in (S.RUNNING, S.STOPPING) or (now == S.RECEIVING and want != S.RECEIVING):
        raw.request(g.Estop())
        now = S.FAULT
    if now == S.FAULT and want != S.FAULT:
        raw.request(g.EstopClear())  # an ESTOP is latched: CLEAR_FAULT is refused
    if want == S.FAULT:
        raw.request(g.Estop())
    elif want == S.RECEIVING:
        raw.request(g.UploadBegin(STAGED_LEN, 0))
    elif want == S.RUNNING:
        raw.request(g.Run(table_crc32(TABLE)))
    got = state_of(raw)
    assert got == want, (got, want)


# What both targets must agree on in a reply, with next_seq relative to the HELLO's seq.
def reduce(frame, base: int) -> tuple:
    msg = decode_payload(frame)
    rel = (frame.seq - base) & 0xFF
    if isinstance(msg, g.Nak):
        return (rel, "NAK", E(msg.error).name, (msg.next_seq - base) & 0xFF)
    if isinstance(msg, g.Info):
        return (rel, "INFO", msg.session_ok)
    if isinstance(msg, g.Status):
        return (rel, "STATUS", S(msg.state).name, msg.fault_bits)
    if isinstance(msg, g.ParamValue):
        return (rel, "PARAM_VALUE", msg.param_id, msg.value)
    return (rel, msg.NAME)


# The cases of one state: (request type, payload length, in sequence?).
def cases() -> list[tuple[int, int, bool]]:
    out = []
    for t in REQUESTS:
        lay = LAYOUTS[t]
        for n in range(lay.max_len + 4):
            out.append((t, n, True))
            if t == g.Hello.TYPE or n in (lay.min_len, lay.max_len + 1):
                out.append((t, n, False))
    return out


# Drive the whole matrix through `url`: {(session/state, request, length, in_seq): outcome}.
def matrix(url: str) -> dict[tuple, tuple]:
    raw = Raw(url)
    out: dict[tuple, tuple] = {}
    try:
        plan = [("IDLE", S.IDLE, True)]
        plan += [(S(s).name, s, True) for s in (S.READY, S.RECEIVING, S.RUNNING, S.FAULT)]
        plan += [("READY, schema mismatch", S.READY, False)]
        base = 0
        for phase, (label, state, match) in enumerate(plan):
            if phase == 1:  # every later state has a table stored
                raw.hello(200)
                _upload(raw)
            for t, n, in_seq in cases():
                base = (base + 37) & 0xFF
                raw.hello(base)
                enter(raw, state)
                base = (raw.seq + 1) & 0xFF
                raw.hello(base, match)
                seq = (base + 1 if in_seq else base + 5) & 0xFF
                before, probe = raw.then_probe(frame_wire(t, seq, n), base + (2 if in_seq else 1))
                reply = tuple(reduce(f, base) for f in before)
                out[(label, LAYOUTS[t].name, n, in_seq)] = (reply, _settle(reduce(probe, base)))
    finally:
        raw.close()
    return out


# Wire bytes of a frame with an all-zero payload of `n` bytes, also above the frame limit (which
# the device's parser drops as a bad frame: no reply).
def frame_wire(type_id: int, seq: int, n: int) -> bytes:
    from uktool.wire import cobs
    from uktool.wire.crc import crc16

    body = bytes((type_id, seq)) + bytes(n)
    return cobs.encode(body + crc16(body).to_bytes(2, "little")) + b"\x00"


# A STOP ramp from rate 0 ends on the next tick: STOPPING and READY are the same outcome here.
def _settle(probe: tuple) -> tuple:
    if probe[1] == "STATUS" and probe[2] == "STOPPING":
        return (*probe[:2], "READY", *probe[3:])
    return probe


# Store TABLE with raw requests.
def _upload(raw: Raw) -> None:
    from uktool.wire.codec import upload_requests

    for msg in upload_requests(TABLE):
        reply = raw.request(msg)
        assert isinstance(reply, g.Ack), (msg.NAME, reply)


@pytest.mark.avr
def test_emulator_and_firmware_answer_the_whole_matrix_alike(tmp_path: Path):
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    found = {}
    for target in ("python", "avr"):
        with start_robot(target, tmp_path, name=f"m-{target}") as robot:
            found[target] = matrix(robot.url)
    py, avr = found["python"], found["avr"]
    assert py.keys() == avr.keys()
    differ = [(k, py[k], avr[k]) for k in py if py[k] != avr[k]]
    print(f"figure: {len(py)} cases, {len(differ)} differ")
    for k, a, b in differ[:40]:
        print("differs:", k, "python", a, "avr", b)
    assert not differ, f"{len(differ)} of {len(py)} cases differ (first: {differ[0]})"


# The cases issue 13 found different, with the answer spec §3/§4 gives, on each target.
SPEC_CASES = [
    # (state, request, length, in sequence, reply, probe)
    ("READY", "UPLOAD_COMMIT", 1, True, (1, "NAK", "ILLEGAL_STATE", 2), (2, "STATUS", "READY", 0)),
    ("READY", "UPLOAD_DATA", 0, True, (1, "NAK", "ILLEGAL_STATE", 2), (2, "STATUS", "READY", 0)),
    ("READY", "UPLOAD_ABORT", 1, True, (1, "ACK"), (2, "STATUS", "READY", 0)),
    ("READY", "STOP", 1, True, (1, "ACK"), (2, "STATUS", "READY", 0)),
    ("READY", "CLEAR_FAULT", 1, True, (1, "ACK"), (2, "STATUS", "READY", 0)),
    ("READY", "HELLO", 4, False, (5, "NAK", "BAD_LENGTH", 1), (1, "STATUS", "READY", 0)),
    ("READY", "HELLO", 6, True, (1, "NAK", "BAD_LENGTH", 1), (2, "NAK", "SEQ_GAP", 1)),
    ("RECEIVING", "UPLOAD_DATA", 0, True, (1, "NAK", "BAD_LENGTH", 2), (2, "STATUS", "READY", 0)),
]


def test_the_cases_issue_13_found_follow_the_spec(target, tmp_path: Path):
    with start_robot(target, tmp_path) as robot:
        raw = Raw(robot.url)
        try:
            raw.hello(200)
            _upload(raw)
            for label, name, n, in_seq, reply, probe in SPEC_CASES:
                base = (raw.seq + 1) & 0xFF
                raw.hello(base)
                enter(raw, S[label])
                base = (raw.seq + 1) & 0xFF
                raw.hello(base)
                t = g.MsgType[name].value
                got = reduce(raw.exchange(t, base + (1 if in_seq else 5), bytes(n)), base)
                seen = reduce(
                    raw.exchange(g.StatusGet.TYPE, base + (2 if in_seq else 1), b""), base
                )
                assert (got, seen) == (reply, probe), (label, name, n, in_seq)
        finally:
            raw.close()
