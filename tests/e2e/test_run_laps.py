"""`uktool run --laps N` and the start countdown on both emulated robots.

Each lap is one RUN of the stored table: the log is continuous, with a lap column, and every lap
must hold the closed-loop accuracy of a single run (lap time within 0.5 % of the plan, wheel travel
within 1 %, as tests/e2e/test_circle_run.py asks with a ±20 % motor gain mismatch). The log header
must trace the run to the mission file, the table, the firmware, the parameters and the host."""

from __future__ import annotations

import hashlib
import json
import platform
import re
import sys
import time

import pytest

from tests.e2e.test_circle_run import CIRCLE, MISMATCH, uktool
from uktool import __version__
from uktool.device.runlog import read_runlog
from uktool.wire import generated as g


@pytest.mark.timeout(600)
def test_two_laps_back_to_back_are_logged_traced_and_reported(robot_factory, tmp_path):
    log_path = tmp_path / "run.csv"
    with robot_factory(mismatch=MISMATCH) as robot:
        up = json.loads(uktool("upload", str(CIRCLE), "--port", robot.url, "--json"))
        run = json.loads(
            uktool(
                "run",
                "--port",
                robot.url,
                "--laps",
                "2",
                "--log",
                str(log_path),
                "--mission",
                str(CIRCLE),
                "--json",
            )
        )
    assert run["outcome"] == "completed" and run["laps"] == 2
    log = read_runlog(log_path)
    h = log.header
    assert h.mission == str(CIRCLE)
    assert h.mission_sha256 == hashlib.sha256(CIRCLE.read_bytes()).hexdigest()
    assert f"0x{h.table_crc32:08x}" == up["crc32"] and h.table_bytes == up["size_bytes"]
    fw = re.fullmatch(r"\d+\.\d+\.\d+ build [0-9a-f]{8} board (\w+)", h.firmware)
    assert fw and fw.group(1) in {b.name for b in g.Board}, h.firmware
    assert set(h.params) == {p[1] for p in g.PARAMS}
    assert h.uktool_version == __version__ and h.host == platform.node()
    assert h.laps == 2 and h.outcome == "completed"
    assert log.lap_numbers() == [1, 2]
    for n in (1, 2):
        ticks = log.lap(n).columns["tick"]
        assert ticks[0] == 1 and ticks[-1] >= 2513  # each lap runs the 25.13 s lap and more
    report = json.loads(uktool("report", str(log_path), "--mission", str(CIRCLE), "--json"))
    assert len(report["laps"]) == 2
    for lap in report["laps"]:
        assert lap["lap_time_planned_s"] == pytest.approx(25.1327, abs=1e-3)
        assert abs(lap["lap_time_error_pct"]) <= 0.5, lap
        for side in ("left", "right"):
            assert abs(lap["travel_error_pct"][side]) <= 1.0, (lap["lap"], side)


# Run `uktool ARGS` in this process: (exit status, stderr), recording when RUN requests go out.
def run_inprocess(monkeypatch, capsys, args: list[str]) -> tuple[int, str, list[float]]:
    from uktool.cli import main
    from uktool.device.session import Device

    sent: list[float] = []
    real_run = Device.run

    def spy(self, table_crc32=None):
        sent.append(time.monotonic())
        return real_run(self, table_crc32)

    monkeypatch.setattr(Device, "run", spy)
    try:
        main(args)
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().err, sent


@pytest.mark.timeout(300)
def test_countdown_delays_the_start_and_ctrl_c_during_it_sends_nothing(
    robot_factory, tmp_path, monkeypatch, capsys
):
    real_sleep = time.sleep

    def interrupted_in_countdown(seconds):
        if sys._getframe(1).f_code.co_name == "countdown":
            raise KeyboardInterrupt
        real_sleep(seconds)

    from uktool.trajectory.standstill import table_of_size

    short = tmp_path / "short.ukt"  # stands still for 30 ticks: the runs end at once
    short.write_bytes(table_of_size(100))
    with robot_factory() as robot:
        uktool("upload", str(short), "--port", robot.url, "--json")
        monkeypatch.setattr(time, "sleep", interrupted_in_countdown)
        code, err, sent = run_inprocess(
            monkeypatch,
            capsys,
            ["run", "--port", robot.url, "--countdown", "5", "--log", str(tmp_path / "x.csv")],
        )
        monkeypatch.setattr(time, "sleep", real_sleep)
        assert code == 130 and "countdown cancelled: nothing was sent to the robot" in err
        assert sent == [] and not (tmp_path / "x.csv").exists()
        status = json.loads(uktool("status", "--port", robot.url, "--json"))
        assert status["state"] == "READY", status
        start = time.monotonic()
        code, err, sent = run_inprocess(
            monkeypatch, capsys, ["run", "--port", robot.url, "--countdown", "1.5", "--json"]
        )
        assert code == 0, err
        assert len(sent) == 1 and sent[0] - start >= 1.5
        assert "starting in 2 s" in err and "starting in 1 s" in err
        code, err, sent = run_inprocess(monkeypatch, capsys, ["run", "--port", robot.url, "--json"])
        assert code == 0 and len(sent) == 1 and "starting in" not in err  # emulators: no wait


# Pose (x, y, heading) of `end` seen from `start`: the motion of one lap in its own start frame.
def relative(
    start: tuple[float, float, float], end: tuple[float, float, float]
) -> tuple[float, float, float]:
    import math

    dx, dy = end[0] - start[0], end[1] - start[1]
    c, s = math.cos(start[2]), math.sin(start[2])
    return (c * dx + s * dy, -s * dx + c * dy, end[2] - start[2])


# Apply motion `b` after pose `a` (both as x, y, heading).
def compose(
    a: tuple[float, float, float], b: tuple[float, float, float]
) -> tuple[float, float, float]:
    import math

    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])


# Upload, run `laps` laps with a log and return the plant's true final pose and wheel angles.
def run_with_truth(target: str, tmp_path, mission, laps: int, log_path):
    from tests.conftest import avr_unavailable
    from uktool.device.run import run_header, run_table
    from uktool.device.session import Device
    from uktool.device.upload import apply_params, prepare_table
    from uktool.sim.plant import PlantParams

    prepared = prepare_table(mission)

    def fly(url: str):
        with Device.open(url) as dev:
            up = dev.upload(prepared.data)
            apply_params(dev, prepared.device_params)
            run_table(dev, run_header(dev, up.crc32, prepared, str(mission), laps), log_path)
            return dev.stream.device.plant_state if target == "python" else None

    if target == "python":
        st = fly(f"emu://truth?realtime=0&mismatch={MISMATCH}&state=none")
        return (st.x_m, st.y_m, st.heading_rad), st.angle_rad
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    from uktool.sim.avr import AvrRobot, build, default_firmware

    build()
    with AvrRobot(
        elf=default_firmware(),
        plant=PlantParams().with_mismatch(MISMATCH),
        eeprom_path=tmp_path / "eeprom.bin",
        truth_path=tmp_path / "truth.csv",
    ) as robot:
        fly(robot.url)
    last = robot.truth().last()
    return (
        (last["x_m"], last["y_m"], last["heading_rad"]),
        (last["angle_left_rad"], last["angle_right_rad"]),
    )


@pytest.mark.timeout(300)
def test_report_odometry_and_travel_match_the_plants_ground_truth(target, tmp_path):
    """Two replays of a quarter circle that starts and ends at rest (examples/diff-circle.yaml's
    trapezoid speed law), so nothing moves outside the log: the report's per-lap odometry, chained
    lap after lap, must end where the plant really is, and its wheel travel must be the plant's
    wheel angle times the radius. Counts are floor(angle · 1440 / 2π), so travel agrees to a count
    per lap (0.14 mm); the odometry integrates 10 ms count steps where the plant takes 100 µs
    steps, which on 1.6 m of gentle arcs stays within a millimetre and a milliradian."""
    import math

    import yaml

    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan
    from uktool.report.html import build_field_report
    from uktool.sim.plant import PlantParams

    data = yaml.safe_load((CIRCLE.parent / "diff-circle.yaml").read_text())
    data["laps"] = 0.25
    plant = PlantParams()  # the plant's geometry, so odometry and plant share one robot
    data["robot"] |= {"wheel_radius": plant.wheel_radius_m, "track_width": plant.track_width_m}
    mission = tmp_path / "quarter-circle.yaml"
    mission.write_text(yaml.safe_dump(data))
    log_path = tmp_path / "run.csv"
    truth_pose, truth_angles = run_with_truth(target, tmp_path, mission, 2, log_path)
    log = read_runlog(log_path)
    fr = build_field_report(log, plan(load_mission(mission)), str(mission), "quarter")
    assert log.lap_numbers() == [1, 2] and len(fr.laps) == 2
    pose = (0.0, 0.0, 0.0)
    for rep in fr.laps:
        m = rep.measured
        pose = compose(
            pose,
            relative(
                (m.x_m[0], m.y_m[0], m.heading_rad[0]), (m.x_m[-1], m.y_m[-1], m.heading_rad[-1])
            ),
        )
    assert math.hypot(pose[0] - truth_pose[0], pose[1] - truth_pose[1]) < 1e-3, (pose, truth_pose)
    assert abs(pose[2] - truth_pose[2]) < 1e-3
    radius = log.header.wheel_radius_m
    count_m = 2 * math.pi * radius / log.header.counts_per_rev
    for side, angle in zip(("left", "right"), truth_angles, strict=True):
        travel = sum(getattr(rep, side).travel_measured_m for rep in fr.laps)
        assert abs(travel - angle * radius) <= 2 * count_m + 1e-9, side  # one count per lap
