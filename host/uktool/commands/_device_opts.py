"""Options shared by the commands that talk to a device."""

from __future__ import annotations

import click

port_option = click.option(
    "--port",
    "-p",
    envvar="UKTOOL_PORT",
    default=None,
    help="Serial port, pyserial URL (socket://HOST:PORT), emu:// for the Python emulator or "
    "faulty://?inner=... for a noisy line; default: $UKTOOL_PORT, else the one attached "
    "Arduino-like board.",
)
