"""Render speed of the synthetic overhead-camera clips (uktool.track.synth) at 720p and 1080p.

    .venv/bin/python bench/track_render.py [--seconds 3] [--blur 3]

Renders a clip of the robot driving a circle on the 2 m x 2 m floor, camera 2.5 m up and tilted,
with lens distortion, motion blur and noise, and prints for each size the one-off scene set-up,
the time per frame and the wall time of a 10 s clip at 30 fps.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from uktool.track import synth
from uktool.track.model import Floor, FloorMarker, RobotMarker

FLOOR = Floor(
    "4x4_50",
    (
        FloorMarker(0, 0.0, 0.0),
        FloorMarker(1, 2.0, 0.0),
        FloorMarker(2, 2.0, 2.0),
        FloorMarker(3, 0.0, 2.0),
    ),
    0.15,
    RobotMarker(7, 0.10, 0.12, (0.03, 0.0)),
)
PLACEMENT = synth.Placement((1.0, -0.6, 2.5), (1.0, 1.0, 0.0))


# A circle of 0.5 m about the floor's centre at 0.25 m/s.
def circle(t_s: float) -> tuple[float, float, float]:
    a = 0.5 * t_s
    return (1.0 + 0.5 * math.cos(a), 1.0 + 0.5 * math.sin(a), a + math.pi / 2)


# Time one clip of `seconds` at `size`: (set-up s, s per frame, frames).
def bench(size: tuple[int, int], seconds: float, blur: int, tmp: Path) -> tuple[float, float, int]:
    camera = synth.camera_for(*size, 70.0, k1=-0.12, k2=0.02)
    effects = synth.Effects(blur_subframes=blur, occlusions=((1.0, 1.3),))
    t0 = time.perf_counter()
    synth.render_frame(FLOOR, camera, PLACEMENT, circle, 0.0, 0.5, effects)
    setup_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    clip = synth.render_clip(
        tmp / "c.avi", FLOOR, camera, PLACEMENT, circle, seconds, 30.0, 0.5, effects, seed=1
    )
    return setup_s, (time.perf_counter() - t0) / clip.frames, clip.frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--blur", type=int, default=3, help="sub-frames per exposure")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for size in ((1280, 720), (1920, 1080)):
            setup_s, frame_s, frames = bench(size, args.seconds, args.blur, Path(tmp))
            print(
                f"{size[0]}x{size[1]}: set-up {setup_s:.2f} s, {1e3 * frame_s:.1f} ms/frame "
                f"({frames} frames, blur {args.blur}), a 10 s 30 fps clip {300 * frame_s:.1f} s"
            )


if __name__ == "__main__":
    main()
