"""Planning that scales: spline knots as restarts, the step-size floor, the default sample rate."""

from __future__ import annotations

import math

import numpy as np

from tests.examples import mission_with
from uktool.planning import planner
from uktool.planning.dynamics.integrate import dop853, min_step
from uktool.planning.planner import S_INDEX, build_case, integrate_case, plan, sample


def test_spline_pieces_end_on_the_knots_and_match_one_integration():
    # The waypoints example's first 20 s: one piece per cubic (and per speed-law ramp), each
    # ending where s reaches a knot; the same states as one integration across the knots,
    # without its ~600 evaluations per knot (rejected steps shrinking onto the third
    # derivative's jump).
    case, _ = build_case(mission_with("waypoints"))
    pieces = integrate_case(case, 20.0, 1e-11, 1e-12, 2.0)
    spline = case.path
    cuts = case.law.breakpoints()  # the speed law's breakpoints end pieces too
    ends = [float(p.y_end[S_INDEX]) for p in pieces[:-1] if min(abs(p.t_end - c) for c in cuts)]
    knots = [k for k in spline.knots[1:] if k <= ends[-1] + 1e-9]
    assert len(ends) >= 2 and len(ends) == len(knots)
    assert np.abs(np.array(ends) - np.array(knots)).max() <= 1e-12
    ramp = dop853(case.rhs, 0.0, case.y0, cuts[1], 1e-11, 1e-12, 2.0)
    across = dop853(case.rhs, cuts[1], ramp.y_end, 20.0, 1e-11, 1e-12, 2.0)
    times = np.linspace(0.0, 20.0, 401)
    assert np.abs(sample(pieces, times) - sample([ramp, across], times)).max() <= 1e-8
    saved = ramp.n_fev + across.n_fev - sum(p.n_fev for p in pieces)
    assert saved >= 400 * len(knots)  # measured 626 evaluations per knot


def test_step_floor_is_units_in_the_last_place_of_t():
    # At t = 796 s the floor was 1e-14·t = 8e-12 s; it is now 10 ulp (1.1e-12 s), still a step.
    assert min_step(796.0) == 10 * math.ulp(796.0)
    assert min_step(796.0) < 1.2e-12 and 796.0 + min_step(796.0) > 796.0
    assert 0.0 < min_step(0.0) < 1e-300


def test_sample_rate_defaults_to_the_control_rate_above_100_hz():
    assert mission_with("figure-eight", control__rate=1000).sample_rate_hz == 1000.0
    assert mission_with("figure-eight", control__rate=50).sample_rate_hz == 100.0
    given = mission_with("figure-eight", control__rate=1000, sample_rate=200)
    assert given.sample_rate_hz == 200.0


def test_chunked_post_processing_and_csv_equal_the_whole(monkeypatch, tmp_path):
    # 1,201 samples in chunks of 500 (three runs) give the same profile and CSV bytes as one run.
    mission = mission_with("diff-circle", laps=None, duration=12.0)
    whole = plan(mission)
    planner.write_csv(whole, tmp_path / "whole.csv")
    monkeypatch.setattr(planner, "CHUNK_SAMPLES", 500)
    parts = plan(mission)
    planner.write_csv(parts, tmp_path / "parts.csv")
    for name in ("q", "qd", "residual_pos", "residual_vel", "kinetic_energy_j"):
        assert np.array_equal(getattr(parts, name), getattr(whole, name), equal_nan=True)
    for side in ("left", "right"):
        assert np.array_equal(parts.wheel(side).accel_mps2, whole.wheel(side).accel_mps2)
        assert np.array_equal(parts.wheel(side).torque_nm, whole.wheel(side).torque_nm)
        assert np.array_equal(parts.wheel_paths_m[side], whole.wheel_paths_m[side])
    assert (tmp_path / "parts.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()
    assert len(whole.t) == 1201


def test_the_fused_diff_drive_rhs_is_the_fundamental_equation():
    # At 500 random states (on and off the constraints) of each path kind, the structured
    # least-squares right-hand side equals the general Gram/SVD one to round-off.
    rng = np.random.default_rng(19)
    for name in ("figure-eight", "ellipse", "waypoints"):
        case, _ = build_case(mission_with(name))
        fused = case.fast_rhs()
        assert fused is not case.rhs
        worst = 0.0
        for k in range(500):
            y = case.y0 + rng.normal(scale=0.3, size=12)
            t = float(k % 40)
            general = case.rhs(t, y)
            worst = max(worst, np.abs(fused(t, y) - general).max() / np.abs(general).max())
        assert worst <= 1e-12


def test_a_heading_across_the_path_takes_the_general_solve():
    # Heading 90° off the tangent: A loses rank (the heading row has no φ'' left), and the
    # fused function hands the state to the SVD form rather than divide by ~0.
    case, _ = build_case(mission_with("figure-eight"))
    y = case.y0.copy()
    y[2] += math.pi / 2
    assert np.array_equal(case.fast_rhs()(1.0, y), case.rhs(1.0, y))
