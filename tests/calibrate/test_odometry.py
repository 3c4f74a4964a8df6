"""Odometry calibration, pure parts: the runs' profiles, the exact fit from hand-computable ends,
the measurement parsers and their refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uktool.calibrate import odometry as od
from uktool.calibrate import umbmark as um
from uktool.calibrate.umbmark import Geometry
from uktool.errors import InputError
from uktool.trajectory.square import RunGeometry, square_profile, straight_profile

NOMINAL = Geometry(0.0325, 0.0325, 0.16)
PLAN = od.Plan(1.0, 2, 1.0, NOMINAL)


# The ends a robot of `true` geometry reaches on every run of PLAN (no slip, no noise).
def ends_of(true: Geometry, plan: od.Plan = PLAN) -> dict[str, od.End]:
    out = {}
    for name in plan.names():
        kind = od.kind_of(name)
        if kind == "straight":
            p = um.simulate_straight(plan.straight_m, plan.geometry, true)
        else:
            p = um.simulate_square(plan.side_m, kind, plan.geometry, true)
        out[name] = od.End(p.x_m, p.y_m)
    return out


def test_track_error_alone_turns_each_corner_short_by_hand():
    # a track 2 % wide: each commanded 90 deg turn is 90 / 1.02 deg (the wheels' arcs are
    # pi b / 4, the true heading change is that over b_true / 2); equal radii, so the legs are
    # straight and the end follows from four legs of 1 m at headings 0, d, 2d, 3d
    true = Geometry(0.0325, 0.0325, 0.16 * 1.02)
    turn = (math.pi / 2) / 1.02
    x = sum(math.cos(k * turn) for k in range(4))
    y = sum(math.sin(k * turn) for k in range(4))
    end = um.simulate_square(1.0, "ccw", NOMINAL, true)
    assert (end.x_m, end.y_m) == pytest.approx((x, y), abs=1e-12)


@pytest.mark.parametrize(
    "factors",
    [(1.0, 1.02, 1.0), (0.985, 1.01, 1.0), (1.0, 1.0, 1.03), (1.0, 1.01, 0.975)],
    ids=["right+2%", "left-1.5%,right+1%", "track+3%", "track-2.5%,right+1%"],
)
def test_the_fit_recovers_the_true_geometry_exactly(factors):
    left, right, track = factors
    true = Geometry(0.0325 * left, 0.0325 * right, 0.16 * track)
    fit = od.fit(PLAN, ends_of(true))
    got = fit.after
    # the model is the runs' exact kinematics, so only the solver's tolerance is left
    assert got.wheel_radius_left_m == pytest.approx(true.wheel_radius_left_m, rel=1e-9)
    assert got.wheel_radius_right_m == pytest.approx(true.wheel_radius_right_m, rel=1e-9)
    assert got.track_width_m == pytest.approx(true.track_width_m, rel=1e-9)
    assert fit.residual_m < 1e-9
    assert od.predicted_error_m(PLAN, got, true) < 1e-8  # the squares close with the new one
    assert fit.mark.e_max_syst_m > 0.05  # and did not before (>= 5 cm for these errors)


def test_a_scale_error_shows_in_the_straight_only():
    true = Geometry(0.0325 * 1.01, 0.0325 * 1.01, 0.16 * 1.01)  # everything 1 % larger
    ends = ends_of(true)
    assert math.hypot(ends["cw-1"].x_m, ends["cw-1"].y_m) < 1e-12  # squares close anyway
    fit = od.fit(PLAN, ends)
    assert fit.es == pytest.approx(1.01, rel=1e-9) and fit.ed == pytest.approx(1.0, abs=1e-9)


def test_the_square_profile_is_a_closed_square_at_rest_at_both_ends():
    g = RunGeometry(0.0325, 0.033, 0.16, 1440)
    for direction, turns in (("ccw", 1), ("cw", -1)):
        p = square_profile(1.0, direction, g)
        assert p.q[-1, :2] == pytest.approx((0.0, 0.0), abs=1e-9)
        assert p.q[-1, 2] == pytest.approx(turns * 2 * math.pi, abs=1e-9)
        assert abs(p.left.speed_mps[0]) < 1e-9 and abs(p.right.speed_mps[-1]) < 1e-9
        # each wheel's rate is its own speed over its own radius
        assert np.allclose(p.right.rate_radps * 0.033, p.right.speed_mps)
        assert np.allclose(p.left.rate_radps * 0.0325, p.left.speed_mps)
    line = straight_profile(2.0, g)
    assert line.q[-1] == pytest.approx((2.0, 0.0, 0.0), abs=1e-9)


def test_typed_ends_are_millimetres_and_bad_ones_name_the_run():
    assert od.parse_typed("12.5 -3", "cw-1", PLAN) == od.End(0.0125, -0.003)
    end = od.parse_typed("12.5, -3, 1.5", "cw-1", PLAN)
    assert end.heading_rad == pytest.approx(math.radians(1.5))
    cases = {
        "12.5": "cw-1: type x and y in mm",
        "12.5 abc": "not a number: 'abc'",
        "nan 1": "not a finite number",
        "700 1": "700 mm is farther than a cw run of this size can end (500 mm): is it in mm?",
    }
    for text, message in cases.items():
        with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
            od.parse_typed(text, "cw-1", PLAN)


def test_metres_typed_as_millimetres_are_caught_by_their_size():
    true = Geometry(0.0325, 0.0325 * 1.02, 0.16)
    ends = ends_of(true)
    as_typed = {n: od.End(e.x_m / 1000, e.y_m / 1000) for n, e in ends.items()}  # "0.14" mm
    with pytest.raises(InputError, match="typed in metres"):
        od.check_units(as_typed, "input")
    od.check_units(ends, "input")  # the same in millimetres passes


def test_a_measurements_file_is_read_and_its_mistakes_refused(tmp_path):
    true = Geometry(0.0325, 0.0325 * 1.02, 0.16)
    ends = ends_of(true)
    mm = {k: [round(1000 * e.x_m, 3), round(1000 * e.y_m, 3)] for k, e in ends.items()}
    good = (
        "unit: mm\n"
        f"cw: [{mm['cw-1']}, {mm['cw-2']}]\nccw: [{mm['ccw-1']}, {mm['ccw-2']}]\n"
        f"straight: {mm['straight']}\n"
    )
    path = tmp_path / "ends.yaml"
    path.write_text(good)
    fit = od.fit(PLAN, od.read_measurements(path, PLAN), str(path))
    assert fit.after.wheel_radius_right_m / fit.after.wheel_radius_left_m == pytest.approx(
        1.02, rel=1e-5
    )  # to the millimetre the file was rounded to
    bad = {
        good.replace("unit: mm\n", ""): "unit: must be mm or m, got None",
        good.replace(f"cw: [{mm['cw-1']}, ", "cw: ["): "cw: must list 2 runs' [x, y], got 1",
        good.replace(str(mm["straight"]), "[1000.0, abc]"): "straight.y: not a number",
        good.replace("unit: mm", "unit: m"): "is it in m?",
        good + "extra: 1\n": "extra: unknown field",
    }
    for text, message in bad.items():
        path.write_text(text)
        with pytest.raises(InputError, match=message.replace("[", r"\[")):
            od.read_measurements(path, PLAN)


def test_inconsistent_runs_are_refused():
    true = Geometry(0.0325, 0.0325 * 1.02, 0.16)
    ends = ends_of(true)
    noisy = dict(ends)
    x, y = ends["cw-1"].x_m, ends["cw-1"].y_m
    noisy["cw-2"] = od.End(-x / 2, -y / 2)  # spread 3 times the centre's distance from start
    with pytest.raises(InputError, match="cw"):
        od.fit(PLAN, noisy)
    with pytest.raises(InputError, match="no measurement for run ccw-2"):
        od.fit(PLAN, {k: v for k, v in ends.items() if k != "ccw-2"})
    short = dict(ends, straight=od.End(0.5, 0.0))
    with pytest.raises(InputError, match=r"after a 1000 mm straight"):
        od.fit(PLAN, short)
    with pytest.raises(InputError, match=r"side: must be 0\.5\.\.4 m, got 5"):
        od.check_plan(od.Plan(5.0, 1, 1.0, NOMINAL))
