"""`uktool compile MISSION.yaml -o out.ukt`: plan a mission and compile it into a checked table."""

from __future__ import annotations

import json

import click


@click.command("compile")
@click.argument("mission", type=click.Path(dir_okay=False))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(dir_okay=False),
    help="The .ukt table to write (atomically, only when every check passes).",
)
@click.option(
    "--tolerance-mm-s",
    "tolerance_mmps",
    type=click.FloatRange(min=0, min_open=True),
    help="Wheel surface-speed tolerance in mm/s (default: the mission's table.tolerance, "
    "which is in m/s: 0.001 = 1 mm/s).",
)
@click.option(
    "--capacity",
    "capacity_bytes",
    type=click.IntRange(min=20),  # format.MIN_TABLE_BYTES (not imported: it loads numpy)
    help="Refuse a table larger than this many bytes (the device's capacity), naming the "
    "least loosening of tolerance and travel window that fits. Without it, a table over an "
    "Uno's 846 bytes is written with a warning.",
)
@click.option(
    "--travel-window",
    "travel_window_counts",
    type=click.FloatRange(min=1.0),
    default=1.0,
    show_default=True,
    help="Largest travel error in encoder counts allowed inside a segment (segment "
    "ends are always within 1 count); a larger window gives smaller tables.",
)
@click.option(
    "--streams",
    type=click.Choice(["auto", "wheels", "channels"]),
    default="auto",
    show_default=True,
    help="What the table's two segment streams hold: the wheels, or the mean and "
    "half-difference channels (about half the bytes at a steady speed); auto fits both on the "
    "run's first 30 s and keeps the smaller.",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def command(
    mission: str,
    output: str,
    tolerance_mmps: float | None,
    capacity_bytes: int | None,
    travel_window_counts: float,
    streams: str,
    as_json: bool,
) -> None:
    """Plan MISSION, compile its wheel rates into a trajectory table and write it to OUTPUT."""
    from uktool.mission.load import load_mission
    from uktool.planning.planner import PlanStream
    from uktool.trajectory.compiler import (
        CompileOptions,
        compile_travel,
        over_uno_warning,
        period_us_for,
    )
    from uktool.trajectory.files import write_atomic
    from uktool.trajectory.summary import compile_summary, format_summary
    from uktool.trajectory.travel import planned_travel

    m = load_mission(mission)
    tolerance_mps = tolerance_mmps / 1000 if tolerance_mmps else m.table.tolerance_mps
    options = CompileOptions(
        period_us=period_us_for(m.control.rate_hz, m.source),
        tolerance_mps=tolerance_mps,
        capacity_bytes=capacity_bytes,
        travel_window_counts=travel_window_counts,
        source=m.source,
        channels={"auto": None, "wheels": False, "channels": True}[streams],
    )
    # the plan streamed into each wheel's travel at the ticks: memory independent of its length
    travel = planned_travel(PlanStream(m), options.period_us * 1e-6)
    result = compile_travel(travel, options)
    path = write_atomic(output, result.data)
    warning = None if capacity_bytes else over_uno_warning(result, travel, options.period_us)
    if warning:
        click.echo(f"uktool: warning: {m.source}: {warning}", err=True)
    summary = compile_summary(result, tolerance_mps)
    summary["output"] = str(path)
    if as_json:
        click.echo(json.dumps(summary))
        return
    click.echo(format_summary(summary))
    click.echo(f"wrote {path}")
