"""`uktool monitor`: print every telemetry frame and event the device sends, until Ctrl-C."""

from __future__ import annotations

import json
from dataclasses import asdict

import click

from uktool.commands._device_opts import device_options


@click.command("monitor")
@device_options
@click.option("--count", type=click.IntRange(min=1), help="Stop after this many messages.")
def command(port: str | None, baud: int, count: int | None) -> None:
    """Print the device's asynchronous messages as JSON lines (TELEMETRY, EVENT)."""
    from uktool.device.session import Device
    from uktool.wire import generated as g

    seen = 0
    with Device.open(port, baud=baud) as dev:
        try:
            for msg in dev.messages():
                fields = asdict(msg)
                if isinstance(msg, g.Event):
                    fields["code"] = g.EventCode(msg.code).name
                click.echo(json.dumps({"type": msg.NAME, **fields}))
                seen += 1
                if count and seen >= count:
                    break
        except KeyboardInterrupt:
            pass
