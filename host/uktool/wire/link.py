"""Host side of the link layer (protocol/spec.md §4) over any pyserial-like byte stream.

The stream needs `write(bytes)`, `read(n)` that waits at most `stream.timeout` seconds, and
optionally `in_waiting`: a pyserial port (`/dev/ttyACM0`, `socket://host:port`, `emu://`), or
uktool.sim.pipe for tests. The Link sets `stream.timeout` to its poll interval.

It numbers requests, keeps a window of them in flight (bounded in frames and in wire bytes by the
device's receive ring), matches replies (cumulative), goes back on SEQ_GAP, retransmits the oldest
request on timeout with exponential back-off, and gives up after `retries` expiries.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from uktool.errors import DeviceError
from uktool.wire import generated as g
from uktool.wire.codec import LAYOUTS, Deframer, Frame, decode_payload, encode
from uktool.wire.errors import CodecError

LINK = g.LINK


class LinkError(DeviceError):
    """The link to the device failed (I/O error, no answer, refused request)."""


class LinkTimeout(LinkError):
    """A request went unanswered after every retransmission."""


class NakError(LinkError):
    """The device refused a request with an error code."""

    def __init__(self, request: Any, error: int, where: str = "device") -> None:
        self.request = request
        self.error = error
        try:
            name = g.ErrorCode(error).name
        except ValueError:
            name = f"error {error}"
        self.error_name = name
        super().__init__(f"{where} refused {request.NAME}: {name}")


@dataclass
class LinkStats:
    """What the link did, for logs and benchmarks."""

    frames_sent: int = 0
    bytes_sent: int = 0
    retransmits: int = 0
    timeouts: int = 0
    go_backs: int = 0
    stale_replies: int = 0
    undecodable: int = 0
    async_received: int = 0
    async_lost: int = 0


@dataclass
class Pending:
    """One request on its way: its seq once sent, its reply once answered."""

    msg: Any
    seq: int = -1
    wire: bytes = b""
    sent_at: float = 0.0
    attempts: int = 0
    reply: Any = None
    done: bool = False
    cancelled: bool = False

    @property
    def error(self) -> int | None:
        """The NAK error code, or None if the request succeeded or is not answered yet."""
        return self.reply.error if isinstance(self.reply, g.Nak) else None


# Base retransmission timeout from the device's promised reply time (spec §4).
def base_rto_s(ack_delay_max_ms: float, baud: int = g.PROTOCOL["baud"]) -> float:
    """clamp(ack_delay_max + 2 frame times + rto_min, rto_min, rto_max), in seconds."""
    frame_ms = 1000.0 * g.PROTOCOL["max_frame_bytes"] * 10 / baud
    ms = ack_delay_max_ms + 2 * frame_ms + LINK["rto_min_ms"]
    return min(max(ms, LINK["rto_min_ms"]), LINK["rto_max_ms"]) / 1000.0


class Link:
    """Sequenced, windowed, acknowledged requests to one device over a byte stream."""

    def __init__(
        self,
        stream: Any,
        *,
        window_bytes: int = 256,
        window_frames: int = LINK["max_window_frames"],
        ack_delay_max_ms: float = 250,
        retries: int = LINK["retries"],
        clock: Callable[[], float] = time.monotonic,
        poll_s: float = 0.002,
        on_async: Callable[[int, Any], None] | None = None,
        where: str = "device",
    ) -> None:
        self.stream = stream
        self.clock = clock
        self.retries = retries
        self.where = where
        self.on_async = on_async
        self.stats = LinkStats()
        self.deframer = Deframer()
        self.async_messages: deque[tuple[int, Any]] = deque(maxlen=100_000)
        self.configure(
            window_bytes=window_bytes,
            window_frames=window_frames,
            ack_delay_max_ms=ack_delay_max_ms,
        )
        if hasattr(stream, "timeout"):
            stream.timeout = poll_s
        self._next_seq = 0
        self._queue: deque[Pending] = deque()
        self._inflight: deque[Pending] = deque()
        self._timer_start = 0.0
        self._backoff = 1.0
        self._stalls = 0
        self._async_expected: int | None = None
        self._stop_on_error = False
        self.boots_seen = 0  # EVENT BOOT received: the device restarted
        self.no_session_naks = 0  # NAK NO_SESSION received: the device lost the session

    # Adopt the device's limits (from INFO).
    def configure(
        self,
        *,
        window_bytes: int,
        ack_delay_max_ms: float,
        window_frames: int = LINK["max_window_frames"],
    ) -> None:
        """Set the window and the retransmission timeout from the device's INFO values."""
        self.window_bytes = int(window_bytes)
        self.window_frames = max(1, min(int(window_frames), LINK["max_window_frames"]))
        self.rto_s = base_rto_s(ack_delay_max_ms)

    @property
    def idle(self) -> bool:
        """True when no request is queued or unanswered."""
        return not self._queue and not self._inflight

    # Queue a request; it is sent as soon as the window allows.
    def submit(self, msg: Any) -> Pending:
        """Queue `msg` for sending and return its Pending record."""
        if LAYOUTS[msg.TYPE].kind != "REQUEST":
            raise ValueError(f"{msg.NAME} is not a request")
        p = Pending(msg)
        self._queue.append(p)
        self._fill()
        return p

    # Drop the requests not sent yet (marked cancelled); those on the wire stay and are answered.
    def cancel_queued(self) -> None:
        """Cancel every queued request that has not been sent."""
        for p in self._queue:
            p.cancelled = True
        self._queue.clear()

    # Send one request and wait for its reply.
    def request(self, msg: Any, *, check: bool = True, timeout_s: float | None = None) -> Any:
        """Round trip: the reply message (NakError if refused and `check`)."""
        expected = LAYOUTS[msg.TYPE].reply
        for _ in range(self.retries + 1):
            p = self.submit(msg)

            def answered(p: Pending = p) -> bool:
                return p.done

            self.pump(answered, timeout_s)
            if p.reply is not None:
                break
            if expected == "ACK":  # acknowledged by a later reply: success
                p.reply = g.Ack()
                break
            # The data reply was lost and a later reply acknowledged it: ask again.
        else:
            raise LinkTimeout(f"{self.where}: no {expected} reply to {msg.NAME}")
        if check and isinstance(p.reply, g.Nak):
            raise NakError(msg, p.reply.error, self.where)
        return p.reply

    # Send many requests back to back inside the window; stop sending at the first error NAK.
    def pipeline(
        self,
        msgs: Iterable[Any],
        timeout_s: float | None = None,
        on_progress: Callable[[list[Pending]], None] | None = None,
        hold_last: bool = False,
    ) -> list[Pending]:
        """Pipelined requests (e.g. an upload); returns their Pending records in order.

        `on_progress(pendings)` is called after every poll round (for progress bars). With
        `hold_last` the last request is submitted only once every other one is on the wire and
        none failed, right after an `on_progress` call that did not raise (so a caller can still
        drop it: an upload's commit); after a failure it is returned cancelled, never sent."""
        self._stop_on_error = True
        try:
            queued = list(msgs)
            held = queued.pop() if hold_last and queued else None
            pendings = [self.submit(m) for m in queued]

            def finished() -> bool:
                nonlocal held
                if on_progress is not None:
                    on_progress(pendings)
                if held is not None and all(p.attempts or p.cancelled for p in pendings):
                    if any(p.cancelled or p.error is not None for p in pendings):
                        pendings.append(Pending(held, cancelled=True))
                    else:
                        pendings.append(self.submit(held))
                    held = None
                return held is None and all(p.done or p.cancelled for p in pendings)

            self.pump(finished, timeout_s)
        finally:
            self._stop_on_error = False
        return pendings

    # HELLO with retries at a fixed interval; resynchronises the sequence numbers.
    def hello(
        self,
        msg: Any,
        *,
        attempts: int = LINK["hello_attempts"],
        interval_s: float = LINK["hello_retry_ms"] / 1000.0,
    ) -> Any:
        """Open a session: returns INFO (whose window and reply time the link adopts)."""
        for p in (*self._queue, *self._inflight):
            p.cancelled = True
        self._queue.clear()
        self._inflight.clear()
        p = Pending(msg, seq=self._next_seq, wire=encode(msg, self._next_seq))
        self._inflight.append(p)
        start = self.clock()
        for _ in range(attempts):
            self._write(b"\x00" + p.wire)  # the leading delimiter flushes a half frame
            p.attempts += 1
            deadline = self.clock() + interval_s
            while not p.done and self.clock() < deadline:
                self._poll_once(timers=False)
            if p.done:
                break
        self._inflight.clear()
        self._next_seq = (p.seq + 1) & 0xFF
        self._progress()
        if not p.done:
            waited = self.clock() - start
            raise LinkTimeout(
                f"{self.where}: no answer to HELLO after {waited:.1f} s ({attempts} attempts)"
            )
        if isinstance(p.reply, g.Info):  # adopt the device's window and reply time
            self.configure(
                window_bytes=p.reply.rx_window_bytes, ack_delay_max_ms=p.reply.ack_delay_max_ms
            )
        return p.reply

    # Run the link until `until()` is true.
    def pump(self, until: Callable[[], bool], timeout_s: float | None = None) -> None:
        """Read, dispatch, retransmit and send until `until()`; LinkTimeout on `timeout_s`."""
        deadline = None if timeout_s is None else self.clock() + timeout_s
        while not until():
            if deadline is not None and self.clock() > deadline:
                raise LinkTimeout(f"{self.where}: gave up after {timeout_s:.1f} s")
            self._poll_once()

    # Read for `duration_s` seconds (collecting async messages), serving the window meanwhile.
    def poll(self, duration_s: float) -> None:
        """Keep the link running for a while, e.g. to collect telemetry."""
        end = self.clock() + duration_s
        while self.clock() < end:
            self._poll_once()

    # Async messages received so far, oldest first; clears the buffer.
    def take_async(self) -> list[tuple[int, Any]]:
        """(async seq, message) pairs received and not yet taken."""
        out = list(self.async_messages)
        self.async_messages.clear()
        return out

    # ---- internals ----

    def _write(self, data: bytes) -> None:
        try:
            self.stream.write(data)
        except OSError as exc:
            raise LinkError(f"{self.where}: write failed: {exc}") from None
        self.stats.bytes_sent += len(data)

    def _read(self) -> bytes:
        try:
            n = getattr(self.stream, "in_waiting", 0) or 1
            return bytes(self.stream.read(n))
        except OSError as exc:
            raise LinkError(f"{self.where}: read failed: {exc}") from None

    # One round: read what arrived, dispatch it, run the timer, send what the window allows.
    def _poll_once(self, timers: bool = True) -> None:
        for frame in self.deframer.feed(self._read()):
            self._on_frame(frame)
        if timers:
            self._check_timer()
        self._fill()

    def _fill(self) -> None:
        while self._queue:
            p = self._queue[0]
            wire = encode(p.msg, self._next_seq)
            if self._inflight and (
                len(self._inflight) >= self.window_frames
                or self._inflight_bytes() + len(wire) > self.window_bytes
            ):
                return
            self._queue.popleft()
            p.seq, p.wire = self._next_seq, wire
            self._next_seq = (self._next_seq + 1) & 0xFF
            if not self._inflight:
                self._timer_start = self.clock()
            self._inflight.append(p)
            self._send(p)

    def _send(self, p: Pending) -> None:
        self._write(p.wire)
        p.sent_at = self.clock()
        p.attempts += 1
        self.stats.frames_sent += 1
        if p.attempts > 1:
            self.stats.retransmits += 1

    def _inflight_bytes(self) -> int:
        return sum(len(p.wire) for p in self._inflight)

    def _progress(self) -> None:
        self._timer_start = self.clock()
        self._backoff = 1.0
        self._stalls = 0

    def _on_frame(self, frame: Frame) -> None:
        try:
            msg = decode_payload(frame)
        except CodecError:
            self.stats.undecodable += 1
            return
        kind = LAYOUTS[frame.type].kind
        if kind == "ASYNC":
            self._on_async(frame.seq, msg)
        elif kind == "REPLY":
            self._on_reply(frame.seq, msg)
        else:
            self.stats.undecodable += 1

    def _on_async(self, seq: int, msg: Any) -> None:
        if isinstance(msg, g.Event) and msg.code == g.EventCode.BOOT:
            self.boots_seen += 1
            self._async_expected = None  # a restarted device counts its async frames from 0
        if self._async_expected is not None:
            self.stats.async_lost += (seq - self._async_expected) & 0xFF
        self._async_expected = (seq + 1) & 0xFF
        self.stats.async_received += 1
        if self.on_async is not None:
            self.on_async(seq, msg)
        else:
            self.async_messages.append((seq, msg))

    def _index(self, seq: int) -> int | None:
        return next((i for i, p in enumerate(self._inflight) if p.seq == seq), None)

    def _on_reply(self, seq: int, msg: Any) -> None:
        if isinstance(msg, g.Nak) and msg.error == g.ErrorCode.NO_SESSION:
            self.no_session_naks += 1
        if isinstance(msg, g.Nak) and msg.error == g.ErrorCode.SEQ_GAP:
            self._go_back(msg.next_seq)
            return
        i = self._index(seq)
        # A HELLO is only ever answered by INFO: a NAK with its seq is a late reply to a request
        # of the session before (recovering after a failure or a device restart).
        if i is None or not (
            (isinstance(msg, g.Nak) and self._inflight[i].msg.NAME != "HELLO")
            or LAYOUTS[self._inflight[i].msg.TYPE].reply == msg.NAME
        ):
            self.stats.stale_replies += 1
            return
        for _ in range(i):  # cumulative: everything before it was executed too
            self._inflight.popleft().done = True
        p = self._inflight.popleft()
        p.reply, p.done = msg, True
        self._progress()
        # A request resent on timeout may have been lost together with its SEQ_GAP NAK: then the
        # device dropped what was sent after it. Resend those (duplicates are harmless).
        for q in self._inflight:
            if q.sent_at < p.sent_at:
                self._send(q)
        if isinstance(msg, g.Nak) and self._stop_on_error:
            for q in self._queue:
                q.cancelled = True
            self._queue.clear()

    # SEQ_GAP: the device executed everything before `next_seq`; resend from there.
    def _go_back(self, next_seq: int) -> None:
        i = self._index(next_seq)
        if i is None:
            if next_seq == self._next_seq and self._inflight:  # all executed, replies lost
                while self._inflight:
                    self._inflight.popleft().done = True
                self._progress()
            else:
                self.stats.stale_replies += 1
            return
        for _ in range(i):
            self._inflight.popleft().done = True
        if i:
            self._progress()
        self.stats.go_backs += 1
        for p in self._inflight:
            self._send(p)
        self._timer_start = self.clock()

    def _check_timer(self) -> None:
        if not self._inflight:
            return
        now = self.clock()
        if now - self._timer_start < self.rto_s * self._backoff:
            return
        self._stalls += 1
        p = self._inflight[0]
        if self._stalls > self.retries:
            waited = now - p.sent_at
            raise LinkTimeout(
                f"{self.where}: no reply to {p.msg.NAME} (seq {p.seq}) after "
                f"{p.attempts} transmissions, {waited:.2f} s since the last"
            )
        self.stats.timeouts += 1
        self._send(p)
        self._backoff = min(self._backoff * 2, LINK["rto_max_ms"] / 1000.0 / self.rto_s)
        self._timer_start = now


# Refuse a device built from another definition, naming both sides' values.
def check_compatible(info: Any, where: str = "device") -> None:
    """Raise DeviceError unless INFO's protocol version and schema hash are this host's."""
    if info.protocol_version == g.PROTOCOL_VERSION and info.schema_hash == g.SCHEMA_HASH:
        return
    raise DeviceError(
        f"{where} speaks protocol {info.protocol_version} schema 0x{info.schema_hash:08X}; "
        f"this uktool speaks protocol {g.PROTOCOL_VERSION} schema 0x{g.SCHEMA_HASH:08X}: "
        "flash the matching firmware or install the matching uktool"
    )
