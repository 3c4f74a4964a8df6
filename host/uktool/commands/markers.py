"""`uktool markers --out markers.pdf`: the markers to print for `uktool track`."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("markers")
@click.option(
    "-o",
    "--out",
    "out_path",
    type=click.Path(dir_okay=False),
    default="markers.pdf",
    show_default=True,
    help="A PDF (a page per marker) or .png / .svg (a file per marker).",
)
@click.option("--dictionary", default="4x4_50", show_default=True)
@click.option("--robot-id", type=click.IntRange(0, 49), default=10, show_default=True)
@click.option(
    "--robot-mm",
    type=click.FloatRange(20, 200),
    default=100.0,
    show_default=True,
    help="Side of the robot's marker (its black square).",
)
@click.option("--floor-ids", default="0,1,2,3", show_default=True)
@click.option("--floor-mm", type=click.FloatRange(40, 190), default=150.0, show_default=True)
@click.option(
    "--charuco", is_flag=True, help="Add the ChArUco board for calibrate-camera (7x5, 30 mm)."
)
def command(
    out_path: str,
    dictionary: str,
    robot_id: int,
    robot_mm: float,
    floor_ids: str,
    floor_mm: float,
    charuco: bool,
) -> None:
    """Print the robot marker, the floor markers (and the camera board) at their true sizes."""
    from uktool.commands.track import _need_cv2
    from uktool.errors import UsageError
    from uktool.track.model import DICTIONARIES
    from uktool.track.sheets import charuco_sheet, marker_sheet, write_sheets

    _need_cv2()
    if dictionary not in DICTIONARIES:
        raise UsageError(
            f"--dictionary must be one of {', '.join(DICTIONARIES)}, got {dictionary!r}"
        )
    try:
        ids = [int(v) for v in floor_ids.split(",")]
    except ValueError:
        raise UsageError(f"--floor-ids must be numbers like 0,1,2,3, got {floor_ids!r}") from None
    if robot_id in ids:
        raise UsageError(f"--robot-id {robot_id} is also a floor marker's id")
    sheets = [marker_sheet(dictionary, robot_id, robot_mm, "robot marker (top edge to the front)")]
    sheets += [
        marker_sheet(dictionary, i, floor_mm, "floor marker (top edge towards +y)") for i in ids
    ]
    if charuco:
        sheets.append(charuco_sheet(dictionary, (7, 5), 30.0, 22.0))
    for path in write_sheets(sheets, Path(out_path)):
        click.echo(f"wrote {path}")
