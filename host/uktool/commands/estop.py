"""`uktool estop`: emergency stop, motors off at once, device latched in FAULT."""

from __future__ import annotations

import click

from uktool.commands._device_opts import device_options


@click.command("estop")
@device_options
@click.option("--clear", is_flag=True, help="Clear the latched fault instead (after an ESTOP).")
def command(port: str | None, baud: int, clear: bool) -> None:
    """Cut both motors immediately (or, with --clear, leave FAULT)."""
    from uktool.device.run import fault_names
    from uktool.device.session import Device
    from uktool.wire import generated as g

    with Device.open(port, baud=baud) as dev:
        st = dev.clear_fault() if clear else dev.estop()
    click.echo(f"{dev.port}: state {g.State(st.state).name}, faults {fault_names(st.fault_bits)}")
