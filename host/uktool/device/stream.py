"""Feeding a streamed run: a table's bytes sent to the device's stream queue while it runs.

STREAM_BEGIN opens the stream (protocol/spec.md section 3, "Streamed runs"); the bytes follow in
STREAM_DATA chunks. The device takes a chunk only when its queue has room for all of it and
refuses it STREAM_FULL otherwise, changing nothing: that refusal is the flow control.

The feeder keeps one chunk in flight at a time (so a lost reply is answered by the link's
duplicate rule, never guessed from a later reply) and sends only what the queue surely has room
for: the device's executor has decoded every segment it has entered, so by the tick of the latest
TELEMETRY the bytes before the end of the last segment entered are surely free (`FreeSchedule`,
from the table itself: segments appear in the stream in the order of the tick they start at). It
sends once that leaves room for SEND_AT bytes (or the rest of the table), as much as there is room
for. Should the device refuse a chunk all the same, its queue is smaller than the feeder counted:
the refusal bounds its size (`capacity`: the chunk did not fit in the room the device had then,
which was at most the room the schedule gives its queue less the bytes surely freed), and every
later chunk goes within that bound. The feeder also halves the refused chunk and, once the run has
started, waits until the device has run RETRY_TICKS more ticks (or RETRY_S on the wall clock,
without telemetry) before offering it again; while the queue fills no tick runs, and the smaller
chunk goes at once. A few refusals so take the feeder back to chunks that surely fit, instead of a
refusal for every other chunk.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from uktool.errors import DeviceError
from uktool.wire import generated as g
from uktool.wire.link import Link, Pending

if TYPE_CHECKING:
    from uktool.device.session import Device
    from uktool.device.upload import PreparedTable

MAX_CHUNK = 54  # STREAM_DATA.data: 58 payload bytes less the 4-byte offset
SEND_AT = 32  # room (bytes) the queue must surely have before the next chunk goes
QUEUE_BYTES = g.STREAM_QUEUE_BYTES  # the device's queue, as the feeder counts its room
RETRY_TICKS = 2  # device ticks after a refusal before the chunk is offered again
RETRY_S = 0.05  # ... or this long on the wall clock, whichever comes first
WIRE_OVERHEAD = 6 + 4  # COBS, delimiter, type, seq, CRC-16; the offset field


@dataclass
class StreamStats:
    """What a streamed run's feeding did, for the run's summary and the bench."""

    bytes_total: int = 0
    chunks_taken: int = 0
    chunks_refused: int = 0  # STREAM_FULL: the queue had no room yet
    wire_bytes: int = 0  # STREAM_BEGIN and every STREAM_DATA frame sent (first transmissions)
    lowest_fill: int | None = None  # EVENT STREAM_DONE: the device queue's fewest bytes
    underrun: bool = False  # EVENT STREAM_UNDERRUN came
    queue_bound: int | None = None  # the device queue's size at most, as refusals showed it

    @property
    def goodput(self) -> float:
        """Table bytes per wire byte the stream's frames cost (refused ones included)."""
        return self.bytes_total / self.wire_bytes if self.wire_bytes else 0.0


class FreeSchedule:
    """How many of a table's bytes a streaming device has surely freed by a given run tick."""

    def __init__(self, data: bytes) -> None:
        from uktool.trajectory.format import StreamDecoder, TableError, segment_bits

        self.header_bytes = 0
        self.start_ticks: list[int] = []  # per segment in stream order: its wheel's start tick
        self.end_bits: list[int] = []  # stream bits up to its end
        self.blind = False  # a table this host cannot decode: the device's refusals pace it
        dec = StreamDecoder(len(data), "streamed table", host=False)
        try:
            order = dec.feed(data)
        except TableError:  # (the device will refuse it; uktool itself streams none)
            self.blind = True
            return
        assert dec.codes is not None
        sums = [0, 0]
        bits = 0
        self.header_bytes = dec.header_bytes
        for wheel, seg in order:
            self.start_ticks.append(sums[wheel])
            sums[wheel] += seg.ticks
            bits += segment_bits(seg.kind, seg.ticks, seg.slope, seg.curve, dec.codes)
            self.end_bits.append(bits)

    # Bytes surely freed once the device has run tick `tick` (1 = the first): those before the
    # end of the last segment entered by then (a segment starting at s is entered in tick s + 1).
    def freed(self, tick: int | None) -> int:
        import bisect

        if tick is None:
            return 0  # still filling: the executor has not started
        k = bisect.bisect_right(self.start_ticks, tick - 1) - 1
        return self.header_bytes + (self.end_bits[k] // 8 if k >= 0 else 0)


class StreamFeeder:
    """Sends one table's bytes to a streaming device within the room its queue surely has."""

    def __init__(
        self, link: Link, data: bytes, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.link = link
        self.data = data
        self.clock = clock
        self.schedule = FreeSchedule(data)
        self.taken = 0  # bytes the device took
        self.chunk = MAX_CHUNK
        self.stats = StreamStats(bytes_total=len(data))
        self.error: int | None = None  # the code of a refusal that ended the stream
        self.closed = False  # nothing more to send (all taken, refused, or the run ended)
        self._pending: Pending | None = None
        self._pending_len = 0
        self._retry_tick: int | None = None
        self._retry_s = 0.0
        self._tick: int | None = None  # the run tick of the latest pump
        # the device queue's size as far as the feeder knows: QUEUE_BYTES, or less once a
        # refusal showed it to be smaller
        self.capacity = QUEUE_BYTES
        self._sent_freed = 0  # the bytes surely freed when the chunk in flight was sent

    @property
    def complete(self) -> bool:
        """Every byte of the table was taken."""
        return self.taken == len(self.data)

    # Stop sending (the run ended or was stopped); a chunk in flight is still answered.
    def close(self) -> None:
        self.closed = True

    # Take the answer to the chunk in flight, if it came; then send the next one when due.
    # `tick` is the device's run tick from its latest TELEMETRY (None before the first).
    def pump(self, tick: int | None) -> None:
        self._tick = tick
        p = self._pending
        if p is not None:
            if not (p.done or p.cancelled):
                return
            self._pending = None
            self._answered(p, tick)
        if self.closed or self.complete:
            return
        if self._retry_tick is not None:
            ticks_ok = tick is not None and tick - self._retry_tick >= RETRY_TICKS
            if not ticks_ok and self.clock() < self._retry_s:
                return
            self._retry_tick = None
        if not self.link.idle:  # one request in flight at a time (a PING, a STOP)
            return
        left = len(self.data) - self.taken
        freed = self.schedule.freed(tick)
        room = self.capacity - (self.taken - freed)
        # since a refusal, until the chunks are whole again (or always, for a table it cannot read)
        probing = self.chunk < MAX_CHUNK or self.schedule.blind
        # filling (no TELEMETRY yet): up to the brim, which starts the run
        want = min(SEND_AT, left) if tick is not None else 1
        if not probing and room < want:
            return  # not surely room enough yet
        n = min(self.chunk, left, max(room, 1))
        chunk = self.data[self.taken : self.taken + n]
        self._pending = self.link.submit(g.StreamData(offset=self.taken, data=chunk))
        self._pending_len = n
        self._sent_freed = freed
        self.stats.wire_bytes += len(self._pending.wire) or n + WIRE_OVERHEAD

    # One chunk's answer: taken (ACK, or acknowledged by a later reply), refused STREAM_FULL
    # (wait, then a smaller chunk), or a refusal that ends the stream.
    def _answered(self, p: Pending, tick: int | None) -> None:
        error = p.error
        if p.cancelled:
            self.closed = True
        elif error is None:
            self.taken += self._pending_len
            self.stats.chunks_taken += 1
            self.chunk = min(MAX_CHUNK, self.chunk * 2)
        elif error == g.ErrorCode.STREAM_FULL:
            self.stats.chunks_refused += 1
            self.chunk = max(1, min(self.chunk, self._pending_len) // 2)
            if not self.schedule.blind:
                # no room for n bytes: the queue holds fewer than n more than it held, which was
                # at most the bytes taken less those surely freed when the chunk was sent
                bound = self._pending_len - 1 + self.taken - self._sent_freed
                self.capacity = max(1, min(self.capacity, bound))
                self.stats.queue_bound = self.capacity
                if tick is None and self.taken < self.capacity:
                    # filling: no tick runs and waiting frees nothing; the smaller chunk goes at
                    # once (each refusal lowers the bound: a few at most)
                    return
            # before any TELEMETRY the wall clock paces; the first one releases the retry
            self._retry_tick = tick if tick is not None else -(10**9)
            self._retry_s = self.clock() + RETRY_S
        else:
            self.error = error
            self.closed = True

    # An async message of the run: the stream's EVENTs. EVENT STOPPED first settles the chunk in
    # flight, so that its refusal is known before the run's outcome is decided from `error` (a
    # fault decides it without).
    def on_event(self, msg: g.Event) -> None:
        if msg.code == g.EventCode.STREAM_DONE:
            self.stats.lowest_fill = msg.detail
        elif msg.code == g.EventCode.STREAM_UNDERRUN:
            self.stats.underrun = True
            self.closed = True
        elif msg.code == g.EventCode.STOPPED:
            self.settle()
            self.closed = True

    # Take the answer to the chunk in flight, waiting for it if it has not come (the link
    # retransmits the request, and raises LinkTimeout when the device never answers). A device
    # sends its answer to a chunk before the EVENT of the run's end, but both may come in one read
    # (a host that fell behind its telemetry), or the answer later, after a retransmission: a
    # refusal of the table's last chunk (CRC_MISMATCH) that ended the run must not be taken for
    # the table's end.
    def settle(self) -> None:
        p = self._pending
        if p is None:
            return
        if not (p.done or p.cancelled):
            self.link.pump(lambda: p.done or p.cancelled)
        self._pending = None
        self._answered(p, self._tick)


# STREAM_BEGIN for `data` (a version 3 table): the device enters RUNNING with an empty queue.
def begin_stream(dev: Device, data: bytes) -> StreamFeeder:
    from uktool.wire.crc import table_crc32

    if len(data) > g.STREAM_MAX_BYTES:
        raise DeviceError(
            f"table of {len(data)} bytes: a streamed table is at most {g.STREAM_MAX_BYTES} bytes"
        )
    dev.request(g.StreamBegin(total_len=len(data), crc32=table_crc32(data)))
    feeder = StreamFeeder(dev.link, data)
    feeder.stats.wire_bytes += 8 + 6  # STREAM_BEGIN's payload and framing
    return feeder


# The name of a refusal code, for messages.
def error_name(code: int) -> str:
    try:
        return g.ErrorCode(code).name
    except ValueError:
        return f"error {code}"


# Check a table to stream against the device before anything is sent: its size, its control
# period and a .ukt's encoder resolution (upload.check_matches_device). No capacity limit: the
# point of streaming is a table larger than the device holds.
def check_streamable(prepared: PreparedTable, dev: Device) -> None:
    from uktool.device.upload import check_matches_device

    if len(prepared.data) > g.STREAM_MAX_BYTES:
        raise DeviceError(
            f"{prepared.source}: table of {len(prepared.data)} bytes; a streamed table is at "
            f"most {g.STREAM_MAX_BYTES} bytes"
        )
    check_matches_device(prepared, dev)
