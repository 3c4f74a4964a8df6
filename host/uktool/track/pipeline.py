"""`uktool track VIDEO`: every frame's robot pose, the run's start found in the video, and the
measured truth file (uktool.world.truth, MEASURED_COLUMNS) in the run's frame.

Time: a frame's instant is its index over the video's frame rate. The run starts when the status
LED (D13, lit while a table runs) comes on in its region of the image (`led` in the floor file);
without one, when the robot starts to move: its distance from the rest pose, v0 t + a t^2 / 2
from the start, is fitted (a parabola) between 3 and 40 mm and extrapolated to zero. The truth
rows are the frames from that instant on where the robot was seen, in the frame of its pose at
that instant (the run's start pose, the planned path's frame), with the tick nearest each
frame's instant.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uktool.errors import InputError
from uktool.track.model import Camera, Floor, FramePose
from uktool.world.truth import MeasuredTruthWriter, Pose, TruthRow

MOTION_FIT_MM = (3.0, 40.0)  # the displacement range the motion-onset fit uses
REST_FRAMES = 5  # frames averaged for the rest pose before the run


@dataclass(frozen=True)
class Sync:
    """How the video's clock was tied to the run's: method, the run's start in video time."""

    method: str  # "led" or "motion"
    onset_s: float
    onset_frame: int  # the first frame at or after the start

    def describe(self) -> str:
        """One line for the person."""
        how = "the status LED came on" if self.method == "led" else "the robot started to move"
        return f"run start at {self.onset_s:.3f} s of the video (frame {self.onset_frame}): {how}"


@dataclass(frozen=True)
class Tracked:
    """A video's frames as tracked: poses, LED levels (None without an LED region), frame rate."""

    poses: list[FramePose]
    led_levels: list[float] | None
    fps: float
    size_px: tuple[int, int]


# The frames of a video: (index, image); InputError when it cannot be read.
def frames(path: Path) -> tuple[Iterator[tuple[int, np.ndarray]], float, int, tuple[int, int]]:
    import cv2

    source = str(path)
    if not path.is_file():
        raise InputError(source, "file", "no such file")
    cap = cv2.VideoCapture(source)
    fps = cap.get(cv2.CAP_PROP_FPS) if cap.isOpened() else 0.0
    count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if cap.isOpened() else 0
    ok, first = cap.read() if cap.isOpened() else (False, None)
    if not ok or first is None or not fps or fps <= 0:
        cap.release()
        raise InputError(source, "video", "not a video this OpenCV can read (no frame decoded)")

    def iterate() -> Iterator[tuple[int, np.ndarray]]:
        index, image = 0, first
        while image is not None:
            yield index, image
            ok, image = cap.read()
            index += 1
            if not ok:
                break
        cap.release()

    return iterate(), float(fps), count, (first.shape[1], first.shape[0])


# Track every frame of `path`; progress(done, total) after each.
def track_video(
    path: Path,
    floor: Floor,
    camera: Camera | None,
    progress: Callable[[int, int], None] | None = None,
) -> Tracked:
    from uktool.track.detect import Tracker

    it, fps, count, size = frames(path)
    tracker = Tracker(floor, camera, size)
    poses: list[FramePose] = []
    levels: list[float] | None = [] if floor.led_px else None
    for index, image in it:
        poses.append(tracker.observe(image, index, index / fps))
        if levels is not None and floor.led_px:
            x, y, w, h = floor.led_px
            levels.append(float(image[y : y + h, x : x + w].mean()))
        if progress:
            progress(index + 1, max(count, index + 1))
    source = str(path)
    if not tracker.floor_seen:
        raise InputError(
            source, "floor markers", "none of the floor file's markers is in the video"
        )
    if not any(p.seen for p in poses):
        raise InputError(source, "robot marker", f"marker {floor.robot.id} is never seen")
    return Tracked(poses, levels, fps, size)


# When the LED came on: the first frame brighter than half-way between its dark and lit levels.
def led_onset(levels: list[float], fps: float, source: str) -> Sync:
    a = np.asarray(levels)
    if len(a) >= 3:  # a 3-frame median: one noisy or flickering frame is not the LED
        a = np.median(np.stack([a, np.r_[a[:1], a[:-1]], np.r_[a[1:], a[-1:]]]), axis=0)
    dark, lit = float(a.min()), float(a.max())
    if lit - dark < 20:
        raise InputError(
            source, "led", f"the LED region never lights up (levels {dark:.0f}..{lit:.0f})"
        )
    k = int(np.argmax(a > (dark + lit) / 2))
    return Sync("led", k / fps, k)


# When the robot started to move: the rest pose, then a t^2 fit of the first displacement.
def motion_onset(poses: list[FramePose], source: str) -> Sync:
    seen = [p for p in poses if p.seen]
    if len(seen) < REST_FRAMES + 3:
        raise InputError(source, "robot marker", "seen in too few frames to find the start")
    x0 = float(np.mean([p.x_m for p in seen[:REST_FRAMES]]))
    y0 = float(np.mean([p.y_m for p in seen[:REST_FRAMES]]))
    t = np.array([p.t_s for p in seen])
    d = np.hypot(np.array([p.x_m for p in seen]) - x0, np.array([p.y_m for p in seen]) - y0) * 1e3
    low, high = MOTION_FIT_MM
    moving = np.nonzero(d > high)[0]
    if not len(moving):
        raise InputError(source, "robot marker", f"the robot never moves {high:g} mm")
    end = int(moving[0])
    start = end
    while start > 0 and d[start - 1] > low:
        start -= 1
    if end - start < 3:
        k = int(np.nonzero(d > low)[0][0])
        return Sync("motion", float(t[k]), seen[k].frame)
    # from rest, d = v0 (t - t0) + a (t - t0)^2 / 2 (v0 = 0 after a ramp from rest, > 0 for a
    # table that starts at speed): the fitted parabola's root before the window is the start
    c2, c1, c0 = np.polyfit(t[start : end + 1], d[start : end + 1], 2)
    roots = [float(r.real) for r in np.roots([c2, c1, c0]) if abs(r.imag) < 1e-9]
    before = [r for r in roots if r <= t[start]]
    onset = max(before) if before else float(t[start])
    frame = next((p.frame for p in poses if p.t_s >= onset), poses[-1].frame)
    return Sync("motion", onset, frame)


# The pose at time t (linear between the seen frames around it), floor frame.
def pose_at(poses: list[FramePose], t_s: float) -> Pose:
    seen = [p for p in poses if p.seen]
    t = np.array([p.t_s for p in seen])
    heading = np.unwrap(np.array([p.heading_rad for p in seen], dtype=float))
    x = float(np.interp(t_s, t, np.array([p.x_m for p in seen], dtype=float)))
    y = float(np.interp(t_s, t, np.array([p.y_m for p in seen], dtype=float)))
    return Pose(x, y, float(np.interp(t_s, t, heading)))


# The measured truth rows of run `run` from `sync` on, in the run's start frame.
def truth_rows(poses: list[FramePose], sync: Sync, period_us: int, run: int = 1) -> list[TruthRow]:
    start = pose_at(poses, sync.onset_s)
    out = []
    for p in poses:
        if not p.seen or p.t_s < sync.onset_s:
            continue
        assert p.x_m is not None and p.y_m is not None and p.heading_rad is not None
        rel = Pose(p.x_m, p.y_m, p.heading_rad).relative_to(start)
        t = p.t_s - sync.onset_s
        heading = math.remainder(rel.heading_rad, 2 * math.pi)
        out.append(
            TruthRow(
                run,
                round(t / (period_us * 1e-6)),
                t,
                rel.x_m,
                rel.y_m,
                heading,
                math.nan,
                math.nan,
                p.quality_px if p.quality_px is not None else 0.0,
            )
        )
    return _unwrapped(out)


# Headings continuous from row to row (a lap is 2 pi, not a jump back to 0).
def _unwrapped(rows: list[TruthRow]) -> list[TruthRow]:
    if not rows:
        return rows
    headings = np.unwrap([r.heading_rad for r in rows])
    return [
        TruthRow(
            r.run,
            r.tick,
            r.t_s,
            r.x_m,
            r.y_m,
            float(h),
            r.slip_left_mps,
            r.slip_right_mps,
            r.quality_px,
        )
        for r, h in zip(rows, headings, strict=True)
    ]


# Write the measured truth file (through a temporary file and a rename).
def write_truth(path: Path, rows: list[TruthRow], notes: dict[str, str] | None = None) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = MeasuredTruthWriter(f, notes)
        for r in rows:
            w.write(r)
    tmp.replace(path)
