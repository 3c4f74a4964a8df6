"""The device side of the link rules (protocol/spec.md §4), for emulators and tests.

A Responder takes the bytes a host sends and returns the bytes the device answers with. It owns
the session, sequence classification (new / duplicate / gap), the memory of the last 8 results and
the SEQ_GAP rule; what a new request *does* is up to the handler it is given, which returns the
reply message (ACK, NAK with an error, INFO, STATUS, PARAM_VALUE).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from uktool.wire import generated as g
from uktool.wire.codec import LAYOUTS, Deframer, Frame, decode_payload, encode
from uktool.wire.errors import CodecError, PayloadLengthError

RESULT_MEMORY = 8  # results remembered for duplicates (spec: the last 8 requests)
Handler = Callable[[Any], Any]


@dataclass(frozen=True)
class BadLength:
    """A request whose payload length is outside its range (spec §3: the length is checked after
    the state). A Responder made with `length_after_state=True` hands it to its handler, which
    answers as for the request in the current state: noop → ACK, a state error → that NAK, and
    BAD_LENGTH only where the request would be executed."""

    TYPE: int
    NAME: str


@dataclass
class ResponderStats:
    """Counters a device reports in STATUS (saturating on the device, plain ints here)."""

    seq_gaps: int = 0
    duplicates: int = 0
    executed: int = 0


class Responder:
    """Device-side link layer: turns request frames into handler calls and reply frames."""

    def __init__(
        self,
        handler: Handler,
        *,
        protocol_version: int = g.PROTOCOL_VERSION,
        schema_hash: int = g.SCHEMA_HASH,
        length_after_state: bool = False,
    ) -> None:
        self.handler = handler
        self.length_after_state = length_after_state
        self.protocol_version = protocol_version
        self.schema_hash = schema_hash
        self.deframer = Deframer()
        self.session: bool | None = None  # None: no HELLO yet; False: last HELLO mismatched
        self.next_seq = 0
        # seq, result code, type and parameter id of the last RESULT_MEMORY new requests
        self._results: list[tuple[int, int, int, int] | None] = [None] * RESULT_MEMORY
        self._gap_reported: int | None = None
        self._async_seq = 0
        self.stats = ResponderStats()
        self.last_request: Any = None  # the last request decoded (for timing models)

    # Bytes from the host -> bytes to send back.
    def feed(self, data: bytes) -> bytes:
        """Process received bytes and return the reply frames they cause."""
        return b"".join(self.on_frame(f) for f in self.deframer.feed(data))

    # Wire bytes of an async message (TELEMETRY, EVENT) with the next async counter.
    def async_frame(self, msg: Any) -> bytes:
        """Encode an unsolicited message; its seq is the device's async counter."""
        wire = encode(msg, self._async_seq)
        self._async_seq = (self._async_seq + 1) & 0xFF
        return wire

    # One valid frame -> its reply bytes (possibly none). The order is the firmware's
    # (device_link.cpp on_frame): ESTOP acts, then HELLO, then the session rule, then the sequence
    # rule; a request's state and length are checked by the handler (spec §3, §4).
    def on_frame(self, frame: Frame) -> bytes:
        """Apply the session, sequence and duplicate rules to one CRC-valid frame."""
        self.last_request = None
        lay = LAYOUTS.get(frame.type)
        request = lay is not None and lay.kind == "REQUEST"
        msg: Any = None
        error: int | None = None if request else g.ErrorCode.UNKNOWN_MESSAGE
        if lay is not None and request:
            try:
                msg = decode_payload(frame)
            except PayloadLengthError:
                if self.length_after_state:
                    msg = BadLength(frame.type, lay.name)
                else:
                    error = g.ErrorCode.BAD_LENGTH
            except CodecError:
                error = g.ErrorCode.UNKNOWN_MESSAGE
        if not isinstance(msg, BadLength):
            self.last_request = msg
        estop_reply = None
        if frame.type == g.Estop.TYPE:  # acts at once, whatever its length or sequence
            estop_reply = self.handler(g.Estop())
            if not isinstance(msg, g.Estop):
                estop_reply = None
        if frame.type == g.Hello.TYPE:
            if isinstance(msg, g.Hello):
                return self._hello(frame.seq, msg)
            # A HELLO of a bad length is no HELLO: refused, sequence and session unchanged.
            return encode(g.Nak(g.ErrorCode.BAD_LENGTH, self.next_seq), frame.seq)
        if not self.session:
            if lay is not None and request and lay.sessionless:
                if error is not None:
                    return encode(g.Nak(error, self.next_seq), frame.seq)
                reply = estop_reply if estop_reply is not None else self.handler(msg)
                return encode(self._nak_next(reply, self.next_seq), frame.seq)
            err = g.ErrorCode.NO_SESSION if self.session is None else g.ErrorCode.SCHEMA_MISMATCH
            return encode(g.Nak(err, self.next_seq), frame.seq)
        return self._sequenced(frame, msg, error, done=estop_reply)

    # A NAK reply carries the device's next_seq; other replies pass unchanged.
    @staticmethod
    def _nak_next(reply: Any, next_seq: int) -> Any:
        return replace(reply, next_seq=next_seq) if isinstance(reply, g.Nak) else reply

    # HELLO: resynchronise and answer with INFO (session_ok filled in here).
    def _hello(self, seq: int, msg: Any) -> bytes:
        ok = msg.protocol_version == self.protocol_version and msg.schema_hash == self.schema_hash
        self.session = ok
        self.next_seq = (seq + 1) & 0xFF
        self._results = [None] * RESULT_MEMORY
        self._gap_reported = None
        info = self.handler(msg)
        return encode(replace(info, session_ok=int(ok)), seq)

    # Classify by seq and execute, repeat or NAK.
    def _sequenced(self, frame: Frame, msg: Any, error: int | None, done: Any = None) -> bytes:
        d = (frame.seq - self.next_seq) & 0xFF
        if d == 0:
            reply = self._execute(msg, error, done)
            code = reply.error if isinstance(reply, g.Nak) else 0
            pid = msg.param_id if isinstance(msg, g.ParamSet) else 0
            self._results[frame.seq % RESULT_MEMORY] = (frame.seq, code, frame.type, pid)
            self.next_seq = (self.next_seq + 1) & 0xFF
            self._gap_reported = None
            return encode(reply, frame.seq)
        entry = self._results[frame.seq % RESULT_MEMORY]
        if d >= 0x100 - RESULT_MEMORY and entry is not None and entry[0] == frame.seq:
            self.stats.duplicates += 1
            return encode(self._repeat(frame.seq, msg, error), frame.seq)
        if self._gap_reported == self.next_seq:
            return b""
        self._gap_reported = self.next_seq
        self.stats.seq_gaps += 1
        return encode(g.Nak(g.ErrorCode.SEQ_GAP, self.next_seq), frame.seq)

    # Execute a new request (or report the decode error it carried).
    def _execute(self, msg: Any, error: int | None, done: Any) -> Any:
        if error is not None:
            return g.Nak(error, (self.next_seq + 1) & 0xFF)
        self.stats.executed += 1
        reply = done if done is not None else self.handler(msg)
        return self._nak_next(reply, (self.next_seq + 1) & 0xFF)

    # The reply to a duplicate: read-only requests run again, others repeat the outcome remembered
    # for that seq (firmware answer_duplicate: the remembered code and type decide).
    def _repeat(self, seq: int, msg: Any, error: int | None) -> Any:
        if msg is not None and LAYOUTS[msg.TYPE].read_only:
            return self._nak_next(self.handler(msg), self.next_seq)
        entry = self._results[seq % RESULT_MEMORY]
        assert entry is not None and entry[0] == seq
        _seq, code, kind, param_id = entry
        if code:
            return g.Nak(code, self.next_seq)
        if kind == g.ParamSet.TYPE:
            return self.handler(g.ParamGet(param_id))
        return g.Ack()


# What the state table says about a request in a state: "ok", "noop" or the ErrorCode to NAK.
def legality(request_name: str, state: int) -> str | g.ErrorCode:
    """Outcome of `request_name` in `state` per the definition's legality table."""
    cell = g.LEGALITY[request_name][int(state)]
    return cell if cell in ("ok", "noop") else g.ErrorCode[cell]
