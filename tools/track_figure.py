#!/usr/bin/env python3
"""Draw docs/figures/track-frame.png (what a good frame for `uktool track` looks like) and
docs/figures/track-setup.png (where the camera, the floor markers and the robot's marker go).

Usage: track_figure.py ROOT

The frame is one of the synthetic camera of uktool.trial.camera (2.6 m up, tilted ~25°, 720p)
with the robot on the paper's circle and its detected markers outlined with their ids. The set-up
is that camera and floor from the side and from above, with the field of view drawn.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path


# Render, detect, annotate, save.
def main(root: Path) -> int:
    sys.path.insert(0, str(root / "host"))
    import cv2

    from uktool.track import synth
    from uktool.track.detect import Tracker
    from uktool.trial import camera as trial

    camera = synth.camera_for(1280, 720, 70.0, k1=-0.08)
    placement = synth.Placement((1.0, -0.2, 2.6), (1.0, 1.0, 0.0))

    def on_circle(t: float) -> tuple[float, float, float]:
        a = 0.25 * t
        return (1.0 + 0.5 * math.sin(a), 0.9 - 0.5 * math.cos(a), a)

    image = synth.render_frame(trial.FLOOR, camera, placement, on_circle, 5.0, led_on_s=1.0)
    pose = Tracker(trial.FLOOR, camera, (1280, 720)).observe(image, 0, 0.0)
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50))
    corners, ids, _ = detector.detectMarkers(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    cv2.aruco.drawDetectedMarkers(image, corners, ids)
    if pose.seen:
        heading = math.degrees(pose.heading_rad or 0.0)
        text = f"robot: x {pose.x_m:.3f} m, y {pose.y_m:.3f} m, heading {heading:.1f} deg"
        cv2.putText(image, text, (20, 40), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 0, 255), 2)
    out = root / "docs" / "figures" / "track-frame.png"
    cv2.imwrite(str(out), cv2.resize(image, (960, 540), interpolation=cv2.INTER_AREA))
    print(f"wrote {out}")
    setup(root, camera, placement)
    return 0


# The set-up figure: side view (camera height and tilt, field of view) and top view (floor markers,
# the path, the camera's footprint on the floor).
def setup(root: Path, camera, placement) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from uktool.trial import camera as trial

    cx, cy, cz = placement.position_m
    tx, ty, _ = placement.target_m
    tilt = math.degrees(math.atan2(math.hypot(tx - cx, ty - cy), cz))
    vfov = 2 * math.degrees(math.atan(camera.height_px / 2 / camera.fy_px))
    fig, (side, top) = plt.subplots(1, 2, figsize=(11, 4.6))
    side.plot([-0.3, 2.3], [0, 0], color="0.4", lw=3)
    side.plot(cy, cz, "ks", ms=10)
    for edge in (-vfov / 2, vfov / 2):
        a = math.radians(tilt + edge)
        side.plot([cy, cy + cz * math.tan(a)], [cz, 0], "k:", lw=1)
    side.annotate("", (ty, 0), (cy, cz), arrowprops={"arrowstyle": "->", "color": "tab:blue"})
    side.text(cy + 0.08, cz + 0.05, f"camera {cz:.1f} m up, tilted {tilt:.0f}°", fontsize=9)
    side.bar([0.35], [0.12], width=0.2, color="0.2")
    side.text(0.2, 0.18, "robot marker\n0.12 m up", fontsize=8)
    for m in trial.FLOOR.markers:
        side.plot([m.y_m - 0.075, m.y_m + 0.075], [0.005, 0.005], color="tab:green", lw=4)
    side.set_xlabel("floor y [m]")
    side.set_ylabel("height [m]")
    side.set_title("side view (looking along +x)")
    side.set_aspect("equal")
    side.set_xlim(-0.5, 2.6)
    side.grid(alpha=0.3)
    for m in trial.FLOOR.markers:
        s2 = trial.FLOOR.marker_size_m / 2
        top.add_patch(plt.Rectangle((m.x_m - s2, m.y_m - s2), 2 * s2, 2 * s2, color="tab:green"))
        top.text(m.x_m + 0.1, m.y_m, f"id {m.id}", fontsize=8)
    a = np.linspace(0, 2 * math.pi, 100)
    top.plot(1.0 + 0.5 * np.sin(a), 0.9 - 0.5 * np.cos(a), "tab:blue", label="the path")
    top.plot(1.0, 0.4, "k^", ms=9, label="start: the robot on its mark")
    w, h = camera.width_px, camera.height_px
    border = [(u, 0) for u in np.linspace(0, w, 20)] + [(w, v) for v in np.linspace(0, h, 12)]
    border += [(u, h) for u in np.linspace(w, 0, 20)] + [(0, v) for v in np.linspace(h, 0, 12)]
    ground = floor_points(camera, placement, np.array(border, float))
    top.plot(ground[:, 0], ground[:, 1], "k:", lw=1, label="what the camera sees")
    top.plot(cx, cy, "ks", ms=8, label="camera (above)")
    top.set_xlim(-0.6, 2.6)
    top.set_ylim(-0.4, 2.6)
    top.set_aspect("equal")
    top.set_xlabel("floor x [m]")
    top.set_ylabel("floor y [m]")
    top.set_title("from above: floor markers' top edges towards +y")
    top.legend(fontsize=7, loc="upper right")
    top.grid(alpha=0.3)
    fig.tight_layout()
    out = root / "docs" / "figures" / "track-setup.png"
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


# Image points (undistorted pixels) back onto the floor plane z = 0, m.
def floor_points(camera, placement, pixels):
    import numpy as np

    from uktool.track import synth

    r, t = synth.camera_pose(placement)
    k = synth.camera_matrix(camera)
    rays = (np.linalg.inv(k) @ np.c_[pixels, np.ones(len(pixels))].T).T @ r  # in the floor frame
    centre = -r.T @ np.ravel(t)
    scale = -centre[2] / rays[:, 2]
    return centre[:2] + rays[:, :2] * scale[:, None]


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()))
