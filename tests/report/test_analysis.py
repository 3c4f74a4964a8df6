"""Report math on synthetic runs whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uktool.device.runlog import COLUMNS, SI_COLUMNS, RunHeader, RunLogWriter, read_runlog
from uktool.errors import InputError
from uktool.planning.motion import Profile, WheelProfile
from uktool.report.analysis import build_report, first_crossing, odometry

RADIUS_M = 0.4  # axle midpoint circle
TRACK_M = 0.2
OMEGA = 0.25  # rad/s around the circle
WHEEL_R = 0.0325
CPR = 1440
PERIOD_US = 10_000


def circle_profile(duration_s: float = 26.0) -> Profile:
    """The paper's circle as a Profile: wheels at 0.5 m and 0.3 m, 0.25 rad/s, counter-clockwise."""
    t = np.linspace(0.0, duration_s, int(duration_s * 100) + 1)
    ang = 0.25 + OMEGA * t
    paths = {
        side: np.column_stack([r * np.cos(ang), r * np.sin(ang)])
        for side, r in (("right", 0.5), ("left", 0.3))
    }
    wheels = {}
    for side, r in (("right", 0.5), ("left", 0.3)):
        v = np.full_like(t, r * OMEGA)
        wheels[side] = WheelProfile(v, v / WHEEL_R, np.zeros_like(t))
    empty = np.zeros((len(t), 0))
    return Profile(
        "paper",
        t,
        (),
        empty,
        empty,
        wheels["left"],
        wheels["right"],
        (),
        empty,
        empty,
        np.zeros_like(t),
        WHEEL_R,
        TRACK_M,
        CPR,
        2 * math.pi / OMEGA,
        paths,
    )


def telemetry_row(profile: Profile, k: int, gain_left: float, gain_right: float) -> dict:
    """Tick k of a run whose measured counts follow the plan scaled per wheel (quantised)."""
    counts_per_m = CPR / (2 * math.pi * WHEEL_R)
    t = (k + 1) * PERIOD_US * 1e-6
    row = {"host_time_s": t, "tick": k, "state": 3, "flags": 0}
    for side, g in (("left", gain_left), ("right", gain_right)):
        v = profile.wheel(side).speed_mps[0]
        ref = v * t * counts_per_m
        rate_q16 = round(v * counts_per_m * PERIOD_US * 1e-6 * 65536)
        row |= {
            f"{side}_ref_counts": math.floor(ref),
            f"{side}_meas_counts": math.floor(g * ref),
            f"{side}_ref_rate_q16": rate_q16,
            f"{side}_meas_rate_q16": round(g * rate_q16),
            f"{side}_pwm": 500,
        }
    return row


def write_run(path, profile: Profile, gain_left: float = 1.0, gain_right: float = 1.0):
    """A run log of telemetry_row() for every tick of the profile."""
    header = RunHeader(PERIOD_US, CPR, WHEEL_R, TRACK_M, 0x1234, mission="circle.yaml")
    with RunLogWriter(path, header) as w:
        for k in range(int(profile.duration_s * 1e6 / PERIOD_US)):
            w.write(telemetry_row(profile, k, gain_left, gain_right))
        w.close("completed")
    return read_runlog(path)


def test_run_log_round_trip(tmp_path):
    log = write_run(tmp_path / "run.csv", circle_profile(1.0))
    assert len(log) == 100
    assert log.header.table_crc32 == 0x1234 and log.header.outcome == "completed"
    assert set(log.columns) == set(COLUMNS + SI_COLUMNS)


def test_perfect_tracking_gives_planned_lap(tmp_path):
    profile = circle_profile()
    rep = build_report(write_run(tmp_path / "run.csv", profile), profile)
    # quantisation: one count is 0.14 mm of wheel travel, so the lap time is exact to ~1 ms
    assert rep.lap_time_s == pytest.approx(2 * math.pi / OMEGA, abs=0.02)
    assert abs(rep.lap_time_error_pct) < 0.1
    assert abs(rep.left.travel_error_pct) < 0.1 and abs(rep.right.travel_error_pct) < 0.1
    assert rep.path_error_max_m < 1e-3


def test_gain_mismatch_changes_the_lap_as_kinematics_predict(tmp_path):
    profile = circle_profile()
    rep = build_report(write_run(tmp_path / "run.csv", profile, 0.8, 1.2), profile)
    omega = (1.2 * 0.5 * OMEGA - 0.8 * 0.3 * OMEGA) / TRACK_M  # open-loop turning rate
    assert rep.lap_time_s == pytest.approx(2 * math.pi / omega, rel=1e-3)
    assert rep.left.travel_error_pct == pytest.approx(-20.0, abs=0.1)
    assert rep.right.travel_error_pct == pytest.approx(20.0, abs=0.1)
    assert rep.path_error_max_m > 0.05


def test_odometry_straight_line():
    t = np.arange(0, 11) * 0.1
    counts = np.arange(0, 11) * 100
    pose = odometry(t, counts, counts, 1e-4, 0.2, (1.0, 2.0, math.pi / 2))
    assert pose.x_m[-1] == pytest.approx(1.0, abs=1e-12)
    assert pose.y_m[-1] == pytest.approx(2.1, abs=1e-12)


def test_first_crossing_interpolates():
    assert first_crossing(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 3.0]), 2.0) == 1.5
    assert first_crossing(np.array([0.0, 1.0]), np.array([0.0, -1.0]), -0.5) == 0.5
    assert first_crossing(np.array([0.0, 1.0]), np.array([0.0, 1.0]), 5.0) is None


def test_bad_run_log_names_file_and_field(tmp_path):
    bad = tmp_path / "run.csv"
    bad.write_text("tick,foo\n1,2\n")
    with pytest.raises(InputError, match=r"run.csv: format: not a uktool run log"):
        read_runlog(bad)
