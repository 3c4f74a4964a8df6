"""`uktool ports`: list serial ports, marking the ones that look like a robot's board."""

from __future__ import annotations

import json

import click


@click.command("ports")
@click.option("--json", "as_json", is_flag=True, help="Print the list as JSON.")
def command(as_json: bool) -> None:
    """List serial ports and which of them look like an Arduino-like board."""
    from uktool.device.ports import list_ports

    ports = list_ports()
    if as_json:
        click.echo(json.dumps([p.__dict__ for p in ports], indent=2))
        return
    if not ports:
        click.echo("no serial ports found (use --port emu:// for the emulated robot)")
    for p in ports:
        click.echo(("* " if p.known else "  ") + p.label())
