"""The MuJoCo truth world under the emulators: it agrees with the ideal plant for the nominal robot,
it is deterministic, the wheel loops hold the true lap with motors 20 % apart (both targets), and it
shows what odometry cannot (a wheel 2 % too large; a slippery patch). The simavr
side of nominal-equals-ideal is tests/e2e/test_world_truth_avr.py.

Tolerances are the requirements': the nominal world's true path within 1.5 mm of the ideal
plant's and its lap within 0.05 %; with the right wheel 2 % large the true lap is at least 3 %
off while the odometry report stays within 0.5 %."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.e2e.test_circle_run import uktool
from tests.world.truth_runs import (
    ROOT,
    fly_python,
    fly_world,
    gate_time_s,
    path_difference_m,
    world_file,
)

CIRCLE = ROOT / "examples" / "circle.yaml"
EIGHT = ROOT / "examples" / "figure-eight.yaml"


# The planned lap time of `mission` from the report of its run log, s.
def planned_lap_s(log, mission) -> float:
    report = json.loads(uktool("report", str(log), "--mission", str(mission), "--json"))
    return report["laps"][0]["lap_time_planned_s"]


# examples/figure-eight.yaml flown once round: its two laps share one speed profile, so the first
# lap alone is the same path at the same speeds in half the time (bench/truth_accuracy.py flies
# both laps).
def one_lap(tmp_path) -> Path:
    text = EIGHT.read_text()
    assert "duration: 60.0\nlaps: 2" in text
    path = tmp_path / "figure-eight-lap.yaml"
    path.write_text(text.replace("duration: 60.0\nlaps: 2", "duration: 30.0\nlaps: 1"))
    return path


@pytest.mark.parametrize("name", ["circle", "figure-eight"])
def test_the_nominal_world_drives_like_the_ideal_plant(name, tmp_path):
    mission = CIRCLE if name == "circle" else one_lap(tmp_path)
    ideal = world_file(tmp_path, "ideal", "ideal", mission)
    nominal = world_file(tmp_path, "nominal", "mujoco", mission)
    truth_ideal, log = fly_python(ideal, mission, tmp_path, "i")
    truth_mj, _ = fly_python(nominal, mission, tmp_path, "m")
    lap = planned_lap_s(log, mission)
    lap_ideal, lap_mj = (gate_time_s(t, 0.75 * lap) for t in (truth_ideal, truth_mj))
    assert lap_ideal is not None and lap_mj is not None
    diff_m = path_difference_m(truth_mj, truth_ideal)
    lap_pct = 100 * (lap_mj - lap_ideal) / lap_ideal
    print(
        f"figure: python {mission.stem}: nominal MuJoCo vs ideal plant: path {1000 * diff_m:.2f} "
        f"mm apart, lap {lap_mj:.3f} vs {lap_ideal:.3f} s ({lap_pct:+.3f} %)"
    )
    assert diff_m <= 0.0015
    assert abs(lap_pct) <= 0.05


def test_the_same_world_gives_the_same_truth(tmp_path):
    world = ROOT / "examples" / "worlds" / "nominal-circle.yaml"
    a, _ = fly_python(world, CIRCLE, tmp_path, "a")
    b, _ = fly_python(world, CIRCLE, tmp_path, "b")
    assert a == b and len(a) > 2500


# The report of a run log against the truth file next to it (JSON).
def truth_report(log, mission, truth_csv) -> dict:
    args = ("report", str(log), "--mission", str(mission), "--truth", str(truth_csv), "--json")
    return json.loads(uktool(*args))


def test_a_wheel_two_percent_large_shows_in_truth_not_in_odometry(tmp_path):
    world = ROOT / "examples" / "worlds" / "right-wheel-2pct.yaml"
    _truth, log = fly_python(world, CIRCLE, tmp_path, "r")
    report = truth_report(log, CIRCLE, tmp_path / "truth-r.csv")
    lap = report["laps"][0]
    true_pct = report["truth"]["lap_time_error_pct"]
    print(
        f"figure: python circle, right wheel +2 %: true lap {true_pct:+.2f} %, odometry lap "
        f"{lap['lap_time_error_pct']:+.2f} %, travel {lap['travel_error_pct']}"
    )
    assert true_pct <= -3.0
    assert abs(lap["lap_time_error_pct"]) < 0.5
    assert all(abs(v) < 0.6 for v in lap["travel_error_pct"].values())


def test_the_wheel_loops_hold_the_true_lap_with_motors_20_percent_apart(target, tmp_path):
    world = ROOT / "examples" / "worlds" / "gains-20.yaml"
    _truth, log = fly_world(target, world, CIRCLE, tmp_path, "g")
    truth = truth_report(log, CIRCLE, tmp_path / "truth-g.csv")["truth"]
    print(
        f"figure: {target} circle, gains +20/-20 %: true lap {truth['lap_time_error_pct']:+.3f} "
        f"%, true path error max {1000 * truth['path_error_max_m']:.2f} mm, rms "
        f"{1000 * truth['path_error_rms_m']:.2f} mm"
    )
    assert abs(truth["lap_time_error_pct"]) <= 0.5
    assert truth["path_error_max_m"] <= 0.012


def test_a_slippery_patch_makes_the_wheels_slip_and_odometry_drift(tmp_path):
    world = ROOT / "examples" / "worlds" / "slippery-patch.yaml"
    rows, log = fly_python(world, CIRCLE, tmp_path, "s")
    truth = truth_report(log, CIRCLE, tmp_path / "truth-s.csv")["truth"]
    on = [r for r in rows if 0.3 <= r.x_m <= 0.5 and 0.3 <= r.y_m <= 0.5]
    off = [r for r in rows if not (0.25 <= r.x_m <= 0.55 and 0.25 <= r.y_m <= 0.55)]
    slip_on, slip_off = (
        sum(abs(r.slip_left_mps) + abs(r.slip_right_mps) for r in part) / (2 * len(part))
        for part in (on, off)
    )
    print(
        f"figure: python circle over a patch of friction 0.02: mean slip {1000 * slip_on:.2f} "
        f"mm/s on it, {1000 * slip_off:.2f} off it; odometry drift "
        f"{1000 * truth['odometry_drift_max_m']:.1f} mm"
    )
    assert len(on) > 100 and slip_on >= 10 * slip_off
    assert truth["odometry_drift_max_m"] >= 0.005
