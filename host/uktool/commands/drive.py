"""`uktool drive`: keyboard teleop in the terminal, the robot stopped however it ends."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import click

from uktool.commands._device_opts import device_options


@click.command("drive")
@device_options
@click.option(
    "--robot",
    "robot_path",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Robot file (`uktool calibrate --out`) or mission whose robot gives the wheel radii, "
    "track and counts per revolution; default: radius 0.0325 m, track 0.2 m and the device's "
    "counts_per_rev.",
)
@click.option(
    "--top-speed",
    "top_speed_mps",
    type=click.FloatRange(min=0, min_open=True, max=2.0),
    help="Forward speed of speed level 9, m/s (level n drives at n/9 of it; default 0.3, "
    "or the robot's max_wheel_speed if lower).",
)
@click.option(
    "--hold-ms",
    type=click.IntRange(200, 2000),
    default=300,
    show_default=True,
    help="How long each DRIVE holds on the device: if this program stops refreshing it (20 Hz), "
    "the device stops the wheels by itself after this long.",
)
def command(
    port: str | None,
    baud: int,
    robot_path: Path | None,
    top_speed_mps: float | None,
    hold_ms: int,
) -> None:
    """Drive the robot with the keyboard: arrows or WASD while held (released: STOP within
    0.4 s), 1-9 or +/- for the speed, space to stop, q or Ctrl-C to quit, Ctrl-Z to stop and
    suspend. DRIVE is streamed at 20 Hz with a 300 ms hold, so the device stops by itself if
    this program dies. Leaving in any way sends STOP and restores the terminal."""
    from uktool.teleop.main import DriveRequest, drive
    from uktool.teleop.terminal import Leave

    request = DriveRequest(port, baud, robot_path, top_speed_mps, hold_ms)
    try:
        line = drive(request, sys.stdin.fileno(), sys.stdout)
    except Leave as exc:
        with contextlib.suppress(OSError):  # after SIGHUP the terminal is gone
            click.echo(
                f"uktool: {exc} received: the robot was stopped (state {exc.state})", err=True
            )
        sys.exit(128 + exc.signum)
    with contextlib.suppress(OSError):
        click.echo(line)
