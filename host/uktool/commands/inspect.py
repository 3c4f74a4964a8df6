"""`uktool inspect FILE.ukt`: decode a trajectory table, check its CRC and summarise its replay."""

from __future__ import annotations

import json

import click


@click.command("inspect")
@click.argument("table", type=click.Path(dir_okay=False))
@click.option("--segments", "show_segments", is_flag=True, help="List every segment.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def command(table: str, show_segments: bool, as_json: bool) -> None:
    """Decode TABLE (a .ukt file), verify it and print its header, segments and replay figures."""
    from uktool.trajectory.files import read_table_file
    from uktool.trajectory.summary import format_segments, format_summary, inspect_summary

    decoded, data = read_table_file(table)
    summary = inspect_summary(decoded, data)
    if as_json:
        click.echo(json.dumps(summary))
        return
    click.echo(format_summary(summary))
    click.echo("crc32: ok")
    if show_segments:
        click.echo(format_segments(summary))
