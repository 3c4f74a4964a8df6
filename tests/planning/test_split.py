"""A long cruise planned as two halves at once: the prediction, the result, the fallback."""

from __future__ import annotations

import numpy as np
import pytest

from tests.examples import mission_with
from uktool.planning import planner, split
from uktool.planning.planner import build_case, integrate_case, plan, sample


# A mission's case with its cruise cut from 20 s on (SPLIT_MIN_S lowered for a quick test).
@pytest.fixture
def short_cut(monkeypatch):
    monkeypatch.setattr(split, "SPLIT_MIN_S", 20.0)


@pytest.mark.parametrize(
    "name, extra",
    [
        ("figure-eight", {}),
        ("diff-circle", {}),
        ("ellipse", {}),
        ("diff-circle", {"path": {"kind": "line", "length": 20.0}}),
    ],
)
def test_the_on_path_state_is_where_the_integration_gets(name, extra):
    # From the cruise's first state, the closed form 30 s of path further on agrees with the
    # UK integration over those 30 s to its tolerance (the wheel angles, the largest, 1e-10).
    mission = mission_with(name, laps=None, duration=40.0, speed__speed=0.2, **extra)
    case, _ = build_case(mission)
    cruise_from = case.law.breakpoints()[1]
    ramp = integrate_case(case, cruise_from, 1e-11, 1e-12, 2.0)[-1]
    y = ramp.y_end
    rhs = case.fast_rhs()
    ahead = planner.dop853(rhs, cruise_from, y, cruise_from + 30.0, 1e-11, 1e-12, 2.0)
    speed = case.law.at(cruise_from)[0]
    predicted = split.on_path_state(case, y, speed * 30.0, speed)
    assert np.abs(predicted - ahead.y_end).max() <= 1e-9


def test_a_cut_cruise_plans_what_one_integration_does(short_cut, monkeypatch):
    mission = mission_with("figure-eight", laps=None, duration=60.0, speed__speed=0.2)
    case, duration = build_case(mission)
    pieces = integrate_case(case, duration, 1e-11, 1e-12, 2.0)
    cut = [p.t_start[0] for p in pieces]
    assert len(pieces) == 4 and cut[2] == pytest.approx(30.0)  # ramp, two halves, ramp
    halves = plan(mission)
    monkeypatch.setattr(split, "SPLIT_MIN_S", float("inf"))
    whole = plan(mission)
    # the integration's own tolerance: the wheel angles (~300 rad) and rates (~7 rad/s) at 1e-9
    assert np.abs(halves.q - whole.q).max() <= 1e-9
    assert np.abs(halves.qd - whole.qd).max() <= 1e-9
    for side in ("left", "right"):
        assert np.abs(halves.wheel(side).speed_mps - whole.wheel(side).speed_mps).max() <= 1e-10
    assert np.nanmax(np.abs(halves.residual_pos)) <= 1e-9
    assert halves.lap_time_s == pytest.approx(whole.lap_time_s, abs=1e-9)


def test_the_plan_is_the_same_with_or_without_a_worker(short_cut, monkeypatch):
    mission = mission_with("figure-eight", laps=None, duration=60.0, speed__speed=0.2)
    forked = plan(mission)
    monkeypatch.setattr(split, "_can_fork", lambda: False)
    here = plan(mission)
    assert np.array_equal(forked.q, here.q) and np.array_equal(forked.qd, here.qd)


def test_a_prediction_off_by_more_than_the_match_integrates_the_second_half_again(
    short_cut, monkeypatch
):
    real = split.on_path_state
    monkeypatch.setattr(
        split, "on_path_state", lambda *a: real(*a) + np.r_[np.zeros(5), 1e-6, np.zeros(6)]
    )
    mission = mission_with("figure-eight", laps=None, duration=60.0, speed__speed=0.2)
    case, duration = build_case(mission)
    pieces = integrate_case(case, duration, 1e-11, 1e-12, 2.0)
    first, second = pieces[1], pieces[2]
    assert np.array_equal(second.y_start[0], first.y_end)  # from where the first half ended
    times = np.linspace(0.0, duration, 601)
    monkeypatch.setattr(split, "SPLIT_MIN_S", float("inf"))
    whole = integrate_case(case, duration, 1e-11, 1e-12, 2.0)
    assert np.abs(sample(pieces, times) - sample(whole, times)).max() <= 1e-9  # the restart


def test_a_start_off_the_path_or_a_spline_is_not_cut(short_cut):
    law = {"law": "constant", "speed": 0.2}
    steady = mission_with("figure-eight", laps=None, duration=60.0, speed=law)
    case, _ = build_case(steady)
    y = case.y0.copy()
    y[0] += 1e-6
    assert split.split_time(case, 5.0, 55.0, y) is None
    assert split.split_time(case, 5.0, 55.0, case.y0) == 30.0
    spline, _ = build_case(mission_with("waypoints"))
    assert split.split_time(spline, 5.0, 55.0, spline.y0) is None
