"""`uktool calibrate odometry` in order: check everything, drive (or read) the runs, fit, write.

Nothing is written and nothing is sent to the device before the mission, the options and the
robot file have been read and the three tables compiled; the robot file is written only after a
fit that holds together (uktool.calibrate.odometry refuses the rest).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from uktool.calibrate.odometry import (
    End,
    Plan,
    check_plan,
    check_units,
    end_from_truth,
    fit,
    fit_json,
    parse_typed,
    read_measurements,
    robot_document,
    summary_lines,
)
from uktool.calibrate.odometry_runs import compile_runs, drive, plan_for, write_tables
from uktool.device.ports import BAUD
from uktool.errors import InputError

TRUTH_WAIT_S = 5.0  # how long a run's truth may take to reach the file after the run ends


@dataclass(frozen=True)
class Request:
    """What the command line asked for."""

    mission_path: Path
    port: str | None
    out_path: Path
    side_m: float
    runs: int
    straight_m: float
    truth_path: Path | None = None
    measured_path: Path | None = None
    tables_dir: Path | None = None
    logs_dir: Path | None = None
    baud: int = BAUD


class FloorUi(Protocol):
    """The person at the floor marks."""

    def say(self, text: str) -> None: ...
    def ready(self, name: str, total: int, index: int) -> None: ...
    def typed_end(self, name: str, parse: Any) -> End: ...


# The whole calibration; returns the fit as JSON.
def calibrate_odometry(req: Request, ui: FloorUi) -> dict[str, Any]:
    from uktool.mission.load import load_mission

    if req.truth_path and req.measured_path:
        raise InputError("options", "--truth", "give --truth or --measured, not both")
    mission = load_mission(req.mission_path)
    plan = check_plan(plan_for(mission, req.side_m, req.runs, req.straight_m))
    existing = _existing_robot_file(req.out_path)
    for line in _override_warnings(req.mission_path, req.out_path):
        ui.say(line)
    # a measurements file is read before the tables are compiled: its mistakes are found at once
    measured = read_measurements(req.measured_path, plan) if req.measured_path else None
    runs = compile_runs(mission, str(req.mission_path), plan)
    if req.tables_dir:
        for path in write_tables(runs, req.tables_dir):
            ui.say(f"wrote {path}")
    if measured is not None:
        ends = measured
        source = str(req.measured_path)
    else:
        ends = _drive(req, runs, plan, ui)
        source = str(req.truth_path) if req.truth_path else "input"
    result = fit(plan, ends, source)
    from uktool.mission.robot import write_robot_file

    write_robot_file(req.out_path, robot_document(existing, plan, result))
    for line in (*summary_lines(plan, result), *(f"warning: {w}" for w in result.warnings)):
        ui.say(line)
    ui.say(f"effective geometry written to {req.out_path}")
    return fit_json(plan, result)


# Drive the runs on the device; the ends typed or read from the truth file.
def _drive(req: Request, runs: Any, plan: Plan, ui: FloorUi) -> dict[str, End]:
    from uktool.device.session import Device

    names = plan.names()
    seen = 0  # runs in the truth file, counted once the device (an emulator: the writer) is open

    def ready(name: str) -> None:
        ui.ready(name, len(names), names.index(name) + 1)

    def measure(name: str) -> End:
        nonlocal seen
        if req.truth_path is None:
            return ui.typed_end(name, lambda text: parse_typed(text, name, plan))
        seen += 1
        end = _wait_truth(req.truth_path, seen)
        ui.say(f"  {name}: ended at ({end.x_m * 1e3:+.1f}, {end.y_m * 1e3:+.1f}) mm (truth)")
        return end

    if req.logs_dir:
        req.logs_dir.mkdir(parents=True, exist_ok=True)
    with Device.open(req.port, baud=req.baud) as dev:
        seen = _truth_runs(req.truth_path) if req.truth_path else 0
        ends = drive(dev, runs, ready, measure, req.logs_dir)
    if req.truth_path is None:
        check_units(ends, "input")
    return ends


# How many runs a truth file holds (0 when it does not exist yet).
def _truth_runs(path: Path) -> int:
    from uktool.world.truth import read_truth, runs

    return len(runs(read_truth(path))) if path.is_file() and path.stat().st_size else 0


# The end of run `number` of a truth file once the file holds it (its writer flushes a run's
# last row when the run ends, a moment after the host hears of it).
def _wait_truth(path: Path, number: int) -> End:
    deadline = time.monotonic() + TRUTH_WAIT_S
    while _truth_runs(path) < number:
        if time.monotonic() > deadline:
            raise InputError(str(path), "run", f"run {number} never reached the truth file")
        time.sleep(0.05)
    return end_from_truth(path, _run_numbers(path)[number - 1])


# The run numbers of a truth file in order.
def _run_numbers(path: Path) -> list[int]:
    from uktool.world.truth import read_truth, runs

    return sorted(runs(read_truth(path)))


# The robot file to update: its document when it exists (checked as an include would read it).
def _existing_robot_file(path: Path) -> dict | None:
    if not path.exists():
        return None
    from uktool.mission.robot import read_robot_file
    from uktool.mission.source import read_yaml

    read_robot_file(path, str(path))
    doc = read_yaml(path, str(path))
    return doc if isinstance(doc, dict) else None


# Warnings when the mission sets the geometry itself (its values would override the include).
def _override_warnings(mission_path: Path, out_path: Path) -> list[str]:
    from uktool.mission.source import read_yaml

    data = read_yaml(mission_path, str(mission_path))
    robot = data.get("robot") if isinstance(data, dict) else None
    own = [k for k in ("wheel_radius", "track_width") if isinstance(robot, dict) and k in robot]
    return [
        f"note: {mission_path} sets robot.{k} itself, which overrides what an include of "
        f"{out_path.name} gives: remove it there for the calibrated value to apply"
        for k in own
    ]
