"""The device-side link rules of spec.md §4, frame by frame."""

from __future__ import annotations

from uktool.sim.responder import Responder, legality
from uktool.wire import codec
from uktool.wire import generated as g

E = g.ErrorCode
HELLO = g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH)


class Recorder:
    """A handler that ACKs everything (PARAM_SET echoes) and records the calls."""

    def __init__(self):
        self.calls = []

    def __call__(self, msg):
        self.calls.append(msg)
        if msg.NAME == "HELLO":
            return g.Info(1, g.SCHEMA_HASH, 0, 0, 0, 0, 0, 0, 10000, 480, 256, 64, 250, 15, 0)
        if msg.NAME in ("PARAM_SET", "PARAM_GET"):
            return g.ParamValue(msg.param_id, getattr(msg, "value", 7))
        if msg.NAME == "PARAM_DEFAULTS":
            return g.Nak(E.ILLEGAL_STATE, 0)
        return g.Ack()


def replies(resp, msg, seq):
    out = resp.feed(codec.encode(msg, seq))
    return [codec.decode(f + b"\x00") for f in out.split(b"\x00")[:-1]]


def session(seq=250):
    rec = Recorder()
    resp = Responder(rec)
    [(s, info)] = replies(resp, HELLO, seq)
    assert s == seq and info.session_ok == 1
    return rec, resp


def test_only_sessionless_requests_before_hello():
    resp = Responder(Recorder())
    assert replies(resp, g.UploadBegin(10, 0), 0) == [(0, g.Nak(E.NO_SESSION, 0))]
    assert replies(resp, g.Ping(), 9) == [(9, g.Ack())]
    assert replies(resp, g.Estop(), 3) == [(3, g.Ack())]


def test_mismatched_hello_keeps_the_session_closed():
    resp = Responder(Recorder())
    [(_, info)] = replies(resp, g.Hello(g.PROTOCOL_VERSION, 0x12345678), 0)
    assert info.session_ok == 0
    assert replies(resp, g.ParamSet(1, 1), 1) == [(1, g.Nak(E.SCHEMA_MISMATCH, 1))]


def test_new_requests_across_the_wrap():
    _rec, resp = session(250)
    for k, seq in enumerate([251, 252, 253, 254, 255, 0, 1, 2]):
        assert replies(resp, g.ParamSet(9, k), seq) == [(seq, g.ParamValue(9, k))]
    assert resp.next_seq == 3


def test_gap_is_nakked_once_and_not_executed():
    rec, resp = session(10)
    n = len(rec.calls)
    assert replies(resp, g.Ping(), 13) == [(13, g.Nak(E.SEQ_GAP, 11))]
    assert replies(resp, g.Ping(), 14) == []  # same gap: silent
    assert len(rec.calls) == n and resp.next_seq == 11
    assert replies(resp, g.Ping(), 11) == [(11, g.Ack())]
    assert replies(resp, g.Ping(), 13) == [(13, g.Nak(E.SEQ_GAP, 12))]  # a new gap


def test_duplicates_repeat_outcomes_and_rerun_only_reads():
    rec, resp = session(0)
    replies(resp, g.ParamSet(3, 99), 1)
    replies(resp, g.ParamDefaults(), 2)  # refused by the handler
    replies(resp, g.StatusGet(), 3)
    n_sets = sum(m.NAME == "PARAM_SET" for m in rec.calls)
    # Duplicate write: not executed again, value re-read.
    assert replies(resp, g.ParamSet(3, 99), 1) == [(1, g.ParamValue(3, 7))]
    assert sum(m.NAME == "PARAM_SET" for m in rec.calls) == n_sets
    # Duplicate of a refused request: the same error.
    assert replies(resp, g.ParamDefaults(), 2) == [(2, g.Nak(E.ILLEGAL_STATE, 4))]
    # Duplicate read: executed again.
    n = len(rec.calls)
    assert replies(resp, g.StatusGet(), 3) == [(3, g.Ack())]
    assert len(rec.calls) == n + 1


def test_error_naks_consume_the_seq():
    _rec, resp = session(0)
    assert replies(resp, g.ParamDefaults(), 1) == [(1, g.Nak(E.ILLEGAL_STATE, 2))]
    short = codec.encode_frame(g.ParamSet.TYPE, 2, b"\x01")
    assert [codec.decode(f + b"\x00") for f in resp.feed(short).split(b"\x00")[:-1]] == [
        (2, g.Nak(E.BAD_LENGTH, 3))
    ]
    unknown = codec.encode_frame(0x3F, 3, b"")
    assert [codec.decode(f + b"\x00") for f in resp.feed(unknown).split(b"\x00")[:-1]] == [
        (3, g.Nak(E.UNKNOWN_MESSAGE, 4))
    ]
    assert resp.next_seq == 4


def test_estop_acts_before_the_sequence_check():
    rec, resp = session(0)
    assert replies(resp, g.Estop(), 40) == [(40, g.Nak(E.SEQ_GAP, 1))]
    assert any(m.NAME == "ESTOP" for m in rec.calls)


def test_estop_with_a_payload_acts_and_is_refused_for_its_length():
    rec, resp = session(0)
    wire = codec.encode_frame(g.Estop.TYPE, 1, b"\x07")
    assert [codec.decode(f + b"\x00") for f in resp.feed(wire).split(b"\x00")[:-1]] == [
        (1, g.Nak(E.BAD_LENGTH, 2))
    ]
    assert [m.NAME for m in rec.calls[1:]] == ["ESTOP"]  # after HELLO: the ESTOP, once


def test_bad_crc_frames_are_dropped_silently():
    _rec, resp = session(0)
    wire = bytearray(codec.encode(g.ParamSet(1, 5), 1))
    wire[3] ^= 0x04
    assert resp.feed(bytes(wire)) == b""
    assert resp.deframer.stats.bad_crc == 1 and resp.next_seq == 1


def test_legality_lookup_follows_the_definition():
    assert legality("RUN", g.State.READY) == "ok"
    assert legality("RUN", g.State.IDLE) == E.NO_TABLE
    assert legality("UPLOAD_DATA", g.State.FAULT) == E.FAULT_ACTIVE
    assert legality("STOP", g.State.IDLE) == "noop"
    assert all(legality("ESTOP", s) == "ok" for s in g.State)
