"""Camera trials: a run on the emulator's MuJoCo world filmed by a synthetic overhead camera,
tracked by `uktool track`, and the measured truth compared with the emulator's.

The robot flies the paper's circle on its nominal world (the Python emulator), standing still for
`rest_s` first; the clip shows it from a camera 2.6 m above a 2 m x 2 m floor tilted ~25°, its
LED lit from the run's start. The run's truth (the emulator's, per tick, in the run's frame) is
placed on the floor at START_ON_FLOOR to move the robot in the clip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uktool.track.model import Floor, FloorMarker, RobotMarker
from uktool.world.truth import TruthRow

START_ON_FLOOR = (1.0, 0.4, 0.0)  # where the run starts: x, y (m), heading (rad), floor frame
FLOOR = Floor(
    "4x4_50",
    tuple(
        FloorMarker(i, x, y)
        for i, (x, y) in enumerate([(0.1, 0.1), (1.9, 0.1), (1.9, 1.9), (0.1, 1.9)])
    ),
    0.15,
    RobotMarker(10, 0.10, 0.12, (-0.02, 0.0)),
)


@dataclass(frozen=True)
class Errors:
    """Measured against true truth at the measured rows' instants: position rms and max (m), heading
    max (rad), and how many rows were compared."""

    position_rms_m: float
    position_max_m: float
    heading_max_rad: float
    rows: int


# The floor file text of FLOOR (with the clip's LED region).
def floor_yaml(led_px: tuple[int, int, int, int] | None) -> str:
    at = "\n".join(f"    {m.id}: [{m.x_m}, {m.y_m}]" for m in FLOOR.markers)
    r = FLOOR.robot
    text = (
        f"dictionary: {FLOOR.dictionary}\nfloor_markers:\n"
        f"  size: {FLOOR.marker_size_m}\n  at:\n{at}\n"
        f"robot_marker: {{id: {r.id}, size: {r.size_m}, height: {r.height_m}, "
        f"offset: [{r.offset_m[0]}, {r.offset_m[1]}]}}\n"
    )
    if led_px:
        text += f"led: [{', '.join(str(v) for v in led_px)}]\n"
    return text


# A trajectory on the floor: at rest at the start for `rest_s`, then the run's truth.
def floor_trajectory(truth: list[TruthRow], rest_s: float):
    from uktool.track.synth import trajectory_from_truth

    moving = trajectory_from_truth(truth, START_ON_FLOOR)
    return lambda t: moving(max(0.0, t - rest_s))


# The true pose at each measured row's instant (the emulator's rows are per tick), run frame.
def errors(measured: list[TruthRow], truth: list[TruthRow]) -> Errors:
    t = np.array([r.t_s for r in truth])
    x, y = np.array([r.x_m for r in truth]), np.array([r.y_m for r in truth])
    h = np.unwrap(np.array([r.heading_rad for r in truth]))
    inside = [r for r in measured if t[0] <= r.t_s <= t[-1]]
    dx = np.array([r.x_m - np.interp(r.t_s, t, x) for r in inside])
    dy = np.array([r.y_m - np.interp(r.t_s, t, y) for r in inside])
    mh = np.unwrap(np.array([r.heading_rad for r in inside]))
    dh = np.array(
        [
            math.remainder(a - np.interp(r.t_s, t, h), 2 * math.pi)
            for a, r in zip(mh, inside, strict=True)
        ]
    )
    d = np.hypot(dx, dy)
    return Errors(
        float(np.sqrt(np.mean(d**2))), float(d.max()), float(np.abs(dh).max()), len(inside)
    )


# Fly `mission` on its nominal MuJoCo world on the Python emulator: the truth rows and the log.
def emulator_run(workdir: Path, mission: Path) -> tuple[list[TruthRow], Path]:
    from uktool.trial.flights import fly_world, world_file

    flight = fly_world(
        "python", world_file(workdir, "nominal", "mujoco", mission), mission, workdir, "cam"
    )
    return flight.truth, flight.log
