"""`uktool demo`: the main job on the built-in emulated robot: plan, upload, run, report."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("demo")
@click.option(
    "--mission",
    default=None,
    type=click.Path(dir_okay=False),
    help="Mission to run; default: the shipped examples' circle.yaml (`uktool examples`).",
)
@click.option(
    "--out",
    "out_dir",
    default="out/demo",
    show_default=True,
    type=click.Path(file_okay=False),
    help="Directory for plots, profile and run log.",
)
@click.option(
    "--port",
    default="emu://demo?realtime=0&mismatch=0.2",
    show_default=True,
    help="Robot to run on; the default is the Python emulator with a 20 % motor gain "
    "mismatch, faster than real time.",
)
def command(mission: str | None, out_dir: str, port: str) -> None:
    """Plan the paper's circle, upload it to the emulated robot, run it and report the run."""
    from uktool.commands.plan import format_summary
    from uktool.commands.report import format_report
    from uktool.errors import UsageError
    from uktool.source_tree import examples_dir

    mission = mission or str(examples_dir() / "circle.yaml")
    if not Path(mission).is_file():
        raise UsageError(f"demo: mission file {mission} not found (`uktool examples` lists some)")
    from uktool.device.run import fly
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan, summarize, write_csv
    from uktool.report.html import report_run
    from uktool.report.plan_figures import write_plots

    m = load_mission(mission)
    profile = plan(m)
    click.echo("== plan ==")
    click.echo(format_summary(summarize(profile)))
    out = Path(out_dir)
    files = [write_csv(profile, out / "profile.csv"), *write_plots(profile, out)]
    click.echo(f"\n== upload and run on {port} ==")
    fly(m, mission, profile, port, out / "run.csv", echo=click.echo)
    report, run_files = report_run(out / "run.csv", profile, mission, m.name, out)
    click.echo("\n== report ==")
    click.echo(format_report(report.to_json()))
    click.echo(f"\nwrote {len(files) + len(run_files)} files to {out}/:")
    for f in files + run_files:
        click.echo(f"  {f}")
