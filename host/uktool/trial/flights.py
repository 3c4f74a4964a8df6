"""Missions flown on a world, on either emulated robot, in this process, and the truth they leave.

What `uktool upload` + `uktool run --log` do, with the emulator started here on a world file:
the benches and the tests of the truth world and of odometry calibration fly through this.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uktool.errors import InputError
from uktool.report.analysis import Pose, path_distance
from uktool.world.truth import TruthRow, read_truth, runs

TARGETS = ("python", "avr")


@dataclass(frozen=True)
class Flight:
    """One mission flown once: its true poses (one row per control tick), the run log and the
    truth CSV, and the simavr harness's stats (None on the Python emulator)."""

    truth: list[TruthRow]
    log: Path
    truth_path: Path
    stats: dict | None


# A world file in `workdir`: `physics` on `mission`'s robot plus extra YAML lines.
def world_file(workdir: Path, name: str, physics: str, mission: Path, *extra: str) -> Path:
    path = workdir / f"{name}.yaml"
    path.write_text("\n".join([f"physics: {physics}", f"mission: {mission}", *extra]) + "\n")
    return path


# A mission compiled once per process (planning and compiling are the slow part of a flight on
# the Python emulator).
@functools.cache
def prepared(mission: Path) -> Any:
    from uktool.device.upload import prepare_table

    return prepare_table(mission)


# Upload and run `mission` on `url`, as `uktool upload` and `uktool run --log` do; the log's path.
def fly(url: str, mission: Path, workdir: Path, name: str) -> Path:
    from uktool.device.run import run_header, run_table
    from uktool.device.session import Device
    from uktool.device.upload import apply_params

    table = prepared(mission)
    log = workdir / f"run-{name}.csv"
    with Device.open(url) as dev:
        apply_params(dev, table.device_params)
        up = dev.upload(table.data)
        outcome = run_table(dev, run_header(dev, up.crc32, table, str(mission)), log)
    if outcome.outcome != "completed":
        raise RuntimeError(f"{mission}: the run on {url} ended {outcome.outcome}")
    return log


# Why the simavr robot cannot fly a MuJoCo world here, or None when it can.
def avr_unavailable() -> str | None:
    from uktool.sim.avr import build, mujoco_missing, unavailable

    why = unavailable()
    if why:
        return why
    build()
    return mujoco_missing()


# A started emulated robot of `target` on `world` writing truth to `truth`: its port URL and the
# simavr robot to stop afterwards (None on the Python emulator, which lives in the port).
def start_robot(
    target: str, world: Path, truth: Path, workdir: Path, name: str, *extra_args: str
) -> tuple[str, Any]:
    if target not in TARGETS:
        raise InputError("target", "target", f"must be one of {', '.join(TARGETS)}, got {target}")
    if target == "python":
        state = workdir / f"emu-{name}.json"
        return f"emu://{name}?realtime=0&state={state}&world={world}&truth={truth}", None
    from uktool.sim.avr import AvrRobot, default_firmware

    why = avr_unavailable()
    if why:
        raise RuntimeError(f"avr target: {why}")
    elf = default_firmware()
    assert elf is not None
    robot = AvrRobot(
        elf,
        eeprom_path=workdir / f"eeprom-{name}.bin",
        world=world,
        world_truth_path=truth,
        extra_args=extra_args,
    )
    robot.start()
    return robot.url, robot


# Fly `mission` on a robot of `target` standing on `world`: the truth of its (only) run.
def fly_world(
    target: str, world: Path, mission: Path, workdir: Path, name: str, *extra_args: str
) -> Flight:
    truth = workdir / f"truth-{name}.csv"
    url, robot = start_robot(target, world, truth, workdir, name, *extra_args)
    try:
        log = fly(url, mission, workdir, name)
    finally:
        if robot is not None:
            robot.stop()
    stats = robot.stats() if robot is not None else None
    return Flight(runs(read_truth(truth))[1], log, truth, stats)


# The largest distance from a point of one true path to the other path (polyline), m: the
# report's path_distance, both ways.
def path_difference_m(a: list[TruthRow], b: list[TruthRow]) -> float:
    pa, pb = poses(a), poses(b)
    return float(max(path_distance(pa, pb).max(), path_distance(pb, pa).max()))


# Truth rows as the report's Pose arrays.
def poses(rows: list[TruthRow]) -> Pose:
    return Pose(
        *(np.array([getattr(r, f) for r in rows]) for f in ("t_s", "x_m", "y_m", "heading_rad"))
    )


# When the true pose first crosses the start gate (x = 0, forward, near y = 0, heading within
# 30 degrees of the start's) after `after_s`; interpolated, s. None if it never does.
def gate_time_s(rows: list[TruthRow], after_s: float) -> float | None:
    for r0, r1 in itertools.pairwise(rows):
        if r1.t_s <= after_s or not (r0.x_m < 0.0 <= r1.x_m) or abs(r1.y_m) > 0.05:
            continue
        turn = math.remainder(r1.heading_rad, 2 * math.pi)
        if abs(turn) < math.radians(30):
            f = -r0.x_m / (r1.x_m - r0.x_m)
            return r0.t_s + f * (r1.t_s - r0.t_s)
    return None


# `uktool report LOG --mission M --truth TRUTH --json` of a flight: the field report's numbers.
def report_numbers(flight: Flight, mission: Path) -> dict:
    from uktool.device.runlog import read_runlog
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan
    from uktool.report.html import build_field_report, field_json
    from uktool.report.truth import TruthInput

    truth = TruthInput(str(flight.truth_path), read_truth(flight.truth_path), None, None)
    fr = build_field_report(
        read_runlog(flight.log), plan(load_mission(mission)), str(mission), mission.stem, truth
    )
    return field_json(fr)
