"""`uktool plan MISSION.yaml`: integrate the constrained motion and report, write or plot it.

Exit status 0 for a feasible plan, 4 (CheckFailed) for one the robot cannot follow: a wheel over
its speed or acceleration limit, or constraint residuals beyond the planner's limit. The summary,
the CSV and the plots are written either way (they show what went wrong).
"""

from __future__ import annotations

import json
from pathlib import Path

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
        for r in summary["residual_excess"]:
            lines.append(f"  constraint {_residual_text(r)}")
    return "\n".join(lines)


# "position residual 0.00673 (limit 1e-06)": one residual that broke the planner's limit.
def _residual_text(r: dict) -> str:
    return f"{r['quantity']} residual {r['value']:.3g} (limit {r['limit']:.3g})"


_UNITS = {"speed": "m/s", "accel": "m/s^2"}


# The one line `plan` ends with for an infeasible mission: its first reason and how many more.
def infeasible_line(source: str, summary: dict) -> str:
    reasons = [
        f"{v['wheel']} wheel {v['quantity']} reaches {v['value']:.4g} {_UNITS[v['quantity']]} "
        f"(the robot's limit {v['limit']:.4g}) from t = {v['t_s']:.3f} s"
        for v in summary["violations"]
    ] + [
        f"constraint {_residual_text(r)}: the plan leaves its path"
        for r in summary["residual_excess"]
    ]
    more = f" (and {len(reasons) - 1} more)" if len(reasons) > 1 else ""
    return f"{source}: infeasible: {reasons[0]}{more}"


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
    from uktool.errors import CheckFailed
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan, plan_summary, summarize, write_csv

    written: list[Path] = []
    if plot_dir:  # the figures need every sample
        from uktool.report.plan_figures import write_plots

        profile = plan(load_mission(mission))
        summary = summarize(profile)
        if output:
            written.append(write_csv(profile, output))
        written += write_plots(profile, plot_dir)
    else:  # summary and CSV as the plan is computed: memory independent of its length
        summary = plan_summary(load_mission(mission), output)
        if output:
            written.append(Path(output))
    if as_json:
        summary["files"] = [str(p) for p in written]
        click.echo(json.dumps(summary))
    else:
        click.echo(format_summary(summary))
        for p in written:
            click.echo(f"wrote {p}")
    if not summary["feasible"]:
        raise CheckFailed(infeasible_line(mission, summary))
