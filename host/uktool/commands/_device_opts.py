"""Options shared by the commands that talk to a device: the port and the line's baud rate."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import click

from uktool.device.ports import BAUD
from uktool.wire.params import SPECS

F = TypeVar("F", bound=Callable[..., object])
BAUD_SPEC = SPECS["baud"]  # the rates the firmware's `baud` parameter takes

port_option = click.option(
    "--port",
    "-p",
    envvar="UKTOOL_PORT",
    default=None,
    help="Serial port, pyserial URL (socket://HOST:PORT), emu:// for the Python emulator or "
    "faulty://?inner=... for a noisy line; default: $UKTOOL_PORT, else the one attached "
    "Arduino-like board.",
)

baud_option = click.option(
    "--baud",
    envvar="UKTOOL_BAUD",
    type=click.IntRange(BAUD_SPEC.raw_min, BAUD_SPEC.raw_max),
    default=BAUD,
    show_default=True,
    help="Line rate in bit/s: the device's `baud` parameter (a Bluetooth module set to "
    "9600, say); default: $UKTOOL_BAUD, else 115200.",
)


# Add --port and --baud to a command (its function takes `port` and `baud`).
def device_options(func: F) -> F:
    return port_option(baud_option(func))
