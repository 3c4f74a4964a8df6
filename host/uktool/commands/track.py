"""`uktool track VIDEO --floor floor.yaml -o truth.csv`: where the real robot went, from an
overhead video; `uktool track calibrate-camera PHOTOS...`: the camera's lens, from board photos."""

from __future__ import annotations

from pathlib import Path

import click

VIDEO_HINT = "uktool track needs OpenCV: pip install 'uktool[video]' (opencv-python-headless)"


class _VideoGroup(click.Group):
    """A group whose first argument, when it is not a subcommand, is the video (`track VIDEO`)."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h"):
            args = ["video", *args]
        return super().parse_args(ctx, args)


# OpenCV, or a UsageError saying how to install it.
def _need_cv2() -> None:
    from uktool.errors import UsageError

    try:
        import cv2  # noqa: F401
    except ImportError:
        raise UsageError(VIDEO_HINT) from None


@click.group("track", cls=_VideoGroup)
def command() -> None:
    """Measure where the real robot went with a camera above the floor (markers from
    `uktool markers`); the truth file it writes goes to `uktool report --truth`."""


@command.command("video", hidden=True)
@click.argument("video", type=click.Path(dir_okay=False))
@click.option(
    "--floor",
    "floor_path",
    type=click.Path(exists=True, dir_okay=False),
    required=True,
    help="The floor file: markers, their positions, the robot's marker, the LED region.",
)
@click.option(
    "-o",
    "--out",
    "out_path",
    type=click.Path(dir_okay=False),
    required=True,
    help="The truth CSV to write (one row per frame the robot is seen in).",
)
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(exists=True, dir_okay=False),
    help="Camera file (calibrate-camera); default: the floor file's, else estimated.",
)
@click.option(
    "--sync",
    type=click.Choice(["auto", "led", "motion"]),
    default="auto",
    show_default=True,
    help="How the run's start is found: the status LED (needs `led` in the floor file) "
    "or the robot's first motion.",
)
@click.option(
    "--period-ms",
    type=click.FloatRange(0.1, 1000),
    default=10.0,
    show_default=True,
    help="The device's control period (the truth's ticks are the run log's).",
)
def video(
    video: str, floor_path: str, out_path: str, camera_path: str | None, sync: str, period_ms: float
) -> None:
    """Track the robot marker in VIDEO and write the measured truth file."""
    _need_cv2()
    from uktool.track.run import TrackRequest, track

    request = TrackRequest(
        Path(video),
        Path(floor_path),
        Path(out_path),
        Path(camera_path) if camera_path else None,
        sync,
        round(period_ms * 1000),
    )
    for line in track(request):
        click.echo(line)


@command.command("calibrate-camera")
@click.argument("photos", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False))
@click.option(
    "-o",
    "--out",
    "out_path",
    type=click.Path(dir_okay=False),
    default="camera.yaml",
    show_default=True,
)
@click.option("--dictionary", default="4x4_50", show_default=True)
@click.option("--squares", default="7x5", show_default=True, help="Board squares across x down.")
@click.option("--square-mm", type=float, default=30.0, show_default=True)
@click.option("--marker-mm", type=float, default=22.0, show_default=True)
def calibrate_camera_command(
    photos: tuple[str, ...],
    out_path: str,
    dictionary: str,
    squares: str,
    square_mm: float,
    marker_mm: float,
) -> None:
    """The camera's intrinsics and distortion from photos of the ChArUco board."""
    _need_cv2()
    from uktool.errors import UsageError
    from uktool.track.camera_cal import calibrate_camera
    from uktool.track.floor import write_camera

    try:
        across, down = (int(v) for v in squares.lower().split("x"))
    except ValueError:
        raise UsageError(f"--squares must be like 7x5, got {squares!r}") from None
    cal = calibrate_camera(
        [Path(p) for p in photos], dictionary, (across, down), square_mm / 1000, marker_mm / 1000
    )
    write_camera(
        Path(out_path),
        cal.camera,
        f"uktool track calibrate-camera: {cal.photos_used} photos, rms {cal.rms_px:.3f} px",
    )
    click.echo(
        f"camera: fx {cal.camera.fx_px:.1f} px, fy {cal.camera.fy_px:.1f} px, "
        f"k1 {cal.camera.distortion[0]:+.4f}; rms {cal.rms_px:.3f} px over "
        f"{cal.photos_used} photos; written to {out_path}"
    )
