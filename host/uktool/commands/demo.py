"""`uktool demo`: plan the built-in example mission and write its plots and profile."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("demo")
@click.option("--mission", default="examples/circle.yaml", show_default=True,
              type=click.Path(dir_okay=False), help="Mission to run (relative to the current "
              "directory).")
@click.option("--out", "out_dir", default="out/demo", show_default=True,
              type=click.Path(file_okay=False), help="Directory for the plots and the CSV.")
def command(mission: str, out_dir: str) -> None:
    """Plan the paper's circle case and write its plots and profile CSV."""
    from uktool.commands.plan import format_summary
    from uktool.errors import UsageError

    if not Path(mission).is_file():
        raise UsageError(f"demo: mission file {mission} not found (run from the repository root "
                         "or pass --mission PATH)")
    from uktool.mission import load_mission
    from uktool.planner import plan, summarize, write_csv
    from uktool.plots import write_plots

    profile = plan(load_mission(mission))
    click.echo(format_summary(summarize(profile)))
    out = Path(out_dir)
    files = [write_csv(profile, out / "profile.csv"), *write_plots(profile, out)]
    click.echo(f"wrote {len(files)} files to {out}/:")
    for f in files:
        click.echo(f"  {f}")
