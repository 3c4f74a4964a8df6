"""Why a port does not answer HELLO: one line naming the case and the next step.

Run once the handshake has failed (session.Device.open). It listens to what comes back for a
HELLO sent at the configured rate, then tells apart: an echo of what was sent (a loopback, or a
USB-serial adapter without a board); printable text (another sketch; its first line shown); an
Arduino bootloader answering STK500v1 sync (no uktool firmware flashed); the device answering, or
printing, at another common rate (9600 … 115200); bytes that decode as nothing; no bytes at all.
The rate scan and the bootloader probe need a serial device whose rate can be set: URL ports
(socket://, emu://) get the first checks only. The port's rate is put back afterwards.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass
from typing import Any

from uktool import progress
from uktool.wire import codec
from uktool.wire import generated as g

COMMON_BAUDS = (9600, 19200, 38400, 57600, 115200)
LISTEN_S = 0.3  # how long each probe listens for an answer
QUIET_S = 0.1  # ... and a little more while bytes keep coming, up to LISTEN_MAX_S
LISTEN_MAX_S = 1.0
STK_GET_SYNC = b"\x30\x20"  # STK500v1 Cmd_STK_GET_SYNC, Sync_CRC_EOP (avrdude -c arduino)
STK_INSYNC_OK = b"\x14\x10"  # Resp_STK_INSYNC, Resp_STK_OK
STK_TRIES = 2
TEXT_SHARE = 0.9  # printable share of the received bytes that makes them text
TEXT_MIN_CHARS = 3
SHOWN_CHARS = 60  # of the first line of text


@dataclass(frozen=True)
class Heard:
    """What came back at one rate after `sent`."""

    baud: int
    sent: bytes
    data: bytes

    def frames(self) -> int:
        """Valid uktool frames among the bytes."""
        return len(codec.Deframer().feed(self.data + b"\x00"))

    def echo(self) -> bool:
        """True when the bytes are what was sent (or its start)."""
        body = self.sent.strip(b"\x00")
        got = self.data.strip(b"\x00")
        return len(got) >= 4 and (body in got or body.startswith(got))

    def text(self) -> str | None:
        """The first line, when the bytes are printable text."""
        chars = self.data.replace(b"\x00", b"")
        printable = sum(32 <= b < 127 or b in b"\r\n\t" for b in chars)
        if printable < TEXT_MIN_CHARS or printable < TEXT_SHARE * len(chars):
            return None
        lines = [ln.strip() for ln in chars.decode("ascii", "replace").splitlines()]
        first = next((ln for ln in lines if ln), "")
        return first[:SHOWN_CHARS] + ("…" if len(first) > SHOWN_CHARS else "")


# Why a device on `port` did not answer HELLO at `baud` and the next step, as one clause
# ("it answers at 9600 baud, not 115200: use --baud 9600").
# `early`: bytes that arrived before the handshake (during the boot wait).
def no_hello(stream: Any, port: str, baud: int, early: bytes = b"") -> str:
    hello = b"\x00" + codec.encode(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH), 0)
    heard = _listen(stream, hello, baud, early)
    if heard.echo():
        return (
            "it echoes what uktool sends: a loopback, or a USB-serial adapter with no board "
            "behind it (check that the board is connected and TX/RX are wired to it)"
        )
    line = heard.text()
    if line is not None:
        return _sketch(port, baud, line)
    if heard.frames():
        return (
            "it sends uktool frames but not the answer to HELLO: reset the board and retry; "
            "if it persists, reflash it with `uktool flash`"
        )
    if "://" in port:
        return _nothing(port, baud, heard)
    return _local(stream, port, baud, heard)


# The cases only a serial device can show: a bootloader, another rate; else nothing useful.
def _local(stream: Any, port: str, baud: int, heard: Heard) -> str:
    try:
        if _bootloader(stream, port):
            return (
                "the Arduino bootloader answers (STK500 sync) but no uktool firmware "
                f"runs: flash it with `uktool flash --port {port}`"
            )
        for rate in (r for r in COMMON_BAUDS if r != baud):
            progress.note(f"no answer to HELLO: diagnosing {port}, trying {rate} baud")
            hello = b"\x00" + codec.encode(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH), 0)
            other = _listen(stream, hello, rate)
            if other.frames():
                return f"it answers at {rate} baud, not {baud}: use --baud {rate}"
            line = other.text()
            if line is not None:
                return _sketch(port, rate, line)
    finally:
        _set_baud(stream, baud)
    return _nothing(port, baud, heard)


# Another program on the board: what it prints, and the fix.
def _sketch(port: str, baud: int, line: str) -> str:
    return (
        f"it prints text at {baud} baud, not uktool frames: another sketch runs there "
        f"(its first line: {line!r}); flash uktool's firmware with `uktool flash --port {port}`"
    )


# Nothing decoded: bytes that are noise at every rate tried, or silence.
def _nothing(port: str, baud: int, heard: Heard) -> str:
    rates = "any common rate (9600 to 115200 baud)" if "://" not in port else f"{baud} baud"
    if heard.data.strip(b"\x00"):
        sample = " ".join(f"{b:02x}" for b in heard.data[:8])
        return (
            f"it sends bytes that are neither text nor uktool frames at {rates} "
            f"({len(heard.data)} bytes: {sample} …): check the wiring, the ground and the "
            "board's clock"
        )
    return (
        f"no bytes at all at {rates}: is the board powered and connected, "
        f"uktool's firmware flashed (`uktool flash`), and TX/RX not swapped?"
    )


# Send `sent` at `baud` and collect what comes back (and `early`, bytes already received).
def _listen(stream: Any, sent: bytes, baud: int, early: bytes = b"") -> Heard:
    _set_baud(stream, baud)
    with contextlib.suppress(Exception):
        stream.reset_input_buffer()
    stream.write(sent)
    got = bytearray(early)
    start = last = time.monotonic()
    while True:
        now = time.monotonic()
        if now - start >= LISTEN_MAX_S or (now - start >= LISTEN_S and now - last >= QUIET_S):
            break
        chunk = stream.read(max(1, getattr(stream, "in_waiting", 0) or 1))
        if chunk:
            got += chunk
            last = time.monotonic()
    return Heard(baud, sent, bytes(got))


# True when an STK500v1 bootloader answers sync (after a DTR reset, as avrdude does).
def _bootloader(stream: Any, port: str) -> bool:
    progress.note(f"no answer to HELLO: diagnosing {port}, asking for a bootloader")
    with contextlib.suppress(Exception):  # a pty has no modem lines
        stream.dtr = False
        time.sleep(0.05)
        stream.dtr = True
    for _ in range(STK_TRIES):
        heard = _listen(stream, STK_GET_SYNC, getattr(stream, "baudrate", 0))
        if STK_INSYNC_OK in heard.data:
            return True
    return False


# Set the port's rate, where it has one.
def _set_baud(stream: Any, baud: int) -> None:
    if baud and getattr(stream, "baudrate", baud) != baud:
        stream.baudrate = baud
