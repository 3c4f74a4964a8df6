"""`uktool report RUN.csv --mission MISSION.yaml [--truth TRUTH.csv]`: compare a measured run with
its plan (odometry), and one lap of it with the chassis' true pose when a truth file is given."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import click


@click.command("report")
@click.argument("run_log", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--mission",
    "-m",
    "mission_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The mission that was run.",
)
@click.option(
    "--out",
    "-o",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write the field-trial report (report.html, self-contained) and its PNG "
    "figures into this directory.",
)
@click.option("--json", "as_json", is_flag=True, help="Print the numbers as one JSON object.")
@click.option(
    "--plot",
    "plot_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write the PNG figures (paths, wheel rates, errors, PWM) into this directory.",
)
@click.option(
    "--truth",
    "truth_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="A truth CSV from an emulator on a world (the chassis' true pose per tick): compare "
    "one lap with it too.",
)
@click.option(
    "--truth-run",
    type=click.IntRange(min=1),
    help="The run of the truth file to compare (default: its last).",
)
@click.option(
    "--truth-lap",
    type=click.IntRange(min=1),
    help="The lap of the run log that run was (default: the log's last lap).",
)
@click.option(
    "--force",
    is_flag=True,
    help="Compare even when the mission's table CRC or SHA-256 differs from the log's (the "
    "report then carries a warning).",
)
def command(
    run_log: Path,
    mission_path: Path,
    out_dir: Path | None,
    as_json: bool,
    plot_dir: Path | None,
    truth_path: Path | None,
    truth_run: int | None,
    truth_lap: int | None,
    force: bool,
) -> None:
    """Lap time, wheel travel, path and rate tracking errors of a run against its plan.

    The figures are odometry (the robot's own encoders); with --truth, one lap is also compared
    with the chassis' true pose: true lap time, path error, final position error, odometry drift.
    """
    from uktool.commands._mission_match import check_mission
    from uktool.device.runlog import read_runlog
    from uktool.errors import UsageError
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan
    from uktool.report.html import build_field_report, field_json
    from uktool.report.truth import TruthInput
    from uktool.world.truth import read_truth

    if truth_path is None and (truth_run is not None or truth_lap is not None):
        raise UsageError("--truth-run and --truth-lap need --truth FILE")
    log = read_runlog(run_log)
    mission = load_mission(mission_path)
    profile = plan(mission)
    warnings = check_mission(log.header, mission, profile, mission_path, run_log, force)
    truth = None
    if truth_path is not None:
        truth = TruthInput(str(truth_path), read_truth(truth_path), truth_run, truth_lap)
    fr = build_field_report(
        log,
        profile,
        str(mission_path),
        getattr(mission, "name", None) or mission_path.stem,
        truth,
        warnings,
    )
    if out_dir is not None:
        from uktool.report.html import write_field_report

        for p in write_field_report(fr, out_dir):
            click.echo(f"wrote {p}", err=as_json)
    if plot_dir is not None:
        from uktool.report.run_figures import write_report_plots

        for p in write_report_plots(fr.laps[0], log, plot_dir, fr.profile, fr.laps, fr.truth):
            click.echo(f"wrote {p}", err=as_json)
    numbers = field_json(fr)
    if truth_path is not None and numbers.get("truth") is not None:
        from uktool.world.truth import read_truth_notes

        notes = read_truth_notes(truth_path)  # a measured (camera) file says how it was measured
        if notes:
            numbers["truth"]["measured"] = notes
    if as_json:
        click.echo(json.dumps(numbers, indent=2))
    else:
        click.echo(format_report(numbers))


# "lap time: 25.18 s measured, 25.13 s planned (+0.19 %)"; a lap cut short says only that.
def _lap_time_line(
    r: dict, sec: Callable[[float | None], str], pct: Callable[[float | None], str]
) -> str:
    planned = sec(r["lap_time_planned_s"])
    if r["lap_time_s"] is None:
        return f"lap time: not completed ({planned} planned)"
    error = pct(r["lap_time_error_pct"])
    return f"lap time: {sec(r['lap_time_s'])} measured, {planned} planned ({error})"


# A short human summary of the report numbers (the laps after the first on one line each), what
# they are measured with, and the truth comparison when there is one.
def format_report(r: dict) -> str:
    def pct(v: float | None) -> str:
        return "n/a" if v is None else f"{v:+.2f} %"

    def sec(v: float | None) -> str:
        return "not completed" if v is None else f"{v:.2f} s"

    lines = [f"WARNING: {w}" for w in r.get("warnings", [])] + [
        f"run: {r['duration_s']:.2f} s, outcome: {r['outcome'] or 'unknown'}",
        _lap_time_line(r, sec, pct),
    ]
    for side in ("left", "right"):
        tr = r["travel_m"][side]
        lines.append(
            f"{side:5s} wheel: travel {tr['measured']:.3f} m of {tr['planned']:.3f} m "
            f"({pct(r['travel_error_pct'][side])}), rate error rms "
            f"{1000 * r['rate_error_rms_mps'][side]:.1f} mm/s"
        )
    lines.append(
        f"path error: max {1000 * r['path_error_max_m']:.1f} mm, "
        f"rms {1000 * r['path_error_rms_m']:.1f} mm"
    )
    if "provenance" in r:
        lines.append(_geometry_line(r["provenance"]))
    for lap in r.get("laps", [])[1:]:
        lines.append(
            f"lap {lap['lap']}: {sec(lap['lap_time_s'])} "
            f"({pct(lap['lap_time_error_pct'])}), path error max "
            f"{1000 * lap['path_error_max_m']:.1f} mm"
        )
    t = r.get("truth")
    if t is None:
        lines.append("measured by odometry (the robot's own encoders), no truth file given")
        return "\n".join(lines)
    lines += [
        "measured by odometry (the robot's own encoders) above; by truth below",
        f"truth: {t['file']} run {t['run']} against lap {t['lap']} ({t['rows']} rows), the "
        "chassis' true pose",
        *(f"  {key}: {value}" for key, value in (t.get("measured") or {}).items()),
        "  lap time: n/a (open path)"
        if t["lap_time_planned_s"] is None
        else f"  lap time: {sec(t['lap_time_s'])} ({pct(t['lap_time_error_pct'])})",
        f"  path error: max {1000 * t['path_error_max_m']:.1f} mm, "
        f"rms {1000 * t['path_error_rms_m']:.1f} mm",
        f"  final position error: {1000 * t['final_position_error_m']:.1f} mm",
        f"  odometry drift: max {1000 * t['odometry_drift_max_m']:.1f} mm",
    ]
    return "\n".join(lines)


# "geometry: wheel radius 32.5 mm, track 200 mm (the table's)": what the odometry used.
def _geometry_line(p: dict) -> str:
    left, right = p.get("wheel_radius_left_m"), p.get("wheel_radius_right_m")
    if left is None or right is None or left == right:
        radius = f"wheel radius {1000 * p['wheel_radius_m']:.3f} mm"
    else:
        radius = f"wheel radii left {1000 * left:.3f}, right {1000 * right:.3f} mm"
    return f"geometry: {radius}, track {1000 * p['track_width_m']:.2f} mm (the table's)"
