"""`uktool flash`: write the packaged firmware image to a board with avrdude (or build it first)."""

from __future__ import annotations

import shlex
from pathlib import Path

import click

# The motor drivers the firmware knows (the `driver` parameter's values, wire.generated).
DRIVERS = ("l298n", "tb6612fng", "pwm_dir")


@click.command("flash")
@click.option(
    "--board",
    "board_name",
    type=click.Choice(["uno", "nano", "nano-old", "mega"]),
    help="Board and bootloader: uno, nano (new bootloader, 115200 baud), nano-old "
    "(the same image, 57600 baud) or mega; default: told by the port's USB id (Uno, Mega).",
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
    help="Flash this Intel HEX file instead of the packaged image.",
)
@click.option(
    "--from-source",
    is_flag=True,
    help="Build the image from the source tree with make and avr-gcc first (a checkout only).",
)
@click.option(
    "--driver",
    type=click.Choice(DRIVERS),
    default=None,
    help="After flashing, store this motor driver in the device's parameters.",
)
@click.option("--dry-run", is_flag=True, help="Print the commands without running them.")
def command(
    board_name: str | None,
    port: str | None,
    hex_path: Path | None,
    from_source: bool,
    driver: str | None,
    dry_run: bool,
) -> None:
    """Flash the firmware for a board through its bootloader (verified); by default the
    prebuilt image that comes with uktool, so only avrdude is needed."""
    from uktool.device.flash import (
        board_from_port,
        board_spec,
        build_firmware,
        check_plan,
        flash_plan,
        run_avrdude,
        set_driver,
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
    plan = flash_plan(board_spec(name), port, hex_path, from_source)
    check_plan(plan)
    if dry_run:
        if plan.build_cmd:
            click.echo(shlex.join(plan.build_cmd))
        click.echo(shlex.join(plan.avrdude_cmd))
        return
    if plan.build_cmd:
        click.echo(f"building the firmware from source: {shlex.join(plan.build_cmd)}", err=True)
    build_firmware(plan)
    click.echo(
        f"flashing {plan.hex_path} ({plan.source}) to {plan.board.description} on {port} ..."
    )
    result = run_avrdude(plan)
    size = result.bytes_verified or result.bytes_written
    done = f"flashed and verified{f' {size} bytes' if size else ''} on {port}"
    check = f"check it with `uktool status --port {port}`"
    if driver is None:
        click.echo(f"{done}; {check}")
        return
    click.echo(done)
    set_driver(port, driver)
    click.echo(f"driver = {driver}, stored in the device's parameters; {check}")
