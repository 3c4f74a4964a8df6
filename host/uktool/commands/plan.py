"""`uktool plan MISSION.yaml`: integrate the constrained motion and report, write or plot it."""

from __future__ import annotations

import json

import click


# Human-readable summary lines of a plan.
def format_summary(summary: dict) -> str:
    lap = summary["lap_time_s"]
    lines = [
        f"model {summary['model']}: {summary['duration_s']:.3f} s, {summary['samples']} samples "
        f"at {summary['sample_rate_hz']:g} Hz",
        "lap time: " + ("open path" if lap is None else f"{lap:.6f} s"),
    ]
    for side in ("left", "right"):
        w = summary["wheels"][side]
        lines.append(
            f"{side:>5} wheel: speed {w['speed_min_mps']:.6f} .. {w['speed_max_mps']:.6f}"
            f" m/s, |rate| <= {w['rate_max_radps']:.4f} rad/s, |accel| <= "
            f"{w['accel_max_mps2']:.4g} m/s^2"
        )
    res = summary["residual_max"]
    lines.append(f"max |phi| = {res['position']:.3g}, max |phi'| = {res['velocity']:.3g}")
    if summary["feasible"]:
        lines.append("feasible: yes (within the robot's wheel speed and acceleration limits)")
    else:
        lines.append("feasible: NO")
        for v in summary["violations"]:
            lines.append(
                f"  {v['wheel']} {v['quantity']} reaches {v['value']:.4g} "
                f"(limit {v['limit']:g}) from t = {v['t_s']:.3f} s"
            )
    return "\n".join(lines)


@click.command("plan")
@click.argument("mission", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write the profile as CSV.")
@click.option(
    "--plot",
    "plot_dir",
    type=click.Path(file_okay=False),
    help="Write wheel-speed, wheel-path and residual plots (PNG) to this directory.",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def command(mission: str, output: str | None, plot_dir: str | None, as_json: bool) -> None:
    """Plan MISSION (a YAML file) with the Udwadia-Kalaba equation and summarise the result."""
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan, summarize, write_csv

    profile = plan(load_mission(mission))
    summary = summarize(profile)
    written = []
    if output:
        written.append(write_csv(profile, output))
    if plot_dir:
        from uktool.report.plan_figures import write_plots

        written += write_plots(profile, plot_dir)
    if as_json:
        summary["files"] = [str(p) for p in written]
        click.echo(json.dumps(summary))
        return
    click.echo(format_summary(summary))
    for p in written:
        click.echo(f"wrote {p}")
