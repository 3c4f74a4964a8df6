"""One direction of a UART line in simulated time: bytes leave at the baud rate, in order.

A byte written at time t starts when the line is free and ends one character time later (10 bits
for 8N1: 86.8 µs at 115200 baud); it is delivered at the end of its stop bit. The bytes still in
flight are also the sender's transmit buffer, so `pending(t)` is the occupancy of a TX ring that
the hardware drains at line rate. An optional seeded noise flips one bit of a byte with a given
probability, for testing a link layer against a bad cable.
"""

from __future__ import annotations

import random
from collections import deque

BITS_PER_CHAR_8N1 = 10


class Line:
    """Bytes in flight on one wire, each stamped with the simulated time it arrives (µs)."""

    def __init__(self, baud: int, noise: float = 0.0, rng: random.Random | None = None):
        self.char_us = BITS_PER_CHAR_8N1 * 1e6 / baud
        self.noise = noise
        self.rng = rng or random.Random(0)
        self.free_at_us = 0.0
        self._queue: deque[tuple[float, int]] = deque()

    # A new line rate for the bytes sent from now on (those in flight keep their times).
    def set_baud(self, baud: int) -> None:
        self.char_us = BITS_PER_CHAR_8N1 * 1e6 / baud

    # Put bytes on the line at `now_us`; returns the time the last one arrives.
    def send(self, data: bytes, now_us: float) -> float:
        t = max(now_us, self.free_at_us)
        for byte in data:
            if self.noise and self.rng.random() < self.noise:
                byte ^= 1 << self.rng.randrange(8)
            t += self.char_us
            self._queue.append((t, byte))
        self.free_at_us = t
        return t

    # Arrival time of the next byte still in flight, or None.
    def next_time(self) -> float | None:
        return self._queue[0][0] if self._queue else None

    # Arrival time of the last byte in flight, or None.
    def last_time(self) -> float | None:
        return self._queue[-1][0] if self._queue else None

    # Remove and return the next byte in flight with its arrival time.
    def pop(self) -> tuple[float, int]:
        return self._queue.popleft()

    # Every byte that has arrived by `until_us`, removed from the line.
    def deliver(self, until_us: float) -> bytes:
        out = bytearray()
        q = self._queue
        while q and q[0][0] <= until_us:
            out.append(q.popleft()[1])
        return bytes(out)

    # Bytes sent but not yet arrived at `now_us` (the sender's TX buffer occupancy).
    def pending(self, now_us: float) -> int:
        q = self._queue
        if not q or q[-1][0] <= now_us:
            return 0
        n = 0
        for t, _ in reversed(q):
            if t <= now_us:
                break
            n += 1
        return n

    # Time at which at most `occupancy` bytes will still be in flight.
    def time_when_pending_at_most(self, occupancy: int) -> float:
        q = self._queue
        if len(q) <= occupancy:
            return 0.0
        return q[len(q) - 1 - occupancy][0]

    # Forget every byte in flight (a reset of the port's buffers).
    def clear(self) -> None:
        self._queue.clear()
