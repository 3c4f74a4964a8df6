"""Mission limits (issue 13, item 7; docs/mission-format.md "Limits"): waypoints, run length,
samples and control ticks, each refused when the mission is loaded (or, for a run length solved
from laps, before anything is integrated), naming the field."""

from __future__ import annotations

import math

import pytest

from tests.examples import mission_with
from uktool.errors import InputError
from uktool.mission.model import MAX_SAMPLES, MAX_TICKS, MAX_WAYPOINTS


def ring(n: int) -> list[list[float]]:
    return [[math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n)] for i in range(n)]


def test_waypoints_up_to_the_limit_load_and_one_more_is_refused():
    path = {"kind": "waypoints", "closed": True}
    m = mission_with("diff-circle", path={**path, "points": ring(MAX_WAYPOINTS)}, laps=1)
    assert len(m.path.points_m) == MAX_WAYPOINTS
    with pytest.raises(InputError, match=r"path\.points: must be at most 1000 points"):
        mission_with("diff-circle", path={**path, "points": ring(MAX_WAYPOINTS + 1)}, laps=1)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"duration": 3601.0}, "duration: gives a 3601 s run, more than the 3600 s"),
        (
            {"duration": 3600.0, "sample_rate": 1000},
            f"duration: gives a 3600 s run of 3.6e+06 samples at sample_rate 1000 Hz, more "
            f"than the {MAX_SAMPLES}",
        ),
        (
            {"duration": 3600.0, "control": {"rate": 1000}},
            f"duration: gives a 3600 s run of 3.6e+06 control ticks at control.rate 1000 Hz, "
            f"more than the {MAX_TICKS}",
        ),
    ],
)
def test_run_length_limits_are_checked_at_load(changes, message):
    with pytest.raises(InputError) as err:
        mission_with("diff-circle", laps=None, **changes)
    assert str(err.value).startswith("diff-circle.yaml: " + message), str(err.value)


def test_a_run_solved_from_laps_is_checked_before_integrating():
    from uktool.planning.planner import build_case

    m = mission_with("diff-circle", laps=2000)  # 2000 laps of a 0.5 m circle at 0.15 m/s
    with pytest.raises(InputError, match=r"^diff-circle\.yaml: laps: gives a .* s run, more than"):
        build_case(m)
    assert MAX_TICKS >= 3600 * 100 and MAX_SAMPLES >= 3600 * 100  # an hour at the defaults
