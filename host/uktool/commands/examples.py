"""`uktool examples`: list the example missions and worlds that ship with uktool, or copy them."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("examples")
@click.option(
    "--copy",
    "dest",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Copy every example into this directory (worlds keep their ../mission references).",
)
@click.option("--force", is_flag=True, help="With --copy: overwrite files that exist.")
def command(dest: Path | None, force: bool) -> None:
    """List the shipped examples (name, kind, what it is), or copy them with --copy DIR."""
    from uktool.examples import copy_examples, list_examples

    if dest is None:
        for ex in list_examples():
            click.echo(f"{ex.name:24s} {ex.kind:8s} {ex.description}")
        return
    written = copy_examples(dest, force)
    click.echo(f"copied {len(written)} files to {dest}/; try `uktool plan {dest / 'circle.yaml'}`")
