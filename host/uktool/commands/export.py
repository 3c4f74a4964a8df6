"""`uktool export RUN.csv --mcap RUN.mcap [--mission M.yaml] [--truth TRUTH.csv]`: a run log as an
MCAP file that opens in Foxglove (odometry, the planned path, wheel plots, the truth)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

if TYPE_CHECKING:  # imported when the command runs
    from uktool.device.runlog import RunLog
    from uktool.export.messages import Truth
    from uktool.report.analysis import Pose


@click.command("export")
@click.argument("run_log", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--mcap",
    "mcap_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the run as an MCAP file (Foxglove's schemas, JSON messages).",
)
@click.option(
    "--mission",
    "-m",
    "mission_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="The mission that was run: adds the planned path (checked against the log like "
    "`uktool report` does; --force to export anyway).",
)
@click.option(
    "--truth",
    "truth_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="A truth CSV (emulator on a world, or `uktool track`): adds the true pose of its last "
    "run, on the clock of the log's last lap.",
)
@click.option("--force", is_flag=True, help="Export with a mission that does not match the log.")
def command(
    run_log: Path,
    mcap_path: Path,
    mission_path: Path | None,
    truth_path: Path | None,
    force: bool,
) -> None:
    """Export RUN_LOG for Foxglove: /odometry/pose, /odometry/path, /planned/path (--mission),
    /truth/pose and /truth/path (--truth), /tf, /wheels/left, /wheels/right and /device."""
    from uktool.device.runlog import read_runlog
    from uktool.export.mcap_file import write_mcap
    from uktool.export.messages import export_messages

    log = read_runlog(run_log)
    planned: Pose | None = None
    warnings: tuple[str, ...] = ()
    if mission_path is not None:
        log, planned, warnings = _with_mission(log, mission_path, run_log, force)
    truth = _truth(truth_path) if truth_path is not None else None
    meta = {"run_log": str(run_log), "mission": str(mission_path or ""), **_provenance(log)}
    meta["warnings"] = "; ".join(warnings)
    counts = write_mcap(export_messages(log, planned, truth, str(run_log)), mcap_path, meta)
    click.echo(f"wrote {mcap_path}: {sum(counts.values())} messages on {len(counts)} channels")
    for topic, n in counts.items():
        click.echo(f"  {topic}: {n}")
    for warning in warnings:
        click.echo(f"WARNING: {warning}")


# The log with the mission's geometry where it has none, the planned pose, and the warning of a
# mission that does not match (--force; refused without).
def _with_mission(
    log: RunLog, mission_path: Path, run_log: Path, force: bool
) -> tuple[RunLog, Pose, tuple[str, ...]]:
    from uktool.commands._mission_match import check_mission
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan
    from uktool.report.analysis import planned_pose, with_profile_geometry

    mission = load_mission(mission_path)
    profile = plan(mission)
    warnings = check_mission(log.header, mission, profile, mission_path, run_log, force)
    return with_profile_geometry(log, profile), planned_pose(profile), warnings


# The last run of a truth file.
def _truth(truth_path: Path) -> Truth:
    from uktool.export.messages import Truth
    from uktool.report.truth import select_run
    from uktool.world.truth import read_truth

    run, rows = select_run(read_truth(truth_path), None, str(truth_path))
    return Truth(str(truth_path), run, rows)


# The run log's provenance as MCAP metadata (strings).
def _provenance(log: RunLog) -> dict[str, str]:
    from uktool.report.html import provenance

    return {k: "" if v is None else str(v) for k, v in provenance(log).items()}
