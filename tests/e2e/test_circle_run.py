"""The whole workflow on both emulated robots: upload the paper's circle, run it, report it.

With a ±20 % motor gain mismatch the closed loop must hold the lap time within 0.5 % of the plan
and each wheel's travel within 1 %; with the feedback gains at zero (open loop, as the seed's
robot ran) the same run must show the error the mismatch causes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import yaml

from tests.commands import uktool_ok as uktool
from tests.conftest import ROOT

CIRCLE = ROOT / "examples" / "circle.yaml"
MISMATCH = 0.2


# Upload, run and report a mission on `url`; the report's JSON numbers.
def fly(url: str, mission: Path, workdir: Path) -> dict:
    uktool("upload", str(mission), "--port", url, "--json")
    log = workdir / f"{mission.stem}-run.csv"
    run = json.loads(
        uktool("run", "--port", url, "--log", str(log), "--mission", str(mission), "--json")
    )
    assert run["outcome"] == "completed"
    return json.loads(uktool("report", str(log), "--mission", str(mission), "--json"))


# Feed-forward gain and dead band that make the nominal plant (no mismatch) run at the reference
# rate in steady state: K (u - d) - f = w, with w = rate * 2π / (cpr T).
def nominal_feed_forward(period_s: float = 0.01) -> dict[str, float]:
    from uktool.sim.plant import PlantParams

    p = PlantParams()
    radps_per_count_tick = 2 * math.pi / (p.counts_per_rev * period_s)
    ff = 1024 * radps_per_count_tick / p.gain_radps_per_duty
    deadband = round(1024 * (p.deadband_duty + p.friction_radps / p.gain_radps_per_duty))
    return {"ff_left": ff, "ff_right": ff, "deadband_left": deadband, "deadband_right": deadband}


# The circle mission with the controller's feedback gains set to zero (calibrated feed-forward).
def open_loop_mission(workdir: Path) -> Path:
    data = yaml.safe_load(CIRCLE.read_text())
    data["controller"] = {"kp": 0, "ki": 0, "kx": 0, "following_error_max": 0}
    data["controller"].update(nominal_feed_forward())
    path = workdir / "circle-open-loop.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.timeout(600)
def test_closed_loop_corrects_a_gain_mismatch_open_loop_does_not(robot_factory, tmp_path):
    with robot_factory(mismatch=MISMATCH) as robot:
        closed = fly(robot.url, CIRCLE, tmp_path)
        opened = fly(robot.url, open_loop_mission(tmp_path), tmp_path)
    assert closed["lap_time_planned_s"] == pytest.approx(25.1327, abs=1e-3)
    assert abs(closed["lap_time_error_pct"]) <= 0.5
    for side in ("left", "right"):
        assert abs(closed["travel_error_pct"][side]) <= 1.0, side
    # Open loop: the left motor is 20 % strong and the right 20 % weak, so the wheels travel
    # about +20 % and -20 % (friction adds a little), and the turning rate (right minus left
    # speed) collapses, so the lap is badly wrong or never completed.
    left, right = opened["travel_error_pct"]["left"], opened["travel_error_pct"]["right"]
    assert 10.0 < left < 30.0 and -30.0 < right < -10.0, (left, right)
    lap_err = opened["lap_time_error_pct"]
    assert lap_err is None or abs(lap_err) > 5.0, lap_err
