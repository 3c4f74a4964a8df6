"""The twin's stream queue: a streamed run's table bytes as the firmware holds them.

The firmware (device_stream.cpp) keeps a streamed table in a RAM ring of `QUEUE_BYTES` (the EEPROM
writer's buffer, idle during a run), checks each STREAM_DATA chunk with the byte-fed table
validator before the executor may read it, and frees the bytes its executor has decoded. Its
executor decodes one segment ahead per wheel between ticks (the next stream segment only once its
wheel's slot is free) and starves when a wheel's segment has run out and the next one is not
decoded. This model follows the same rules so that the twin takes, refuses, starts and underruns
where the firmware does: a segment can be decoded once every byte it ends in has been taken, the
last stream byte only once the table's CRC-32 has checked (so the executor never runs a table
whose CRC is wrong to its end), and the bytes before the byte the last decoded segment ends in
are free.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

from uktool.trajectory.executor import TableExecutor
from uktool.trajectory.format import (
    CRC_BYTES,
    MIN_TABLE_BYTES,
    Segment,
    StreamDecoder,
    Table,
    TableError,
    segment_bits,
)
from uktool.wire import generated as g

QUEUE_BYTES = g.STREAM_QUEUE_BYTES  # firmware: the EEPROM writer's ring (eeprom_writer.h)
E = g.ErrorCode


# The NAK code of a table check that failed on streamed bytes (firmware Device::stream_data).
def refusal(exc: TableError) -> int:
    return E.CRC_MISMATCH if exc.field == "crc" else E.TABLE_INVALID


@dataclass
class _Decoded:
    """A segment of the stream as the firmware's executor decodes it: wheel, segment, last byte."""

    wheel: int
    segment: Segment
    end_byte: int  # table offset just past the byte its last bit is in
    free_to: int  # table offset of the byte the next segment starts in (before it: free)


@dataclass
class StreamQueue:
    """One streamed table: what arrived, what the executor may read, what it has decoded."""

    total_len: int
    crc32: int
    period_us: int
    counts_per_rev: int
    received: int = 0  # bytes taken (ACKed chunks)
    readable: int = 0  # bytes the executor may read: checked, the last one only after the CRC
    checked: bool = False  # every byte is in and the whole table passed its checks
    lowest_fill: int | None = None  # fewest bytes queued after a decode pass, once running
    underrun: bool = False
    executor: TableExecutor | None = None
    _decoder: StreamDecoder = field(init=False)
    _available: list[_Decoded] = field(default_factory=list)  # checked, in stream order
    _bit_end: int = 0  # stream bits of the segments checked so far
    _decoded: int = 0  # stream segments the executor has decoded (handed to its wheels)
    _freed: int = 0  # table bytes before the executor's read position
    _crc: int = 0  # running CRC-32 of the bytes before the table's last four

    def __post_init__(self) -> None:
        self._decoder = StreamDecoder(
            self.total_len, "streamed table", host=False
        )  # the device's checks

    # Free queue bytes: the ring less what is received and not yet freed.
    @property
    def room(self) -> int:
        return QUEUE_BYTES - (self.received - self._freed)

    # True once the run may start: the queue is full or holds the whole (checked) table.
    @property
    def ready(self) -> bool:
        return self.checked or self.room == 0

    # STREAM_DATA: 0 when taken, STREAM_FULL when not taken, else the code that ends the stream.
    def offer(self, offset: int, data: bytes) -> int:
        if offset != self.received or len(data) > self.room:
            return E.STREAM_FULL
        if self.received + len(data) > self.total_len:
            return E.OVERFLOW
        try:
            code = self._check(data)
        except TableError as exc:
            return refusal(exc)
        if code:
            return code
        self.received += len(data)
        self.readable = self.received if self.checked else min(self.received, self.total_len - 5)
        self.pump()
        return 0

    # Feed the chunk to the table checks; the device's own checks once the header is in.
    def _check(self, data: bytes) -> int:
        dec = self._decoder
        had_header = dec.header is not None
        segments = dec.feed(data)
        if dec.header is not None and not had_header:
            if dec.header.counts_per_rev != self.counts_per_rev:
                return E.TABLE_INVALID
            if dec.header.period_us != self.period_us:
                return E.PERIOD_MISMATCH
        assert dec.codes is not None or not segments
        for wheel, seg in segments:
            assert dec.codes is not None
            self._bit_end += segment_bits(seg.kind, seg.ticks, seg.slope, seg.curve, dec.codes)
            end = dec.header_bytes + (self._bit_end + 7) // 8
            self._available.append(_Decoded(wheel, seg, end, dec.header_bytes + self._bit_end // 8))
        body = self.total_len - CRC_BYTES - self.received  # bytes of the chunk before the CRC
        self._crc = zlib.crc32(data[: max(body, 0)], self._crc)
        if self.received + len(data) == self.total_len:
            dec.finish()  # the table's own CRC-32 and the end-of-stream checks
            if self._crc != self.crc32:  # not the table STREAM_BEGIN announced
                return E.CRC_MISMATCH
            self.checked = True
        return 0

    # The executor over the bytes received so far (the run starts): wheels fed by pump().
    def start(self) -> TableExecutor:
        header = self._decoder.header
        assert header is not None  # the queue is full or complete: the header is in
        table = Table(header, [], [])  # type: ignore[arg-type]  # grown by pump()
        self.executor = TableExecutor(table)
        self._freed = self._decoder.header_bytes
        self.pump()
        return self.executor

    # Between ticks: decode what the firmware's prefetch decodes, free what it frees.
    def pump(self) -> None:
        ex = self.executor
        if ex is None:
            return
        while self._decoded < len(self._available):
            item = self._available[self._decoded]
            if item.end_byte > self.readable:
                break
            wheel = ex.wheels[item.wheel]
            # its next slot is full (a wheel whose segment has run out enters the next one at
            # once, as the firmware's prefetch does between ticks, and so holds one more)
            if len(wheel.segments) - wheel.index >= 1 + (wheel.remaining == 0):
                break
            wheel.segments.append(item.segment)  # type: ignore[attr-defined]
            self._decoded += 1
            self._freed = max(self._freed, item.free_to)
        if self._decoded == len(self._available) and self.checked:
            self._freed = self.total_len  # the CRC and padding: nothing left to read
        if not self.checked:
            fill = self.received - self._freed
            self.lowest_fill = fill if self.lowest_fill is None else min(self.lowest_fill, fill)

    # True when a wheel needs its next segment this tick and it has not been decoded.
    def starved(self) -> bool:
        ex = self.executor
        assert ex is not None
        if ex.finished:
            return False
        return any(w.remaining == 0 and w.index >= len(w.segments) for w in ex.wheels)


# Why STREAM_BEGIN is refused (0: it is not).
def begin_refusal(total_len: int) -> int:
    if not MIN_TABLE_BYTES <= total_len <= g.STREAM_MAX_BYTES:
        return E.TOO_LARGE
    return 0
