"""Options shared by the commands that talk to a device."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import click

F = TypeVar("F", bound=Callable[..., Any])

_port = click.option(
    "--port",
    "-p",
    envvar="UKTOOL_PORT",
    default=None,
    help="Serial port, pyserial URL (socket://HOST:PORT), emu:// for the Python emulator or "
    "faulty://?inner=... for a noisy line; default: $UKTOOL_PORT, else the one attached "
    "Arduino-like board.",
)


# Record --baud for uktool.device.ports (every command's ports open at it).
def _choose_baud(_ctx: click.Context, _param: click.Parameter, value: int | None) -> int | None:
    from uktool.device.ports import choose_baud

    choose_baud(value)
    return value


_baud = click.option(
    "--baud",
    envvar="UKTOOL_BAUD",
    type=click.IntRange(9600, 115200),
    default=None,
    expose_value=False,
    callback=_choose_baud,
    help="Line rate in bit/s (default 115200): the device's `baud` parameter, which it uses "
    "after a reset; default: $UKTOOL_BAUD, else 115200.",
)


# --port and --baud for a command that talks to a device (only `port` reaches the command).
def port_option(f: F) -> F:
    return _port(_baud(f))
