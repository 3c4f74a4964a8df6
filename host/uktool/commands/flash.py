"""`uktool flash`: build the firmware if needed and write it to a board with avrdude."""

from __future__ import annotations

import shlex
from pathlib import Path

import click


@click.command("flash")
@click.option(
    "--board",
    "board_name",
    type=click.Choice(["uno", "nano", "nano-old", "mega"]),
    help="Board and bootloader: uno, nano (new bootloader, 115200 baud), nano-old "
    "(57600 baud) or mega; default: told by the port's USB id (Uno, Mega).",
)
@click.option(
    "--port",
    "-p",
    envvar="UKTOOL_PORT",
    default=None,
    help="Serial port of the board; default: $UKTOOL_PORT, else the one attached "
    "Arduino-like board.",
)
@click.option(
    "--hex",
    "hex_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Flash this Intel HEX file instead of building firmware/.",
)
@click.option("--dry-run", is_flag=True, help="Print the commands without running them.")
def command(board_name: str | None, port: str | None, hex_path: Path | None, dry_run: bool) -> None:
    """Build the firmware for a board and flash it through the bootloader, verified."""
    from uktool.device.flash import (
        board_from_port,
        board_spec,
        build_firmware,
        flash_plan,
        run_avrdude,
    )
    from uktool.device.ports import resolve_port
    from uktool.errors import DeviceError, UsageError

    try:
        port = resolve_port(port)
    except DeviceError:
        if not dry_run:
            raise
        port = "PORT"
    name = board_name or board_from_port(port)
    if name is None:
        raise UsageError(
            f"--board: cannot tell which board is on {port} from its USB id; "
            "pass --board uno, nano, nano-old or mega"
        )
    plan = flash_plan(board_spec(name), port, hex_path)
    if dry_run:
        if plan.build_cmd:
            click.echo(shlex.join(plan.build_cmd))
        click.echo(shlex.join(plan.avrdude_cmd))
        return
    build_firmware(plan, echo=lambda s: click.echo(s, err=True))
    click.echo(f"flashing {plan.hex_path} to {plan.board.description} on {port} ...")
    result = run_avrdude(plan)
    size = result.bytes_verified or result.bytes_written
    click.echo(
        f"flashed and verified{f' {size} bytes' if size else ''} on {port}; "
        f"check it with `uktool status --port {port}`"
    )
