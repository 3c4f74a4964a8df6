"""`uktool config get|set|list|backup|restore`: device parameters by name, in real units."""

from __future__ import annotations

import json

import click

from uktool.commands._device_opts import port_option


@click.group("config")
def command() -> None:
    """Read and write the device's parameters by name, in real units (Q16.16 converted), and
    back them up to or restore them from a JSON file."""


@command.command("list")
@port_option
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def list_params(port: str | None, as_json: bool) -> None:
    """Every parameter with its value, unit and range."""
    from uktool.device.session import Device
    from uktool.wire.params import SPECS

    with Device.open(port) as dev:
        raw = dev.params()
    if as_json:
        click.echo(
            json.dumps(
                {
                    n: {"value": SPECS[n].to_real(v), "raw": v, "unit": SPECS[n].unit}
                    | ({"name": SPECS[n].name_of(v)} if SPECS[n].names else {})
                    for n, v in raw.items()
                }
            )
        )
        return
    for name, value in raw.items():
        sp = SPECS[name]
        shown = sp.name_of(value) or f"{sp.to_real(value):g}"
        click.echo(f"{name:18s} {shown:>12s}  {sp.unit:22s} range {sp.range_text()}")


@command.command("get")
@click.argument("name")
@port_option
def get(name: str, port: str | None) -> None:
    """Print one parameter's value in its unit."""
    from uktool.device.session import Device
    from uktool.wire.params import spec

    sp = spec(name, "command line")
    with Device.open(port) as dev:
        raw = dev.param_get(name)
    click.echo(f"{name} = {sp.describe(raw)}")


@command.command("set")
@click.argument("name")
@click.argument("value")
@port_option
def set_param(name: str, value: str, port: str | None) -> None:
    """Write one parameter (real units, or a name for a parameter that has them: `driver
    tb6612fng`; checked against its range first). It is stored in the device's EEPROM at once;
    `baud` takes effect after the next reset (then pass --baud)."""
    from uktool.device.session import Device
    from uktool.wire.params import parse_value, spec

    sp = spec(name, "command line")
    raw = sp.to_raw(parse_value(name, value), "command line", name)
    with Device.open(port) as dev:
        stored = dev.param_set(name, raw)
    click.echo(f"{name} = {sp.describe(stored)}")


@command.command("backup")
@click.argument("path", type=click.Path(dir_okay=False))
@port_option
def backup(path: str, port: str | None) -> None:
    """Save every parameter, the firmware build and the schema hash to a JSON file."""
    from pathlib import Path

    from uktool.device.backup import write_backup
    from uktool.device.session import Device

    with Device.open(port) as dev:
        raw = dev.params()
        write_backup(dev, raw, Path(path))
    click.echo(f"{len(raw)} parameters of {dev.port} saved to {path}")


@command.command("restore")
@click.argument("path", type=click.Path(dir_okay=False))
@port_option
def restore(path: str, port: str | None) -> None:
    """Write back a backup: refused for another schema, and every value is checked against its
    range before any is written."""
    from pathlib import Path

    from uktool.device.backup import parse_backup
    from uktool.device.session import Device
    from uktool.errors import InputError
    from uktool.wire import generated as g

    source = Path(path).name
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(source, "", f"cannot read the file ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise InputError(source, "", f"line {exc.lineno}: not JSON ({exc.msg})") from None
    with Device.open(port) as dev:
        assert dev.info is not None
        raw = parse_backup(doc, source, dev.info.schema_hash)
        changed = [n for n, v in raw.items() if dev.param_get(n) != v]
        # After PARAMS_CORRUPT every value is written, so the EEPROM holds the restored set
        # (and the device clears the bit) even where a value equals its default.
        corrupt = bool(dev.status().fault_bits & g.Fault.PARAMS_CORRUPT)
        for name in raw if corrupt else changed:
            dev.param_set(name, raw[name])
    click.echo(
        f"restored {len(raw)} parameters to {dev.port} ({len(changed)} changed"
        + (f": {', '.join(changed)})" if changed else ")")
    )
