"""`uktool track VIDEO` in order: read the floor and camera files, track every frame, find the
run's start, write the measured truth file. Nothing is written unless all of it succeeded."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from uktool import progress
from uktool.errors import InputError
from uktool.track.floor import read_camera, read_floor
from uktool.track.model import FramePose
from uktool.track.pipeline import led_onset, motion_onset, track_video, truth_rows, write_truth


@dataclass(frozen=True)
class TrackRequest:
    """What the command line asked for."""

    video: Path
    floor: Path
    out: Path
    camera: Path | None = None
    sync: str = "auto"  # "auto", "led" or "motion"
    period_us: int = 10_000


# Track, sync and write; the lines to print.
def track(req: TrackRequest) -> list[str]:
    floor = read_floor(req.floor)
    camera_path = req.camera or floor.camera_path
    camera = read_camera(camera_path) if camera_path else None
    if req.sync == "led" and floor.led_px is None:
        raise InputError(
            str(req.floor), "led", "--sync led needs the LED's region in the floor file"
        )
    tracked = track_video(
        req.video,
        floor,
        camera,
        lambda done, total: progress.report("tracking", done / total, f"frame {done} of {total}"),
    )
    method = (
        req.sync if req.sync != "auto" else ("led" if tracked.led_levels is not None else "motion")
    )
    source = str(req.video)
    if method == "led":
        assert tracked.led_levels is not None
        sync = led_onset(tracked.led_levels, tracked.fps, source)
    else:
        sync = motion_onset(tracked.poses, source)
    rows = truth_rows(tracked.poses, sync, req.period_us)
    if len(rows) < 2:
        raise InputError(
            source, "robot marker", "seen in fewer than two frames after the run's start"
        )
    notes = {
        "measured_by": f"uktool track {req.video.name}",
        "sync": sync.describe(),
        "camera": str(camera_path) if camera_path else "estimated from the floor markers",
    }
    write_truth(req.out, rows, notes)
    seen = sum(p.seen for p in tracked.poses)
    return [
        f"tracked {len(tracked.poses)} frames of {tracked.size_px[0]}x{tracked.size_px[1]} at "
        f"{tracked.fps:g} fps: the robot in {seen}, {gap_text(tracked.poses)}",
        sync.describe(),
        f"camera: {camera_path or 'estimated from the floor markers (no camera file)'}",
        f"wrote {req.out} ({len(rows)} rows from the run's start)",
    ]


# "no gaps" or "gaps: frames 12-15, 80" (frames without the robot marker).
def gap_text(poses: list[FramePose]) -> str:
    gaps: list[tuple[int, int]] = []
    for p in poses:
        if p.seen:
            continue
        if gaps and gaps[-1][1] == p.frame - 1:
            gaps[-1] = (gaps[-1][0], p.frame)
        else:
            gaps.append((p.frame, p.frame))
    if not gaps:
        return "no gaps"
    shown = ", ".join(f"{a}-{b}" if a != b else f"{a}" for a, b in gaps[:8])
    more = f" and {len(gaps) - 8} more" if len(gaps) > 8 else ""
    return f"gaps (robot not seen): frames {shown}{more}"
