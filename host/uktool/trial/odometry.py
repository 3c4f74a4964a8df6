"""Odometry calibration trials: a robot whose true geometry is off, calibrated from the truth of
its UMBmark runs, then flown round the circle and the figure-eight before and after.

The robot is examples/circle.yaml's, the paper's (its geometry in a robot file both missions
include, so the figure-eight flies the same robot: examples/figure-eight.yaml with that robot's
radius and track).
A case scales the true left and right radii and the track and sets the motor gains; the world
files put that true robot under the emulator.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uktool.source_tree import examples_dir

ROBOT_KEYS_MOVED = ("wheel_radius", "track_width", "counts_per_rev")


@dataclass(frozen=True)
class Case:
    """True geometry as factors of the nominal one, and the motors' gain factors."""

    name: str
    left: float = 1.0
    right: float = 1.0
    track: float = 1.0
    gain_left: float = 1.0
    gain_right: float = 1.0


# The cases of the requirement (issue: right +2 %; left -1.5 % and right +1 %; track +3 %; track
# -2.5 % and right +1 %), each also with the motors 20 % apart.
CASES = tuple(
    Case(f"{base.name}{suffix}", base.left, base.right, base.track, *gains)
    for base in (
        Case("right+2%", right=1.02),
        Case("left-1.5%,right+1%", left=0.985, right=1.01),
        Case("track+3%", track=1.03),
        Case("track-2.5%,right+1%", right=1.01, track=0.975),
    )
    for suffix, gains in (("", (1.0, 1.0)), (",gains+-20%", (1.2, 0.8)))
)


@dataclass(frozen=True)
class Missions:
    """The trial's files: the robot file both missions include and the missions themselves."""

    robot: Path
    circle: Path
    eight: Path
    nominal: dict[str, float]  # wheel_radius, track_width, counts_per_rev of the circle robot


# Write the robot file with the nominal geometry and the two missions including it into `workdir`.
def write_missions(workdir: Path) -> Missions:
    examples = examples_dir()
    circle_text = (examples / "circle.yaml").read_text()
    nominal = {k: float(_robot_value(circle_text, k)) for k in ROBOT_KEYS_MOVED}
    robot = workdir / "robot.yaml"
    robot.write_text(
        "robot:\n"
        f"  wheel_radius: {nominal['wheel_radius']}\n"
        f"  track_width: {nominal['track_width']}\n"
        f"  counts_per_rev: {int(nominal['counts_per_rev'])}\n"
    )
    eight_text = (examples / "figure-eight.yaml").read_text()
    circle = workdir / "circle.yaml"
    circle.write_text(_including(circle_text, robot.name))
    eight = workdir / "figure-eight.yaml"
    eight.write_text(_including(eight_text, robot.name))
    return Missions(robot, circle, eight, nominal)


# A robot-section value of a mission's text.
def _robot_value(text: str, key: str) -> str:
    found = re.search(rf"^  {key}:\s*([0-9.e+-]+)", text, re.M)
    if not found:
        raise ValueError(f"no robot.{key} in the mission")
    return found.group(1)


# The mission's text without its own geometry, including `robot_file` instead.
def _including(text: str, robot_file: str) -> str:
    lines = [
        line
        for line in text.splitlines()
        if not any(line.startswith(f"  {k}:") for k in ROBOT_KEYS_MOVED)
    ]
    return f"include: {robot_file}\n" + "\n".join(lines) + "\n"


# The world of `case` under `mission`: the true radii and track, the motors' gains.
def write_world(workdir: Path, case: Case, mission: Path, nominal: dict[str, float]) -> Path:
    r, b = nominal["wheel_radius"], nominal["track_width"]
    path = workdir / f"world-{mission.stem}.yaml"
    path.write_text(
        "physics: mujoco\n"
        f"mission: {mission}\n"
        f"wheel_radius: {{left: {r * case.left:.9g}, right: {r * case.right:.9g}}}\n"
        f"track_width: {b * case.track:.9g}\n"
        f"motor_gain: {{left: {case.gain_left}, right: {case.gain_right}}}\n"
    )
    return path


# Calibrate the trial's robot on `case` from the truth of its runs; the fit as JSON.
def calibrate(
    target: str, case: Case, m: Missions, workdir: Path, side_m: float, runs: int, straight_m: float
) -> dict[str, Any]:
    from uktool.calibrate.procedure_odometry import Request, calibrate_odometry

    world = write_world(workdir, case, m.circle, m.nominal)
    truth = workdir / "truth-calibration.csv"
    from uktool.trial.flights import start_robot

    url, robot = start_robot(target, world, truth, workdir, "cal")
    try:
        request = Request(m.circle, url, m.robot, side_m, runs, straight_m, truth_path=truth)
        return calibrate_odometry(request, _Quiet())
    finally:
        if robot is not None:
            robot.stop()


class _Quiet:
    """A floor UI that says nothing and never waits (the ends come from the truth file)."""

    def say(self, text: str) -> None:
        pass

    def ready(self, name: str, total: int, index: int) -> None:
        pass

    def typed_end(self, name: str, parse: Any) -> Any:
        raise AssertionError("a trial reads its ends from the truth file")


# Fly `mission` on `case`'s world with the robot file as it is: the report's truth numbers.
def fly(target: str, case: Case, mission: Path, m: Missions, workdir: Path, name: str) -> dict:
    from uktool.trial.flights import fly_world, prepared, report_numbers

    prepared.cache_clear()  # the robot file may have changed since the mission was compiled
    world = write_world(workdir, case, mission, m.nominal)
    flight = fly_world(target, world, mission, workdir, name)
    return report_numbers(flight, mission)["truth"]
