#!/usr/bin/env python3
"""Draw docs/figures/track-frame.png: what a good frame for `uktool track` looks like.

Usage: track_figure.py ROOT

One frame of the synthetic camera of uktool.trial.camera (2.6 m up, tilted ~25°, 720p) with the
robot on the paper's circle, its detected markers outlined (ids, the floor markers' corners and
the robot's pose as an arrow).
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
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()))
