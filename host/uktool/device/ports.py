"""The robot's serial port: find it (explicit, $UKTOOL_PORT, or the one attached board), open it.

Port URLs open through pyserial: emu:// (the Python emulator) and faulty:// (line faults in front
of another port) are handled by uktool.sim, which pyserial imports only when such a URL is opened.
"""

from __future__ import annotations

import contextlib
import errno
import os
from dataclasses import dataclass
from typing import Any

from uktool.errors import DeviceError, PortBusyError
from uktool.holders import PortBusy, busy_message, parse_busy_line, port_holder
from uktool.wire import generated as g

BAUD = g.PROTOCOL["baud"]  # the firmware's default rate (parameter `baud`)


# The package holding pyserial's `protocol_<scheme>` modules for emu:// and faulty://.
URL_HANDLER_PACKAGE = "uktool.sim"

# USB vendor/product ids of the boards and USB-serial bridges an Arduino robot uses.
KNOWN_USB_IDS: dict[tuple[int, int], str] = {
    (0x2341, 0x0043): "Arduino Uno",
    (0x2341, 0x0001): "Arduino Uno (old)",
    (0x2341, 0x0010): "Arduino Mega 2560",
    (0x2341, 0x0042): "Arduino Mega 2560 R3",
    (0x2A03, 0x0043): "Arduino Uno (arduino.org)",
    (0x2A03, 0x0042): "Arduino Mega 2560 (arduino.org)",
    (0x1A86, 0x7523): "CH340 USB-serial (Nano/Uno clone)",
    (0x1A86, 0x5523): "CH341 USB-serial",
    (0x1A86, 0x55D4): "CH9102 USB-serial (Nano/ESP32-style clones)",
    (0x0403, 0x6001): "FTDI FT232R (Nano, older boards)",
    (0x10C4, 0xEA60): "CP210x USB-serial",
}


@dataclass(frozen=True)
class PortInfo:
    """One serial port that looks like a robot: its device path and what it appears to be."""

    device: str
    vid: int | None
    pid: int | None
    description: str
    known: bool

    def label(self) -> str:
        """A one-line description such as '/dev/ttyACM0 (Arduino Uno, 2341:0043)'."""
        ids = f"{self.vid:04x}:{self.pid:04x}" if self.vid is not None else "no USB id"
        return f"{self.device} ({self.description}, {ids})"


# Describe every serial port pyserial can see, marking the ones with a known board USB id.
def list_ports() -> list[PortInfo]:
    from serial.tools import list_ports as lp

    found = []
    for p in sorted(lp.comports(), key=lambda p: p.device):
        key = (p.vid, p.pid) if p.vid is not None else None
        name = KNOWN_USB_IDS.get(key) if key else None
        found.append(
            PortInfo(
                p.device, p.vid, p.pid, name or p.description or "serial port", name is not None
            )
        )
    return found


# Choose the port to open: the explicit one, else $UKTOOL_PORT, else the single known board.
def resolve_port(port: str | None, candidates: list[PortInfo] | None = None) -> str:
    if port:
        return port
    env = os.environ.get("UKTOOL_PORT")
    if env:
        return env
    ports = list_ports() if candidates is None else candidates
    boards = [p for p in ports if p.known]
    if len(boards) == 1:
        return boards[0].device
    seen = "; ".join(p.label() for p in ports) or "no serial ports at all"
    if not boards:
        raise DeviceError(
            f"no Arduino-like board found (seen: {seen}); "
            "plug one in or pass --port (emu:// for the emulator)"
        )
    raise DeviceError(
        f"several boards found ({len(boards)} of the ports seen: {seen}); "
        "choose one with --port or UKTOOL_PORT"
    )


# Open a pyserial port (path or URL, emu:// included) with the protocol's line settings, for
# this process alone: a serial device is flocked (pyserial's exclusive mode) and put in the
# tty's exclusive mode (TIOCEXCL, so that a serial monitor cannot share it either), emu:// locks
# its state file; a port someone holds raises a DeviceError naming them where the OS can tell.
def open_stream(port: str, baud: int = BAUD) -> Any:
    import serial

    if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)
    try:
        stream = serial.serial_for_url(
            port, baudrate=baud, timeout=0.002, write_timeout=2.0, exclusive=True
        )
    except PortBusy as exc:
        raise PortBusyError(str(exc), exc.holder) from None
    except (serial.SerialException, ValueError) as exc:
        raise open_failure(port, exc) from None
    if port.lower().startswith("socket://"):
        return BusyCheck(stream, port)
    if "://" not in port:
        _exclude_others(stream, port)
    return stream


# The error for a port that would not open, one line: missing (with the ports there are), busy
# (a PortBusyError naming its holder), not permitted, else the OS's reason once.
def open_failure(port: str, exc: Exception) -> DeviceError:
    code = getattr(exc, "errno", None)
    if "://" in port or code is None:
        return DeviceError(f"cannot open {port}: {exc}")
    if code == errno.ENOENT:
        return DeviceError(f"{port} does not exist; {ports_here()}")
    if code in (errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK):
        holder = port_holder(port)
        return PortBusyError(busy_message(port, holder), holder)
    if code == errno.EACCES:
        return DeviceError(permission_hint(port))
    return DeviceError(f"cannot open {port}: {os.strerror(code)}")


# The serial ports there are, for a message about a port that does not exist.
def ports_here() -> str:
    seen = [p.label() for p in list_ports()]
    listed = "; ".join(seen) if seen else "none"
    return f"serial ports here: {listed} (emu:// is the emulated robot; `uktool ports` lists them)"


# What to do when the OS refuses a serial device for lack of permission.
def permission_hint(port: str) -> str:
    return (
        f"{port}: permission denied; add yourself to the dialout group "
        "(sudo usermod -aG dialout $USER, then log in again) or add a udev rule"
    )


# Put a real serial device in the tty's exclusive mode (further opens fail with EBUSY), so
# programs that do not flock (a serial monitor, screen) cannot share it either. Not on a pty:
# an emulator keeps its slave open, so the mode would outlive a uktool that was killed.
def _exclude_others(stream: Any, port: str) -> None:
    if os.path.realpath(port).startswith("/dev/pts/"):
        return
    with contextlib.suppress(ImportError, OSError, AttributeError, TypeError):
        import fcntl
        import termios

        fcntl.ioctl(stream.fileno(), termios.TIOCEXCL)


# A simulator's TCP server (uk_sim, `uktool emulate`) that already has a client sends this line to
# a second one and closes it (firmware/sim/uart_bridge.c, uktool/sim/server.py).
BUSY_PREFIX = b"busy:"
BUSY_LINE_MAX = 200


class BusyCheck:
    """A socket stream whose first bytes are checked for the server's busy line: a refused
    connection raises DeviceError with that line instead of looking like a silent device."""

    def __init__(self, stream: Any, port: str):
        self._stream = stream
        self._port = port
        self._head = b""  # first bytes, held back while they may still be the busy line
        self._decided = False

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)

    def reset_input_buffer(self) -> None:
        """Discard received bytes, but not the busy line (it still raises)."""
        while not self._decided and self._stream.in_waiting:
            self.read(self._stream.in_waiting)
        self._head = b""
        self._stream.reset_input_buffer()

    def read(self, size: int = 1) -> bytes:
        """Bytes from the stream, once they cannot be the busy line (else DeviceError)."""
        data = bytes(self._stream.read(size))
        if self._decided:
            return data
        self._head += data
        n = min(len(self._head), len(BUSY_PREFIX))
        if self._head[:n] != BUSY_PREFIX[:n]:
            self._decided = True
            out, self._head = self._head, b""
            return out
        if n == len(BUSY_PREFIX) and (b"\n" in self._head or len(self._head) >= BUSY_LINE_MAX):
            line = self._head.split(b"\n", 1)[0][:BUSY_LINE_MAX].decode("utf-8", "replace")
            holder = parse_busy_line(line)
            raise PortBusyError(busy_message(self._port, holder), holder)
        return b""
