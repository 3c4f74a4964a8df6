"""`uktool report RUN.csv --mission MISSION.yaml`: compare a measured run with its plan."""

from __future__ import annotations

import json
from pathlib import Path

import click


@click.command("report")
@click.argument("run_log", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--mission", "-m", "mission_path", required=True,
              type=click.Path(dir_okay=False, path_type=Path), help="The mission that was run.")
@click.option("--json", "as_json", is_flag=True, help="Print the numbers as one JSON object.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Write figures (paths, wheel rates, errors) into this directory.")
def command(run_log: Path, mission_path: Path, as_json: bool, plot_dir: Path | None) -> None:
    """Lap time, wheel travel, path and rate tracking errors of a run against its plan."""
    from uktool.mission import load_mission
    from uktool.planner import plan
    from uktool.report import build_report
    from uktool.runlog import read_runlog

    log = read_runlog(run_log)
    report = build_report(log, plan(load_mission(mission_path)))
    if plot_dir is not None:
        from uktool.report_plots import write_report_plots

        for p in write_report_plots(report, log, plot_dir):
            click.echo(f"wrote {p}", err=as_json)
    if as_json:
        click.echo(json.dumps(report.to_json(), indent=2))
    else:
        click.echo(format_report(report.to_json()))


# A short human summary of the report numbers.
def format_report(r: dict) -> str:
    def pct(v: float | None) -> str:
        return "n/a" if v is None else f"{v:+.2f} %"

    def sec(v: float | None) -> str:
        return "not completed" if v is None else f"{v:.2f} s"

    lines = [
        f"run: {r['duration_s']:.2f} s, outcome: {r['outcome'] or 'unknown'}",
        f"lap time: {sec(r['lap_time_s'])} measured, {sec(r['lap_time_planned_s'])} planned "
        f"({pct(r['lap_time_error_pct'])})",
    ]
    for side in ("left", "right"):
        tr = r["travel_m"][side]
        lines.append(f"{side:5s} wheel: travel {tr['measured']:.3f} m of {tr['planned']:.3f} m "
                     f"({pct(r['travel_error_pct'][side])}), rate error rms "
                     f"{1000 * r['rate_error_rms_mps'][side]:.1f} mm/s")
    lines.append(f"path error: max {1000 * r['path_error_max_m']:.1f} mm, "
                 f"rms {1000 * r['path_error_rms_m']:.1f} mm")
    return "\n".join(lines)
