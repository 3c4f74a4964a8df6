"""Missions flown on a world, on either target, and the truth they leave (helpers for tests)."""

from __future__ import annotations

import functools
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uktool.report.analysis import Pose, path_distance
from uktool.world.truth import TruthRow, read_truth, runs

ROOT = Path(__file__).resolve().parents[2]


# A world file in `workdir`: `physics` on `mission`'s robot plus extra YAML lines.
def world_file(workdir: Path, name: str, physics: str, mission: Path, *extra: str) -> Path:
    path = workdir / f"{name}.yaml"
    path.write_text("\n".join([f"physics: {physics}", f"mission: {mission}", *extra]) + "\n")
    return path


# A mission compiled once per test session (planning and compiling are the slow part of a
# flight on the Python emulator).
@functools.cache
def prepared(mission: Path) -> Any:
    from uktool.device.upload import prepare_table

    return prepare_table(mission)


# Upload and run `mission` on `url` in this process, as `uktool upload` and `uktool run --log`
# do; returns the run log's path.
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
    assert outcome.outcome == "completed", outcome
    return log


# Fly `mission` on a robot of `target` on `world`: the truth rows of its (only) run, and the run
# log; the truth CSV is workdir/truth-NAME.csv.
def fly_world(
    target: str, world: Path, mission: Path, workdir: Path, name: str
) -> tuple[list[TruthRow], Path]:
    truth = workdir / f"truth-{name}.csv"
    if target == "python":
        state = workdir / f"emu-{name}.json"
        url = f"emu://{name}?realtime=0&state={state}&world={world}&truth={truth}"
        log = fly(url, mission, workdir, name)
    else:
        from tests.conftest import avr_unavailable
        from uktool.sim.avr import AvrRobot, build, default_firmware, mujoco_missing

        why = avr_unavailable()
        if why:
            pytest.skip(f"avr target: {why}")
        build()
        why = mujoco_missing()
        if why:
            pytest.skip(why)
        robot = AvrRobot(
            default_firmware(),
            eeprom_path=workdir / f"eeprom-{name}.bin",
            world=world,
            world_truth_path=truth,
        )
        with robot:
            log = fly(robot.url, mission, workdir, name)
    return runs(read_truth(truth))[1], log


# Fly `mission` on a Python robot on `world` (fly_world).
def fly_python(world: Path, mission: Path, workdir: Path, name: str) -> tuple[list[TruthRow], Path]:
    return fly_world("python", world, mission, workdir, name)


# The largest distance from a point of one true path to the other path (polyline), m: the
# report's path_distance, both ways.
def path_difference_m(a: list[TruthRow], b: list[TruthRow]) -> float:
    pa, pb = _poses(a), _poses(b)
    return float(max(path_distance(pa, pb).max(), path_distance(pb, pa).max()))


# Truth rows as the report's Pose arrays.
def _poses(rows: list[TruthRow]) -> Pose:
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
