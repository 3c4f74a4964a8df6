"""Mission files: defaults, the examples, and one clear message for every kind of bad input."""

from __future__ import annotations

import re

import pytest

from tests.examples import EXAMPLES, example_data, mission_with
from uktool.errors import InputError
from uktool.mission.load import load_mission, parse_mission


def test_every_example_loads():
    names = sorted(p.stem for p in EXAMPLES.glob("*.yaml"))
    assert {"circle", "diff-circle", "ellipse", "figure-eight", "waypoints"} <= set(names)
    for name in names:
        assert load_mission(EXAMPLES / f"{name}.yaml").source == f"{name}.yaml"


def test_paper_example_is_section_4():
    m = load_mission(EXAMPLES / "circle.yaml")
    assert m.robot.model == "paper"
    assert m.robot.masses_kg == (1.25, 1.25)
    assert m.robot.inertias_kgm2 == (0.3125, 0.3125)
    assert m.robot.track_width_m == 0.2 and m.path.radius_m == 0.5
    assert m.initial_state.q == (0.5, 0.25, 0.3, 0.25)
    assert m.initial_state.qd == (0.0, 0.25, 0.0, 0.25)
    assert m.duration_s == 26.0 and m.robot.wheel1 == "right"


def test_defaults_for_the_compiler():
    m = load_mission(EXAMPLES / "circle.yaml")
    assert m.control.rate_hz == 100.0
    assert m.table.tolerance_mps == 0.001
    assert isinstance(m.robot.counts_per_rev, int) and m.robot.counts_per_rev == 1440
    assert m.robot.wheel_radius_m == 0.0325
    assert m.controller == {}
    assert m.solver.rtol == 1e-11 and m.solver.baumgarte_zeta == 1.0


def test_controller_section_is_a_mapping_of_numbers():
    m = mission_with("circle", controller={"kp": 1.5, "ki": 20})
    assert m.controller == {"kp": 1.5, "ki": 20.0}
    with pytest.raises(InputError, match=r"controller\.kp: must be a number, got 'fast'"):
        mission_with("circle", controller={"kp": "fast"})


def test_an_exponent_yaml_reads_as_text_gets_a_hint(tmp_path):
    path = tmp_path / "big.yaml"
    text = (EXAMPLES / "circle.yaml").read_text()
    path.write_text(text + "controller:\n  kp: 1.0e9\n")
    with pytest.raises(InputError) as err:
        load_mission(path)
    assert str(err.value) == (
        "big.yaml: controller.kp: must be a number, got '1.0e9' (YAML reads "
        "an exponent as text unless the number has a dot and a signed "
        "exponent, e.g. 1.0e+9)"
    )


BAD = [
    # (changes, exact message)
    ({"robot__track_width": -0.2}, "circle.yaml: robot.track_width: must be > 0 m, got -0.2"),
    ({"robot__colour": "red"}, "circle.yaml: robot.colour: unknown field (value 'red')"),
    ({"wheels": 2}, "circle.yaml: wheels: unknown field (value 2)"),
    ({"robot__track_width": None}, "circle.yaml: robot.track_width: is required"),
    (
        {"robot__track_width": "wide"},
        "circle.yaml: robot.track_width: must be a number in m, got 'wide'",
    ),
    (
        {"robot__counts_per_rev": 12.5},
        "circle.yaml: robot.counts_per_rev: must be an integer >= 1, got 12.5",
    ),
    (
        {"robot__model": "tank"},
        "circle.yaml: robot.model: must be one of paper, diff_drive, got 'tank'",
    ),
    (
        {"path__kind": "ellipse", "path__radius": None, "path__semi_axes": [1, 0.5]},
        "circle.yaml: path.kind: the paper model follows only a circle, got 'ellipse'",
    ),
    (
        {"initial_state__q": [0.5, 0.25, 0.3]},
        "circle.yaml: initial_state.q: must be a list of 4 numbers (m, rad, m, rad), "
        "got [0.5, 0.25, 0.3]",
    ),
    ({"duration": 0}, "circle.yaml: duration: must be > 0 s, got 0"),
    ({"duration": None}, "circle.yaml: duration: is required (or give laps)"),
    ({"sample_rate": -5}, "circle.yaml: sample_rate: must be > 0 Hz, got -5"),
    (
        {"speed": {"law": "constant", "speed": 0.1}},
        "circle.yaml: speed: the paper model takes its motion from initial_state",
    ),
    ({"robot__masses": [1.25, 0]}, "circle.yaml: robot.masses: must be > 0 kg, got [1.25, 0.0]"),
    ({"solver__rtol": 0}, "circle.yaml: solver.rtol: must be > 0, got 0"),
]


@pytest.mark.parametrize(("changes", "message"), BAD)
def test_bad_paper_input_names_file_field_and_value(changes, message):
    with pytest.raises(InputError) as info:
        mission_with("circle", **changes)
    assert str(info.value) == message


BAD_DIFF = [
    (
        {"speed__law": "warp"},
        "diff-circle.yaml: speed.law: must be one of constant, trapezoid, got 'warp'",
    ),
    ({"speed__accel": None}, "diff-circle.yaml: speed.accel: is required"),
    ({"speed__speed": -0.1}, "diff-circle.yaml: speed.speed: must be > 0 m/s, got -0.1"),
    (
        {"path__direction": "up"},
        "diff-circle.yaml: path.direction: must be one of ccw, cw, got 'up'",
    ),
    ({"path__radius": None}, "diff-circle.yaml: path.radius: is required"),
    (
        {"initial_state": {"q": [0, 0, 0, 0], "qd": [0, 0, 0, 0]}},
        "diff-circle.yaml: initial_state: is only used by the paper model (diff_drive starts on "
        "the path)",
    ),
    (
        {"path": {"kind": "line", "length": 1.0}, "laps": 2},
        "diff-circle.yaml: laps: an open path is run once (laps: 1), got 2",
    ),
    (
        {"path": {"kind": "waypoints", "points": [[0, 0], [1, 0], [1, 0]]}, "laps": 1},
        "diff-circle.yaml: path.points[2]: repeats the previous point, got [1.0, 0.0]",
    ),
    (
        {"path": {"kind": "waypoints", "points": [[0, 0], [1, "a"], [1, 1]]}, "laps": 1},
        "diff-circle.yaml: path.points[1]: must be [x, y] in m, got [1, 'a']",
    ),
]


@pytest.mark.parametrize(("changes", "message"), BAD_DIFF)
def test_bad_diff_drive_input(changes, message):
    with pytest.raises(InputError) as info:
        mission_with("diff-circle", **changes)
    assert str(info.value) == message


def test_errors_found_while_planning_name_the_field():
    from uktool.planning.planner import plan

    m = mission_with("diff-circle", laps=None, duration=500.0, path={"kind": "line", "length": 1.0})
    with pytest.raises(
        InputError,
        match=r"^diff-circle\.yaml: duration: runs .* past the end "
        r"of the 1 m path, got 500$",
    ):
        plan(m)
    m = mission_with("figure-eight", duration=5.0)
    with pytest.raises(
        InputError,
        match=r"^figure-eight\.yaml: duration: too short to cover 2 "
        r"laps",
    ):
        plan(m)


def test_file_problems(tmp_path):
    with pytest.raises(InputError, match=rf"^{re.escape(str(tmp_path))}/nope\.yaml: cannot read"):
        load_mission(tmp_path / "nope.yaml")
    bad = tmp_path / "broken.yaml"
    bad.write_text("robot: [1, 2\n")
    with pytest.raises(InputError, match=r"^broken\.yaml: line \d+: "):
        load_mission(bad)
    with pytest.raises(InputError, match=r"^x\.yaml: \(top level\): must be a mapping, got 3$"):
        parse_mission(3, "x.yaml")


def test_both_duration_and_laps_solve_the_speed():
    data = example_data("figure-eight")
    assert "speed" not in data["speed"]
    with pytest.raises(InputError, match="must be left out when both duration and laps"):
        mission_with("figure-eight", speed__speed=0.2)
