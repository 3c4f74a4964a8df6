"""Per-frame time of the tracker's `observe` at 720p and 1080p, on frames rendered here.

    .venv/bin/python bench/track_detect.py [--frames N]

A robot drives a diagonal across the 2 m floor of the detection tests' scene (camera 2.5 m up,
tilted 20 degrees). Each size is timed on clean frames and on cluttered ones (a low-contrast
blotchy floor plus dark shapes along both sides of the image, where the floor is not, to give
the detector many candidate contours), with full-image detection every frame and with the
default (full every FLOOR_EVERY_FRAMES frames, the robot's region in between). Rendering is not
timed. Requirement: the whole tracker at >= 30 fps at 720p, i.e. observe well under 33 ms.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "host"))

import cv2  # noqa: E402
from tests.track.test_detect import make_scene, render  # noqa: E402

from uktool.track import detect  # noqa: E402


# Low-contrast blotches over the whole frame and dark shapes along its sides.
def clutter(image: np.ndarray, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    h, w = image.shape
    blotches = cv2.resize(rng.normal(0, 25, (h // 16, w // 16)), (w, h), cv2.INTER_CUBIC)
    out = np.clip(image + blotches, 0, 255).astype(np.uint8)
    for _ in range(60):
        x = int(rng.choice([rng.uniform(0, 0.2 * w), rng.uniform(0.8 * w, w)]))
        y, size = int(rng.uniform(0, h)), int(rng.uniform(5, 60))
        shade = int(rng.uniform(0, 80))
        if rng.random() < 0.5:
            cv2.rectangle(out, (x, y), (x + size, y + size // 2), shade, -1)
        else:
            cv2.line(out, (x, y), (x + size, y + size), shade, 2)
    return out


# Frames of a robot driving a diagonal (its pose changes every frame).
def drive(size: tuple[int, int], n: int, cluttered: bool) -> tuple[object, list[np.ndarray]]:
    scene = make_scene(size=size)
    images = []
    for i in range(n):
        pose = (0.4 + 1.2 * i / n, 0.5 + 1.0 * i / n, math.degrees(0.05 * i))
        image = render(scene, pose, seed=i)
        images.append(clutter(image, i) if cluttered else image)
    return scene, images


# Mean and worst observe() time (ms) and how many frames saw the robot.
def time_observe(scene, images: list[np.ndarray], full_every: int) -> tuple[float, float, int]:
    tracker = detect.Tracker(scene.floor, scene.camera, scene.size, full_every_frames=full_every)
    times, seen = [], 0
    for i, image in enumerate(images):
        start = time.perf_counter()
        pose = tracker.observe(image, i, i / 30)
        times.append(time.perf_counter() - start)
        seen += pose.seen
    return 1000 * float(np.mean(times)), 1000 * max(times), seen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    args = parser.parse_args()
    print(f"cv2 {cv2.__version__}, {cv2.getNumThreads()} threads, {args.frames} frames per row")
    for size in ((1280, 720), (1920, 1080)):
        for cluttered in (False, True):
            scene, images = drive(size, args.frames, cluttered)
            for full_every in (1, detect.FLOOR_EVERY_FRAMES):
                mean_ms, worst_ms, seen = time_observe(scene, images, full_every)
                print(
                    f"{size[0]}x{size[1]} {'cluttered' if cluttered else 'clean    '} "
                    f"full every {full_every}: {mean_ms:5.1f} ms mean, {worst_ms:5.1f} ms worst "
                    f"({1000 / mean_ms:5.0f} fps), robot seen {seen}/{len(images)}"
                )


if __name__ == "__main__":
    main()
