"""`uktool estop`: emergency stop, motors off at once, the device latched in FAULT (through resets
and power cycles) until `uktool estop --clear`."""

from __future__ import annotations

import click

from uktool.commands._device_opts import device_options


@click.command("estop")
@device_options
@click.option(
    "--clear",
    is_flag=True,
    help="Release a latched ESTOP (and any other fault) instead: the device leaves FAULT.",
)
def command(port: str | None, baud: int, clear: bool) -> None:
    """Cut both motors immediately; the ESTOP stays latched, even across a reset or power cycle,
    until `uktool estop --clear`. When another uktool holds the port (a run in another terminal),
    that process is asked to send the ESTOP (killed if it does not let go), then it is sent again
    from here."""
    from uktool.device.estop import LATCH_MESSAGE, estop_latched
    from uktool.device.handover import open_taking_over
    from uktool.device.run import fault_names
    from uktool.device.session import Device
    from uktool.wire import generated as g

    def open_device() -> Device:
        return Device.open(port, baud=baud)

    def say(line: str) -> None:
        click.echo(line, err=True)

    # a clear never takes a port over from another uktool
    with open_device() if clear else open_taking_over(open_device, True, say) as dev:
        st = dev.estop_clear() if clear else dev.estop()
    line = f"{dev.port}: state {g.State(st.state).name}, faults {fault_names(st.fault_bits)}"
    click.echo(line + (f"; {LATCH_MESSAGE}" if estop_latched(st) else ""))
