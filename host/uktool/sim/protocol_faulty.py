"""pyserial URL handler for `faulty://`: a serial port that puts seeded line faults (corruption,
drops, duplicates, bursts, delay) in front of any other port URL. Options: uktool.sim.faulty.

    serial.serial_for_url(faulty_url("emu://?realtime=0", corrupt=1e-3, drop=0.01, seed=7))
"""

from __future__ import annotations

import signal
import time
from typing import TYPE_CHECKING, Any

import serial
from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from uktool.holders import PortBusy
from uktool.sim.faulty import FaultyOptions, make_lines, parse_url
from uktool.sim.urlhandler import register, url_to_open

if TYPE_CHECKING:
    from _typeshed import ReadableBuffer

register()

_POLL_S = 0.002  # longest single wait on the inner port while a read is pending


class Serial(SerialBase):
    """A serial port whose bytes pass a faulty line on their way to and from the inner port."""

    options: FaultyOptions
    inner: Any

    # Open the inner port and set up both fault lines.
    def open(self) -> None:
        # pyserial sets portstr and port together: the same string
        self.options = parse_url(url_to_open(self.is_open, self.port))
        try:
            self.inner = serial.serial_for_url(
                self.options.inner,
                baudrate=self.baudrate,
                timeout=0,
                write_timeout=self.write_timeout,
                exclusive=self.exclusive,
            )
        except PortBusy:
            raise  # the inner port's holder, said as for any busy port
        except (SerialException, ValueError) as exc:
            raise SerialException(
                f"faulty://: cannot open inner port {self.options.inner}: {exc}"
            ) from None
        self.tx_line, self.rx_line = make_lines(self.options)
        self._ready = bytearray()
        self._written = 0  # host bytes written, for sigint_after
        self.is_open = True

    # pyserial calls this for URL ports; the options are parsed at open().
    def from_url(self, url: str) -> FaultyOptions:
        return parse_url(url)

    # Nothing of our own to reconfigure.
    def _reconfigure_port(self) -> None:
        pass

    # Close the inner port.
    def close(self) -> None:
        if self.is_open:
            self.is_open = False
            self.inner.close()

    # ---- moving bytes -------------------------------------------------------------------------

    # Hand the inner port every host byte whose delay has passed.
    def _pump_tx(self) -> None:
        out = self.tx_line.pop_ready(time.monotonic())
        if out:
            self.inner.write(out)

    # Take what the inner port has (waiting up to `wait_s` for the first byte) through the line.
    def _pump_rx(self, want: int, wait_s: float) -> None:
        self.inner.timeout = wait_s
        n = max(want, self.inner.in_waiting or 0, 1)
        got = self.inner.read(n) if wait_s > 0 or self.inner.in_waiting else b""
        if got:
            self.rx_line.push(bytes(got), time.monotonic())
        self._ready += self.rx_line.pop_ready(time.monotonic())

    @property
    def in_waiting(self) -> int:
        """Bytes that have passed the line and wait to be read."""
        self._check_open()
        self._pump_tx()
        self._pump_rx(0, 0)
        return len(self._ready)

    # Read up to `size` bytes, waiting at most `timeout` seconds (None: forever).
    def read(self, size: int = 1) -> bytes:
        self._check_open()
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        while True:
            self._pump_tx()
            left = None if deadline is None else deadline - time.monotonic()
            if len(self._ready) >= size or (left is not None and left <= 0):
                break
            wait = _POLL_S if left is None else min(left, _POLL_S)
            nxt = self.rx_line.next_release_s() or self.tx_line.next_release_s()
            if nxt is not None:
                wait = min(wait, max(0.0, nxt - time.monotonic()))
            self._pump_rx(size - len(self._ready), max(wait, 1e-4))
        out = bytes(self._ready[:size])
        del self._ready[:size]
        return out

    # Send bytes: they pass the host-to-device line (faults, delay) on their way.
    def write(self, data: ReadableBuffer) -> int:
        self._check_open()
        data = bytes(data)
        if self.options.record:
            with open(self.options.record, "ab") as f:
                f.write(data)
        self.tx_line.push(data, time.monotonic())
        self._pump_tx()
        before, self._written = self._written, self._written + len(data)
        for _ in (n for n in self.options.sigint_after if before < n <= self._written):
            signal.raise_signal(signal.SIGINT)  # as a Ctrl-C right after this write
        return len(data)

    # Wait until every written byte has left the delay line and the inner port.
    def flush(self) -> None:
        self._check_open()
        while self.tx_line.held:
            nxt = self.tx_line.next_release_s() or time.monotonic()
            time.sleep(max(0.0, nxt - time.monotonic()))
            self._pump_tx()
        self.inner.flush()

    # Drop what has arrived and not been read.
    def reset_input_buffer(self) -> None:
        self._check_open()
        self.rx_line.clear()
        self._ready.clear()
        self.inner.reset_input_buffer()

    # Drop what has been written and not yet delivered.
    def reset_output_buffer(self) -> None:
        self._check_open()
        self.tx_line.clear()
        self.inner.reset_output_buffer()

    def _check_open(self) -> None:
        """Raise pyserial's error when the port is closed."""
        if not self.is_open:
            raise PortNotOpenError()

    # Modem lines pass through to the inner port.
    def _update_dtr_state(self) -> None:
        if self.is_open:
            self.inner.dtr = self.dtr

    def _update_rts_state(self) -> None:
        if self.is_open:
            self.inner.rts = self.rts

    def _update_break_state(self) -> None:
        if self.is_open:
            self.inner.break_condition = self.break_condition


__all__ = ["Serial", "serial"]
