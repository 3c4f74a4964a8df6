"""An in-memory, thread-safe pair of pyserial-like byte streams (for tests and in-process peers)."""

from __future__ import annotations

import threading
import time


class _Channel:
    """One direction: a byte buffer with a condition variable."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.cond = threading.Condition()
        self.closed = False


class PipeEnd:
    """One end of a pipe: write() goes to the peer, read(n) waits up to `timeout` seconds."""

    def __init__(self, rx: _Channel, tx: _Channel, timeout: float | None = 1.0) -> None:
        self._rx, self._tx = rx, tx
        self.timeout = timeout

    @property
    def in_waiting(self) -> int:
        """Bytes that can be read without waiting."""
        with self._rx.cond:
            return len(self._rx.buf)

    # Send bytes to the other end.
    def write(self, data: bytes) -> int:
        """Append to the peer's receive buffer; OSError once the pipe is closed."""
        with self._tx.cond:
            if self._tx.closed:
                raise OSError("pipe closed")
            self._tx.buf += data
            self._tx.cond.notify_all()
        return len(data)

    # Read up to n bytes, waiting at most `timeout` seconds for the first n to arrive.
    def read(self, n: int = 1) -> bytes:
        """pyserial semantics: returns when n bytes are there or the timeout passed."""
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        with self._rx.cond:
            while len(self._rx.buf) < n and not self._rx.closed:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    break
                self._rx.cond.wait(left)
            out = bytes(self._rx.buf[:n])
            del self._rx.buf[:n]
            return out

    # Drop whatever is waiting to be read.
    def reset_input_buffer(self) -> None:
        """Discard received bytes not yet read."""
        with self._rx.cond:
            self._rx.buf.clear()

    # Close both directions.
    def close(self) -> None:
        """Further writes raise OSError; pending reads return what is there."""
        for ch in (self._rx, self._tx):
            with ch.cond:
                ch.closed = True
                ch.cond.notify_all()


# Two connected ends: bytes written to one are read from the other.
def pipe_pair(timeout: float | None = 1.0) -> tuple[PipeEnd, PipeEnd]:
    """A connected (host end, device end) pair."""
    a, b = _Channel(), _Channel()
    return PipeEnd(a, b, timeout), PipeEnd(b, a, timeout)
