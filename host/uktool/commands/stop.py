"""`uktool stop`: controlled stop (ramp to zero), waiting until the motors are off."""

from __future__ import annotations

import click

from uktool.commands._device_opts import device_options


@click.command("stop")
@device_options
def command(port: str | None, baud: int) -> None:
    """Ramp both wheels to zero and wait until the device reports the motors off. When another
    uktool holds the port (a run in another terminal), it gets a Ctrl-C and stops the robot."""
    from uktool.device.estop import LATCH_MESSAGE, estop_latched
    from uktool.device.handover import open_taking_over
    from uktool.device.session import Device
    from uktool.wire import generated as g

    def say(line: str) -> None:
        click.echo(line, err=True)

    with open_taking_over(lambda: Device.open(port, baud=baud), False, say) as dev:
        st = dev.stop(wait=True)
    latched = f"; {LATCH_MESSAGE}" if estop_latched(st) else ""
    click.echo(f"{dev.port}: stopped, state {g.State(st.state).name}{latched}")
