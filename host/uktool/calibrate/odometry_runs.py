"""Drive the UMBmark runs of `uktool calibrate odometry` on a device and collect their ends.

Each run is compiled from the mission (its robot, with the geometry it has now, its controller
and table settings) with a square or straight profile instead of the planned path, uploaded when
the device does not hold it already, and run to the end. Its end position then comes from
`measure(name)`: a person typing it, or the truth file the emulator or camera writes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from uktool.calibrate.odometry import End, Plan, kind_of
from uktool.calibrate.umbmark import Geometry
from uktool.device.session import Device
from uktool.device.upload import PreparedTable
from uktool.errors import DeviceError
from uktool.mission.model import Mission
from uktool.trajectory.square import Motion, RunGeometry, square_profile, straight_profile


@dataclass(frozen=True)
class Runs:
    """The compiled tables of one calibration: one per kind (cw, ccw, straight)."""

    plan: Plan
    tables: dict[str, PreparedTable]


# The plan of a mission's robot as it is now.
def plan_for(mission: Mission, side_m: float, runs: int, straight_m: float) -> Plan:
    r = mission.robot
    geometry = Geometry(r.wheel_radius_left_m, r.wheel_radius_right_m, r.track_width_m)
    return Plan(side_m, runs, straight_m, geometry)


# The speeds of the runs: slow (UMBmark runs at walking pace to keep the wheels from slipping),
# within half the robot's limits.
def motion_for(mission: Mission) -> Motion:
    r = mission.robot
    speed = min(0.2, r.max_wheel_speed_mps / 2)
    accel = min(0.25, r.max_wheel_accel_mps2 / 2)
    return Motion(speed, accel, speed / 2, accel)


# Compile the three tables of a plan from `mission` (InputError when one cannot be built).
def compile_runs(mission: Mission, path: str, plan: Plan) -> Runs:
    from uktool.device.upload import prepare_mission

    g = plan.geometry
    run_geometry = RunGeometry(
        g.wheel_radius_left_m, g.wheel_radius_right_m, g.track_width_m, mission.robot.counts_per_rev
    )
    motion = motion_for(mission)
    profiles = {
        "cw": square_profile(plan.side_m, "cw", run_geometry, motion),
        "ccw": square_profile(plan.side_m, "ccw", run_geometry, motion),
        "straight": straight_profile(plan.straight_m, run_geometry, motion),
    }
    tables = {k: prepare_mission(mission, path, p) for k, p in profiles.items()}
    return Runs(plan, tables)


# Write each kind's table as DIR/KIND.ukt (to run them with uktool upload and run); the paths.
def write_tables(runs: Runs, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind, table in runs.tables.items():
        path = out_dir / f"{kind}.ukt"
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_bytes(table.data)
        tmp.replace(path)
        paths.append(path)
    return paths


# Drive every run of `runs` on `dev` in order; `ready(name)` before each, `measure(name)` after.
def drive(
    dev: Device,
    runs: Runs,
    ready: Callable[[str], None],
    measure: Callable[[str], End],
    log_dir: Path | None = None,
) -> dict[str, End]:
    from uktool.device.run import run_header, run_table
    from uktool.device.upload import apply_params

    ends: dict[str, End] = {}
    apply_params(dev, runs.tables["cw"].device_params)
    for name in runs.plan.names():
        table = runs.tables[kind_of(name)]
        up = dev.upload(table.data, make_room=True)  # the runs replace what the device holds
        ready(name)
        log = log_dir / f"{name}.csv" if log_dir else None
        outcome = run_table(dev, run_header(dev, up.crc32, table, f"odometry {name}"), log)
        if outcome.outcome != "completed":
            raise DeviceError(f"odometry run {name} ended {outcome.outcome}: calibration stopped")
        ends[name] = measure(name)
    return ends
