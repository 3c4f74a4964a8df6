"""A serial line and a device's receive path in virtual time: deterministic link tests and benches.

SimLine is a pyserial-like stream for the host. Bytes the host writes travel at the line rate into
a receive ring of `ring_bytes` (bytes that find it full are lost, as on the MCU); the device takes
them out while it is not busy, passes complete frames to a Responder, stays busy for
`service_s(msg)` per request (e.g. EEPROM writes) and sends the reply back at the line rate.
`clock()` is the virtual time; reading with nothing to read advances it by `timeout`.
Filters can drop or corrupt frames in either direction.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from uktool.sim.responder import Responder
from uktool.wire.codec import decode_frame
from uktool.wire.errors import CodecError

Filter = Callable[[int, bytes], bytes | None]  # (frame index, wire) -> wire to send, or None


@dataclass
class LineStats:
    """What happened on the simulated line and in the device's ring."""

    ring_overflow_bytes: int = 0
    ring_peak_bytes: int = 0
    to_device_frames: int = 0
    to_host_frames: int = 0


class SimLine:
    """Host-side stream to a simulated device, with line pacing and a bounded receive ring."""

    def __init__(
        self,
        responder: Responder,
        *,
        baud: int = 115200,
        bits_per_byte: int = 10,
        ring_bytes: int = 256,
        service_s: Callable[[Any], float] = lambda m: 0.0,
        to_device: Filter | None = None,
        to_host: Filter | None = None,
    ) -> None:
        self.responder = responder
        self.byte_s = bits_per_byte / baud
        self.ring_bytes = ring_bytes
        self.service_s = service_s
        self.to_device, self.to_host = to_device, to_host
        self.timeout: float | None = 0.002
        self.now = 0.0
        self.stats = LineStats()
        self._tx_free = 0.0  # when the host->device wire is free again
        self._rx_free = 0.0  # device->host wire
        self._arrivals: list[tuple[float, int, int]] = []  # (time, order, byte) to the device
        self._order = 0
        self._ring: deque[tuple[float, int]] = deque()  # (arrival time, byte)
        self._busy_until = 0.0
        self._pending_reply: bytes = b""
        self._to_host: deque[tuple[float, int]] = deque()  # (time, byte) to the host
        self._device_time = 0.0
        self._tx_frames = 0
        self._rx_frames = 0

    # Virtual time in seconds.
    def clock(self) -> float:
        """The simulation's time (pass as Link(clock=...))."""
        return self.now

    @property
    def in_waiting(self) -> int:
        """Bytes that have reached the host by now."""
        self._run_device(self.now)
        return sum(1 for t, _ in self._to_host if t <= self.now)

    # Host writes: frames are paced onto the wire after what is already being sent.
    def write(self, data: bytes) -> int:
        """Queue bytes for the device at the line rate (filters see one frame at a time)."""
        for wire in _split_frames(bytes(data)):
            if self.to_device is not None and wire != b"\x00":
                self._tx_frames += 1
                filtered = self.to_device(self._tx_frames - 1, wire)
                if filtered is None:
                    continue
                wire = filtered
            start = max(self.now, self._tx_free)
            for k, byte in enumerate(wire):
                heapq.heappush(self._arrivals, (start + (k + 1) * self.byte_s, self._order, byte))
                self._order += 1
            self._tx_free = start + len(wire) * self.byte_s
        return len(data)

    # Host reads: up to n bytes that have arrived; waits (virtually) up to `timeout`.
    def read(self, n: int = 1) -> bytes:
        """pyserial-like read in virtual time."""
        end = self.now + (self.timeout or 0.0)
        while True:
            self._run_device(self.now)
            ready = [b for t, b in list(self._to_host)[:n] if t <= self.now]
            if len(ready) >= n or self.now >= end:
                break
            nxt = self._next_event()
            self.now = min(end, nxt) if nxt is not None else end
        for _ in ready:
            self._to_host.popleft()
        return bytes(ready)

    # Device-originated bytes (e.g. async frames) sent at `now`.
    def device_send(self, wire: bytes) -> None:
        """Queue bytes from the device to the host at the line rate."""
        self._queue_to_host(wire, self.now)

    def _next_event(self) -> float | None:
        times = [
            t
            for t in (
                self._arrivals[0][0] if self._arrivals else None,
                self._busy_until if self._busy_until > self.now else None,
                self._to_host[0][0] if self._to_host else None,
            )
            if t is not None
        ]
        future = [t for t in times if t > self.now]
        return min(future) if future else None

    # Advance the device to time `t`: ring fill, frame processing, replies, in time order.
    def _run_device(self, t: float) -> None:
        while True:
            if self._pending_reply and self._busy_until <= t:
                self._queue_to_host(self._pending_reply, self._busy_until)
                self._pending_reply = b""
            free_at = max(self._device_time, self._busy_until)
            consume_at = max(free_at, self._ring[0][0]) if self._ring else None
            if consume_at is not None and consume_at > t:
                consume_at = None
            arrive_at = self._arrivals[0][0] if self._arrivals else None
            if arrive_at is not None and arrive_at > t:
                arrive_at = None
            if arrive_at is not None and (consume_at is None or arrive_at <= consume_at):
                at, _, byte = heapq.heappop(self._arrivals)
                if len(self._ring) >= self.ring_bytes:
                    self.stats.ring_overflow_bytes += 1
                else:
                    self._ring.append((at, byte))
                    self.stats.ring_peak_bytes = max(self.stats.ring_peak_bytes, len(self._ring))
            elif consume_at is not None:
                self._device_time = consume_at
                self._consume(self._ring.popleft()[1])
            else:
                return

    # The device takes one byte out of its ring.
    def _consume(self, byte: int) -> None:
        before = self.responder.deframer.stats.frames
        reply = self.responder.feed(bytes((byte,)))
        if self.responder.deframer.stats.frames == before:
            return
        self.stats.to_device_frames += 1
        busy = self._service_of_last()
        self._busy_until = self._device_time + busy
        self._pending_reply += reply

    def _service_of_last(self) -> float:
        msg = getattr(self.responder, "last_request", None)
        return self.service_s(msg) if msg is not None else 0.0

    def _queue_to_host(self, data: bytes, at: float) -> None:
        for wire in _split_frames(data):
            if self.to_host is not None:
                self._rx_frames += 1
                filtered = self.to_host(self._rx_frames - 1, wire)
                if filtered is None:
                    continue
                wire = filtered
            self.stats.to_host_frames += 1
            start = max(at, self._rx_free)
            for k, byte in enumerate(wire):
                self._to_host.append((start + (k + 1) * self.byte_s, byte))
            self._rx_free = start + len(wire) * self.byte_s


# Split a byte string after each 0x00 delimiter (a trailing partial frame stays one piece).
def _split_frames(data: bytes) -> list[bytes]:
    out, start = [], 0
    for i, byte in enumerate(data):
        if byte == 0:
            out.append(data[start : i + 1])
            start = i + 1
    if start < len(data):
        out.append(data[start:])
    return out


# Flip one bit of a frame's body (keeps the COBS structure, breaks the CRC).
def corrupt(wire: bytes) -> bytes:
    """A copy of `wire` with one payload bit flipped so that only the CRC check catches it."""
    b = bytearray(wire)
    for i in range(len(b) - 2, 0, -1):
        if b[i] not in (0x00, 0x01) and b[i] ^ 0x10:
            b[i] ^= 0x10
            try:
                decode_frame(bytes(b))
            except CodecError:
                return bytes(b)
            b[i] ^= 0x10
    raise ValueError(f"cannot corrupt frame {wire.hex()}")
