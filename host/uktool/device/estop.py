"""What a command tells a person about the ESTOP latch and about a link timeout of 0.

The firmware keeps an ESTOP latched in EEPROM until ESTOP_CLEAR (`uktool estop --clear`), through
resets and power cycles; every command that meets it says so and names the fix. A link timeout of
0 (the default) means the device never stops on its own when the host goes quiet: over a USB cable
that is a robot that keeps driving when the cable comes out, so `upload` and `run` warn about it.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, TextIO

from uktool.errors import DeviceError
from uktool.wire import generated as g
from uktool.wire.link import NakError

if TYPE_CHECKING:
    from uktool.device.session import Device

LATCH_MESSAGE = "ESTOP latched: clear with `uktool estop --clear`"
LINK_TIMEOUT_FIX = "uktool config set link_timeout_ms 500"
URL_SCHEMES = ("emu://", "socket://", "faulty://", "rfc2217://", "loop://")


# True when STATUS shows an ESTOP the device still holds (FAULT with the ESTOP bit).
def estop_latched(st: g.Status) -> bool:
    return st.state == g.State.FAULT and bool(st.fault_bits & g.Fault.ESTOP)


# The one-line refusal of `request` by a device whose ESTOP is latched.
def latched_refusal(port: str, request: str) -> str:
    return f"{port}: {request} refused (FAULT_ACTIVE): {LATCH_MESSAGE}"


class EstopLatched(NakError):
    """A request refused FAULT_ACTIVE because the device's ESTOP is latched: the message names
    the fix."""

    def __init__(self, request: Any, port: str) -> None:
        super().__init__(request, g.ErrorCode.FAULT_ACTIVE, port)
        self.args = (latched_refusal(port, request.NAME),)

    def __str__(self) -> str:
        return str(self.args[0])


# True for a serial device path (a USB-serial board, or a pty standing in for one), false for a
# port URL (the emulators, a TCP bridge, the fault injector): only a cable can be pulled.
def is_serial_port(port: str) -> bool:
    return "://" not in port and not port.startswith(URL_SCHEMES)


# The warning for `port` whose link_timeout_ms is `timeout_ms`, or None when there is none.
def link_timeout_warning(port: str, timeout_ms: int) -> str | None:
    if timeout_ms != 0 or not is_serial_port(port):
        return None
    return (
        f"uktool: warning: {port}: link_timeout_ms is 0, so the robot keeps driving if the cable "
        f"is pulled; set a timeout with `{LINK_TIMEOUT_FIX}` (0 suits untethered runs: "
        "docs/field-trial.md)"
    )


# Before `upload` or `run` (`request`, the refused request's name) sends anything: refuse a
# latched ESTOP with its fix, and warn when the device would outlive its cable.
def preflight(dev: Device, request: str, stream: TextIO | None = None) -> None:
    if estop_latched(dev.status()):
        raise DeviceError(latched_refusal(dev.port, request))
    warn_link_timeout(dev, stream)


# Warn once on stderr (one line) when the device on a serial port would outlive its cable.
def warn_link_timeout(dev: Device, stream: TextIO | None = None) -> None:
    if not is_serial_port(dev.port):
        return  # no parameter read for the emulators and bridges
    message = link_timeout_warning(dev.port, dev.param_get("link_timeout_ms"))
    if message:
        out = stream or sys.stderr
        out.write(message + "\n")
        out.flush()
