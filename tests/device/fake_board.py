"""Boards that do not answer HELLO, on a pseudo-terminal: for the diagnosis tests.

`FakeBoard(kind, baud)` serves the slave side of a pty from a thread, as one of:
  silent      nothing ever comes back
  echo        every byte sent comes straight back (a loopback, an adapter with no board)
  sketch      another Arduino sketch: prints a line of text every 0.1 s
  banner      another sketch that prints its line once, 0.3 s after power-up (from setup())
  bootloader  an STK500v1 bootloader (optiboot with no sketch): answers 0x30 0x20 with 0x14 0x10
  uktool      uktool's firmware (the Python emulator's device) with its `baud` set to `baud`

How real the wrong rate is: the board reads the rate the host set on the pty (termios, which on
Linux the master reports for the slave) and, when it differs from its own, every burst of bytes
is resampled as a UART at the other rate would see it: 8N1 frames sent back to back, the receiver
finds each falling edge, samples the middle of its own bit times, and delivers a byte whose stop
bit is low as NUL (as Linux does for a framing error without PARMRK). Line noise, clock drift and
the timing between bursts are not modelled (each burst starts on a fresh edge). An echo is
electrical, so it comes back at the host's rate whatever the board's.
"""

from __future__ import annotations

import contextlib
import os
import select
import termios
import threading
import time
import tty

SKETCH_LINE = b"Blink sketch v2 ready, LED on pin 13\r\n"
BANNER_AT_S = 0.3
SPEEDS = {
    getattr(termios, f"B{rate}"): rate for rate in (9600, 19200, 38400, 57600, 115200, 230400)
}


# Bytes sent back to back at `src` baud (8N1) as a UART receiving at `dst` baud reads them.
def resample(data: bytes, src: int, dst: int) -> bytes:
    if src == dst or not data:
        return data
    bits = [b for byte in data for b in (0, *((byte >> i) & 1 for i in range(8)), 1)]
    bit_s, end = 1.0 / src, len(bits) / src

    def level(t: float) -> int:
        i = int(t / bit_s)
        return bits[i] if 0 <= i < len(bits) else 1

    out, t, step = bytearray(), 0.0, 1.0 / dst
    while True:
        edge = _next_fall(bits, t, bit_s)
        if edge is None or edge >= end:
            return bytes(out)
        value = sum(level(edge + (k + 1.5) * step) << k for k in range(8))
        out.append(value if level(edge + 9.5 * step) else 0)  # framing error: NUL
        t = edge + 9.5 * step


# The time of the first high-to-low transition of the bit list at or after `t`.
def _next_fall(bits: list[int], t: float, bit_s: float) -> float | None:
    i = max(0, int(t / bit_s + 1e-9))
    if i * bit_s < t - 1e-12:
        i += 1
    for j in range(i, len(bits)):
        if bits[j] == 0 and (j == 0 or bits[j - 1] == 1):
            return j * bit_s
    return None


class FakeBoard:
    """One fake board on a pty; `path` is the port to give uktool. Use as a context manager."""

    def __init__(self, kind: str, baud: int = 115200):
        self.kind, self.baud = kind, baud
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self.device = None
        if kind == "uktool":
            from uktool.sim.emulator import SimDevice
            from uktool.sim.options import EmuOptions

            self.device = SimDevice(EmuOptions(baud=baud, eeprom_ms=0.0), None)

    def __enter__(self) -> FakeBoard:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
        os.close(self.master)
        os.close(self.slave)

    # The rate the host has set on its side of the pty.
    def host_baud(self) -> int:
        return SPEEDS.get(termios.tcgetattr(self.master)[5], 0)

    # Send bytes the board transmits at its own rate, as the host's UART receives them.
    def transmit(self, data: bytes) -> None:
        if data:
            with contextlib.suppress(BlockingIOError):  # nobody reads: the bytes are lost
                os.write(self.master, resample(data, self.baud, self.host_baud()))

    # What the board's UART receives of bytes the host sent at its rate.
    def received(self, raw: bytes) -> bytes:
        return resample(raw, self.host_baud(), self.baud)

    def _serve(self) -> None:
        origin = time.monotonic()
        next_line = origin
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.005)
            raw = b""
            if ready:
                try:
                    raw = os.read(self.master, 4096)
                except OSError:
                    raw = b""
            now = time.monotonic()
            if self.kind == "echo" and raw:
                with contextlib.suppress(BlockingIOError):
                    os.write(self.master, raw)
            elif self.kind == "sketch" and now >= next_line:
                self.transmit(SKETCH_LINE)
                next_line = now + 0.1
            elif self.kind == "banner" and now - origin >= BANNER_AT_S and next_line >= 0:
                self.transmit(SKETCH_LINE)
                next_line = -1.0
            elif self.kind == "bootloader" and b"\x30\x20" in self.received(raw):
                self.transmit(b"\x14\x10")
            elif self.device is not None:
                self._run_device(raw, (now - origin) * 1e6)

    # Step the emulated firmware to `now_us`, hand it what arrived, send what it says.
    def _run_device(self, raw: bytes, now_us: float) -> None:
        assert self.device is not None
        self.device.run_until(now_us)
        if raw:
            self.device.host_write(self.received(raw))
        self.transmit(self.device.host_read())
