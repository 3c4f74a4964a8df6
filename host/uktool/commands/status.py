"""`uktool status`: what the device is, what it holds and what state it is in."""

from __future__ import annotations

import json
from dataclasses import asdict

import click

from uktool.commands._device_opts import device_options


@click.command("status")
@device_options
@click.option("--json", "as_json", is_flag=True, help="Print INFO and STATUS as one JSON object.")
def command(port: str | None, baud: int, as_json: bool) -> None:
    """Show the device's firmware, capacities, state, stored table, link counters, and the motor
    driver it drives with its pins."""
    from uktool.device.estop import LATCH_MESSAGE, estop_latched
    from uktool.device.pins import DRIVER_NAMES, pin_lines
    from uktool.device.run import fault_names
    from uktool.device.session import Device, receiving_message
    from uktool.wire import generated as g

    with Device.open(port, baud=baud) as dev:
        info, st = dev.info, dev.status()
        driver = dev.param_get("driver")
    assert info is not None  # Device.open handshakes, and HELLO sets dev.info
    pins = pin_lines(info.board, driver)
    if as_json:
        out = {
            "port": dev.port,
            "info": asdict(info),
            "status": asdict(st),
            "state": g.State(st.state).name,
            "faults": fault_names(st.fault_bits),
            "estop_latched": estop_latched(st),
            "hint": LATCH_MESSAGE if estop_latched(st) else None,
            "board": g.Board(info.board).name,
            "driver": DRIVER_NAMES.get(driver, driver),
            "pins": pins,
        }
        click.echo(json.dumps(out))
        return
    click.echo(
        f"{dev.port}: {g.Board(info.board).name} firmware "
        f"{info.fw_major}.{info.fw_minor}.{info.fw_patch} (build {info.build_id:08x}), "
        f"protocol {info.protocol_version}, schema 0x{info.schema_hash:08X}"
    )
    click.echo(
        f"  control period {info.control_period_us} µs, table capacity "
        f"{info.table_capacity_bytes} B, receive window {info.rx_window_bytes} B"
    )
    table = f"{st.table_len} B, CRC 0x{st.table_crc32:08x}" if st.table_len else "none"
    click.echo(
        f"  state {g.State(st.state).name}, faults {fault_names(st.fault_bits)}, "
        f"table {table}, last run {st.run_tick} ticks, uptime {st.uptime_ms / 1000:.1f} s"
    )
    if estop_latched(st):
        click.echo(f"  {LATCH_MESSAGE}")
    if st.state == g.State.RECEIVING:
        click.echo(f"  {receiving_message(dev.port)}")
    click.echo(
        f"  link: {st.rx_bad_crc} bad CRC, {st.rx_bad_frame} bad frames, "
        f"{st.rx_overflow} overflow bytes, {st.seq_gaps} sequence gaps"
    )
    click.echo(f"  driver {DRIVER_NAMES.get(driver, driver)}, pins (docs/wiring.md):")
    for line in pins:
        click.echo(f"    {line}")
