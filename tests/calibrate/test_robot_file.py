"""Robot profiles: what calibrate writes, and missions that include them."""

from __future__ import annotations

import pytest
import yaml

from tests.conftest import ROOT
from uktool.calibrate.document import robot_document
from uktool.calibrate.fit import FitResult
from uktool.calibrate.gains import feed_forward, suggest_gains
from uktool.calibrate.model import MotorModel, to_real
from uktool.calibrate.procedure import Calibration, WheelCalibration
from uktool.device.upload import prepare_mission
from uktool.errors import InputError
from uktool.mission.load import load_mission, parse_mission
from uktool.mission.robot import write_robot_file

LEFT = MotorModel(0.061, 52.0, 0.7, 5.0)
RIGHT = MotorModel(0.045, 50.0, 0.6, 5.5)


# A calibration result as the procedure would return it.
def _calibration() -> Calibration:
    cal = Calibration(10_000, 1440, None, 1, 0, [])
    for name, m in (("left", LEFT), ("right", RIGHT)):
        fit = FitResult(m, m, 0.3, ())
        ff, db = feed_forward(m)
        cal.wheels[name] = WheelCalibration(name, fit, fit, m, to_real(m, 1440, 0.01), ff, db)
    cal.gains = suggest_gains(LEFT, RIGHT)
    return cal


# The paper's circle mission with `include:` in front, written next to the profile.
def _mission(tmp_path, include, **override) -> str:
    data = yaml.safe_load((ROOT / "examples" / "circle.yaml").read_text())
    data.update(override)
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump({"include": include, **data}))
    return str(path)


def test_a_written_profile_is_included_by_a_mission(tmp_path):
    cal = _calibration()
    doc = robot_document(cal, wheel_radius_m=0.033, track_width_m=0.21, source="emu://")
    write_robot_file(tmp_path / "robot.yaml", doc)
    assert yaml.safe_load((tmp_path / "robot.yaml").read_text()) == doc
    assert doc["controller"]["ff_left"] == pytest.approx(1 / 0.061, abs=1e-4)
    assert doc["controller"]["deadband_right"] == round(50.0 + 0.6 / 0.045)
    assert doc["calibration"]["polarity_found"] == 1 and doc["controller"]["polarity"] == 0
    m = load_mission(_mission(tmp_path, "robot.yaml"))
    assert m.controller == doc["controller"]
    assert m.robot.counts_per_rev == 1440
    assert m.robot.track_width_m == 0.2  # the mission's own value wins over the profile's
    assert m.robot.wheel_radius_m == 0.0325
    params = prepare_mission(m, "mission.yaml", profile=_no_plan()).device_params
    assert params["kp"] == round(doc["controller"]["kp"] * 65536)
    assert params["polarity"] == 0


# Planning is not what these tests check: a tiny stand-in profile for the compiler.
def _no_plan():
    from uktool.planning.planner import plan

    data = yaml.safe_load((ROOT / "examples" / "circle.yaml").read_text())
    data["duration"] = 0.5
    return plan(parse_mission(data, "short.yaml"))


def test_later_includes_win_and_the_mission_wins_over_all(tmp_path):
    (tmp_path / "a.yaml").write_text(
        yaml.safe_dump({"robot": {"counts_per_rev": 1000}, "controller": {"kp": 5, "ki": 1}})
    )
    (tmp_path / "b.yaml").write_text(yaml.safe_dump({"controller": {"kp": 6}}))
    m = load_mission(_mission(tmp_path, ["a.yaml", "b.yaml"], controller={"ki": 2}))
    assert m.controller == {"kp": 6, "ki": 2}
    assert m.robot.counts_per_rev == 1440  # circle.yaml sets it itself


@pytest.mark.parametrize(
    "profile, include, message",
    [
        (None, "missing.yaml", "mission.yaml: include: no such file 'missing.yaml'"),
        ({"robot": {"colour": "red"}}, "p.yaml", "p.yaml: robot.colour: not a robot field"),
        ({"paths": {}}, "p.yaml", "p.yaml: paths: a robot profile holds only robot, controller"),
        ({"controller": {"kp": 1000}}, "p.yaml", "p.yaml: controller.kp: must be in [0, 256]"),
        ({"controller": [1, 2]}, "p.yaml", "p.yaml: controller: must be a mapping"),
        ({"robot": {}}, 5, "mission.yaml: include: must be a file name or a list of file names"),
    ],
)
def test_bad_includes_name_the_file_and_field(tmp_path, profile, include, message):
    if profile is not None:
        (tmp_path / "p.yaml").write_text(yaml.safe_dump(profile))
    with pytest.raises(InputError) as err:
        load_mission(_mission(tmp_path, include))
    assert message in str(err.value)
