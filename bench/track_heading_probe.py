"""Tracked robot pose against the synthetic renderer's exact pose, frame by frame.

A 720p clip of the camera trial's floor (camera at (1.0, -0.2, 2.6) m looking at (1.0, 1.0, 0),
70° hfov) with the robot driving a 0.5 m-radius circle about (1.0, 0.9), and the robot standing
still at headings 0..330°. Prints the heading and position errors of `Tracker.observe` against
`Clip.poses`, and the robot marker's detected corners against their projection.

    .venv/bin/python bench/track_heading_probe.py [--size 0.08] [--full-every 5] [--fourcc MJPG]
"""

from __future__ import annotations

import argparse
import math
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from uktool.track import synth
from uktool.track.detect import Tracker
from uktool.track.model import RobotMarker
from uktool.track.pipeline import frames
from uktool.trial import camera as trial

PLACEMENT = synth.Placement((1.0, -0.2, 2.6), (1.0, 1.0, 0.0))


# The robot driving a 0.5 m-radius circle about (1.0, 0.9), counter-clockwise, 0.25 rad/s.
def circle(t: float) -> tuple[float, float, float]:
    return (1.0 + 0.5 * math.sin(0.25 * t), 0.9 - 0.5 * math.cos(0.25 * t), 0.25 * t)


# Track a clip; per seen frame: (heading error deg, position error mm, corner error px (4x2)).
def track(clip: synth.Clip, floor, camera, full_every: int):
    it, fps, _n, size = frames(clip.path)
    tracker = Tracker(floor, camera, size, full_every_frames=full_every)
    out = []
    for (i, img), (_t, x, y, h) in zip(it, clip.poses, strict=False):
        p = tracker.observe(img, i, i / fps)
        if not p.seen:
            continue
        dh = math.degrees(math.remainder(p.heading_rad - h, 2 * math.pi))
        dp = 1e3 * math.hypot(p.x_m - x, p.y_m - y)
        truth_px = synth.project(
            camera, PLACEMENT, synth.robot_marker_corners_m(floor.robot, (x, y, h))
        )
        found = tracker._last_robot_px
        out.append((dh, dp, found - truth_px if found is not None else None))
    return out


def summary(name: str, rows) -> None:
    dh = np.array([r[0] for r in rows])
    dp = np.array([r[1] for r in rows])
    corners = np.array([r[2] for r in rows if r[2] is not None])
    bias = corners.mean(axis=0)
    print(
        f"{name:14s} n={len(rows):3d} heading max {np.abs(dh).max():.2f} p90 "
        f"{np.percentile(np.abs(dh), 90):.2f} mean {dh.mean():+.2f} deg; pos rms "
        f"{np.sqrt(np.mean(dp**2)):.2f} max {dp.max():.2f} mm; corner err rms "
        f"{np.sqrt(np.mean(np.sum(corners**2, axis=2))):.2f} px, mean per corner "
        + " ".join(f"({b[0]:+.2f},{b[1]:+.2f})" for b in bias)
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=float, default=0.08, help="robot marker side, m")
    ap.add_argument("--full-every", type=int, default=5, help="full detection period, frames")
    ap.add_argument("--fourcc", default="MJPG")
    ap.add_argument("--seconds", type=float, default=8.0, help="length of the circle clip")
    ap.add_argument("--static", action="store_true", help="also the robot at rest, 12 headings")
    args = ap.parse_args()
    floor = replace(trial.FLOOR, robot=RobotMarker(10, args.size, 0.12, (-0.02, 0.0)))
    ext = "mkv" if args.fourcc == "FFV1" else "avi"
    clean = synth.Effects(blur_subframes=1, noise_sigma=0)
    cases = [
        ("clean", synth.camera_for(1280, 720, 70.0), clean),
        ("blur+noise", synth.camera_for(1280, 720, 70.0), synth.Effects(blur_subframes=3)),
        ("all+k1", synth.camera_for(1280, 720, 70.0, k1=-0.08), synth.Effects(blur_subframes=3)),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for name, camera, effects in cases:
            clip = synth.render_clip(
                Path(tmp) / f"{name}.{ext}",
                floor,
                camera,
                PLACEMENT,
                circle,
                args.seconds,
                30.0,
                effects=effects,
                seed=1,
                fourcc=args.fourcc,
            )
            summary(name, track(clip, floor, camera, args.full_every))
        if args.static:
            camera = synth.camera_for(1280, 720, 70.0)
            for deg in range(0, 360, 30):
                pose = (1.0, 0.9, math.radians(deg))
                clip = synth.render_clip(
                    Path(tmp) / f"static{deg}.{ext}",
                    floor,
                    camera,
                    PLACEMENT,
                    lambda _t, p=pose: p,
                    0.2,
                    30.0,
                    effects=clean,
                    fourcc=args.fourcc,
                )
                summary(f"static {deg:3d}", track(clip, floor, camera, args.full_every))


if __name__ == "__main__":
    main()
