#!/usr/bin/env python3
"""Draw docs/figures/umbmark.png: where to measure a UMBmark run, and what the ends look like.

Usage: umbmark_figure.py ROOT

The squares are the exact kinematics of uktool.calibrate.umbmark for a robot whose right wheel
is 0.6 % larger and left 0.4 % smaller than believed and whose track is 1.2 % wider (the ends of
docs/field-trial.md's example), drawn with the robot's believed and true paths.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path


# The true path of one run (x, y points), by small steps of the exact model.
def true_path(side_m: float, direction: str, nominal, true) -> tuple[list[float], list[float]]:
    from uktool.calibrate import umbmark as um

    xs, ys = [0.0], [0.0]
    pose = um.Pose(0.0, 0.0, 0.0)
    sign = 1.0 if direction == "ccw" else -1.0
    for _ in range(4):
        left, right = um.straight_angles_rad(side_m, nominal)
        for _step in range(50):
            pose = um._drive(pose, left / 50, right / 50, true)
            xs.append(pose.x_m)
            ys.append(pose.y_m)
        left, right = um.turn_angles_rad(sign * math.pi / 2, nominal)
        pose = um._drive(pose, left, right, true)
        xs.append(pose.x_m)
        ys.append(pose.y_m)
    return xs, ys


# Draw and save the figure.
def main(root: Path) -> int:
    sys.path.insert(0, str(root / "host"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uktool.calibrate.umbmark import Geometry

    nominal = Geometry(0.0325, 0.0325, 0.2)
    true = Geometry(0.0325 * 0.996, 0.0325 * 1.006, 0.2 * 1.012)
    fig, (ax, zoom) = plt.subplots(1, 2, figsize=(10, 5), gridspec_kw={"width_ratios": [3, 2]})
    for direction, colour in (("ccw", "tab:blue"), ("cw", "tab:red")):
        sign = 1 if direction == "ccw" else -1
        ax.plot([0, 1, 1, 0, 0], [0, 0, sign, sign, 0], ":", color="0.5", lw=1)
        xs, ys = true_path(1.0, direction, nominal, true)
        ax.plot(xs, ys, color=colour, lw=1.5, label=f"{direction}: true path")
        ax.plot(xs[-1], ys[-1], "o", color=colour)
        zoom.plot(1000 * xs[-1], 1000 * ys[-1], "o", color=colour, ms=8, label=f"{direction} end")
    ax.annotate("", xy=(0.35, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "lw": 2})
    ax.text(0.37, -0.08, "x: forward", fontsize=9)
    ax.annotate("", xy=(0, 0.35), xytext=(0, 0), arrowprops={"arrowstyle": "->", "lw": 2})
    ax.text(0.03, 0.36, "y: left", fontsize=9)
    ax.plot(0, 0, "k+", ms=14, mew=2)
    ax.text(-0.38, -0.4, "start mark under\nthe axle's centre", fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlim(-0.4, 1.3)
    ax.set_title("1 m squares both ways (dotted: what the robot believes)")
    ax.legend(fontsize=8, loc="center")
    ax.grid(alpha=0.3)
    zoom.plot(0, 0, "k+", ms=14, mew=2)
    zoom.set_xlabel("x [mm]")
    zoom.set_ylabel("y [mm]")
    zoom.set_title("the ends: measure x and y from the mark")
    zoom.set_aspect("equal")
    zoom.grid(alpha=0.3)
    zoom.legend(fontsize=8)
    fig.tight_layout()
    out = root / "docs" / "figures" / "umbmark.png"
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()))
