"""Numbers no table, protocol or firmware can hold (issue 13, item 5): every numeric field of
every example, replaced by NaN, ±inf, ±1e308 or an integer beyond any float, is refused while
the mission is loaded (or, for the run length, before planning starts) with one InputError naming
the field and the value; values at the edges of the header's fields compile or are refused, but
never reach the table encoder's struct.pack."""

from __future__ import annotations

import copy
import warnings

import pytest

from tests.examples import EXAMPLES, example_data, mission_with
from uktool.errors import InputError
from uktool.mission.load import parse_mission

HOSTILE = (float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 10**400)


# Paths (keys and indices) of every number in a YAML document.
def numeric_leaves(node, path=()):
    if isinstance(node, dict):
        for key, value in node.items():
            yield from numeric_leaves(value, (*path, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from numeric_leaves(value, (*path, i))
    elif isinstance(node, int | float) and not isinstance(node, bool):
        yield path


# Every (example, numeric field, hostile value), with the defaults written out so they count.
def cases():
    out = []
    for name in sorted(p.stem for p in EXAMPLES.glob("*.yaml")):
        data = example_data(name)
        data.setdefault("control", {})["rate"] = 100
        data.setdefault("table", {})["tolerance"] = 0.001
        data["sample_rate"] = 100
        data["controller"] = {"kp": 8.0}
        for path in numeric_leaves(data):
            out += [(name, data, path, v) for v in HOSTILE]
    return out


@pytest.mark.parametrize(
    ("name", "data", "path", "value"),
    cases(),
    ids=lambda x: ".".join(map(str, x)) if isinstance(x, tuple) else str(x)[:12],
)
def test_a_hostile_number_is_refused_naming_its_field(name, data, path, value):
    from uktool.planning.planner import build_case

    data = copy.deepcopy(data)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(InputError) as info, warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        build_case(parse_mission(data, f"{name}.yaml"))  # no planning: that is not reached
    field = ".".join(str(p) for p in path if isinstance(p, str))
    named = {field.split(".")[0]} | ({"duration"} if field == "laps" else set())  # solved speed
    assert info.value.field.split(".")[0] in named, (field, str(info.value))
    assert len(info.value.problem) < 400  # the value itself is an excerpt of at most 200


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"robot__counts_per_rev": 1_000_000},
            "robot.counts_per_rev: must be an integer in [1, 65535] (the device parameter and "
            "the table's u16), got 1000000",
        ),
        (
            {"robot__track_width": 5000.0},
            "robot.track_width: must be in [1e-06, 4294.967295] m (the table stores it in whole "
            "µm as a u32), got 5000",
        ),
        (
            {"robot__wheel_radius": 1e-7},
            "robot.wheel_radius: must be in [1e-06, 4294.967295] m (the table stores it in "
            "whole µm as a u32), got 1e-07",
        ),
        (
            {"speed__speed": float("nan")},
            "speed.speed: must be a finite number > 0 and within ±100 m/s, got nan",
        ),
        ({"speed__accel": 1e5}, "speed.accel: must be within ±1000 m/s^2, got 100000"),
        (
            {"control__rate": 0.5},
            "control.rate: must be in [1, 10000] Hz (a control period of 100..1000000 µs), got 0.5",
        ),
        (
            {"control__rate": 3000},
            "control.rate: must be a whole number of µs per tick (1e6 / rate), got 3000 Hz",
        ),
        ({"controller__kx": 1000.0}, "controller.kx: must be in [0, 64] PWM per count, got 1000"),
        (
            {"controller__pwm_limit": 0.5},
            "controller.pwm_limit: must be a whole number of PWM, got 0.5",
        ),
        ({"controller__kp": float("inf")}, "controller.kp: must be a finite number, got inf"),
        (
            {"path__centre": [float("nan"), 0]},
            "path.centre: must be finite numbers within ±1e+06 m, got [nan, 0]",
        ),
        (
            {"path": {"kind": "waypoints", "points": [[0, 0], [float("nan"), -0.2], [1, 1]]}},
            "path.points[1]: must be finite numbers within ±1e+06 m, got [nan, -0.2]",
        ),
        ({"duration": 1e308, "laps": 2}, "duration: gives a 1e+308 s run, more than the 3600 s"),
    ],
)
def test_messages_give_field_value_and_range(changes, message):
    from uktool.planning.planner import build_case

    with pytest.raises(InputError) as info:
        if "laps" in changes:  # the run length is checked before planning, not at load
            build_case(mission_with("diff-circle", speed__speed=None, **changes))
        else:
            mission_with("diff-circle", **changes)
    assert str(info.value).startswith("diff-circle.yaml: " + message), str(info.value)


@pytest.mark.parametrize(
    "robot",
    [
        {"counts_per_rev": 65535},
        {"counts_per_rev": 1},
        {"wheel_radius": 1e-6},
        {"wheel_radius": 4294.967295, "track_width": 4294.967295},
    ],
)
def test_values_at_the_edges_of_the_header_compile_or_are_refused_cleanly(robot):
    from uktool.device.upload import prepare_mission

    changes = {f"robot__{k}": v for k, v in robot.items()}
    m = mission_with(
        "diff-circle",
        path={"kind": "line", "length": 0.1},
        laps=1,
        speed={"law": "constant", "speed": 0.05},
        **changes,
    )
    try:
        prepared = prepare_mission(m, "edge.yaml")
    except InputError as exc:
        assert "struct" not in str(exc)
        return
    assert prepared.counts_per_rev == m.robot.counts_per_rev
