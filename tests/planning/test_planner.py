"""The planner against the paper, the differential-flatness oracle and physical invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.examples import EXAMPLES, mission_with, planned
from uktool.mission.load import load_mission
from uktool.planning.dynamics import cases
from uktool.planning.dynamics.generated import diff_drive_coast
from uktool.planning.dynamics.integrate import dop853, scipy_solve
from uktool.planning.planner import build_case, build_path, build_speed_law, plan


def test_paper_case_matches_section_4():
    prof = planned("circle")
    assert np.abs(prof.right.speed_mps - 0.125).max() <= 1e-9  # wheel 1, outer
    assert np.abs(prof.left.speed_mps - 0.075).max() <= 1e-9  # wheel 2, inner
    assert prof.lap_time_s == pytest.approx(2 * math.pi / 0.25, abs=1e-6)
    assert np.abs(prof.residual_pos).max() <= 1e-9
    assert np.abs(prof.residual_vel).max() <= 1e-9
    assert prof.duration_s == pytest.approx(26.0, abs=1e-12)
    assert len(prof.t) == 2601 and np.allclose(np.diff(prof.t), 0.01)
    assert np.allclose(prof.right.rate_radps, 0.125 / 0.0325, atol=1e-7)
    assert prof.feasible and prof.left.torque_nm is None


def test_paper_wheel_assignment_follows_the_mission():
    # Wheel 1 outer on a counter-clockwise circle is the right wheel of a robot driving forward;
    # calling it the left wheel means the same motion is a robot reversing round the circle.
    prof = plan(mission_with("circle", robot__wheel1="left"))
    assert np.abs(prof.left.speed_mps + 0.125).max() <= 1e-9
    assert np.abs(prof.right.speed_mps + 0.075).max() <= 1e-9


# The closed-form wheel speeds v ± ω l/2 along the planned path position s(t).
def _flatness(name):
    mission = load_mission(EXAMPLES / f"{name}.yaml")
    path = build_path(mission.path)
    law = build_speed_law(mission, path)
    prof = planned(name)
    d = path.derivs_v(prof.q[:, 5])
    px1, px2, py1, py2 = d[:, 1], d[:, 2], d[:, 6], d[:, 7]
    kappa = (px1 * py2 - py1 * px2) / np.hypot(px1, py1) ** 3
    v = np.array([law.at(t)[0] for t in prof.t])
    half = mission.robot.track_width_m / 2
    return prof, v + kappa * v * half, v - kappa * v * half


@pytest.mark.parametrize("name", ["diff-circle", "ellipse", "figure-eight", "waypoints"])
def test_diff_drive_wheel_speeds_equal_differential_flatness(name):
    prof, right, left = _flatness(name)
    assert np.abs(prof.right.speed_mps - right).max() <= 1e-6
    assert np.abs(prof.left.speed_mps - left).max() <= 1e-6
    assert np.nanmax(np.abs(prof.residual_pos)) <= 1e-8


def test_trapezoid_lap_time_and_rest_at_both_ends():
    prof = planned("diff-circle")
    ramp = 0.15 / 0.2
    lap = ramp + (2 * math.pi * 0.5 - 0.5 * 0.2 * ramp**2) / 0.15
    assert prof.lap_time_s == pytest.approx(lap, abs=1e-6)
    for w in (prof.left, prof.right):
        assert abs(w.speed_mps[0]) < 1e-12 and abs(w.speed_mps[-1]) < 2e-3


def test_figure_eight_is_two_30_s_laps_in_60_s():
    prof = planned("figure-eight")
    assert prof.duration_s == pytest.approx(60.0, abs=1e-9)
    assert prof.lap_time_s == pytest.approx(30.0, abs=1e-6)
    assert prof.feasible
    assert 0.15 <= prof.track_width_m <= 0.2 and prof.wheel_radius_m == 0.03


def test_torques_on_a_line_match_newton():
    m = mission_with("diff-circle", laps=1, path={"kind": "line", "length": 1.0})
    prof = plan(m)
    r, mass, iw, accel = 0.0325, 1.2, 2e-5, 0.2
    ramp = prof.t < 0.75 - 0.02
    expected = iw * accel / r + r * mass * accel / 2
    for w in (prof.left, prof.right):
        assert np.allclose(w.torque_nm[ramp], expected, atol=1e-9)
        cruise = (prof.t > 0.77) & (prof.t < prof.t[-1] - 0.8)
        assert np.abs(w.torque_nm[cruise]).max() < 1e-9
        assert np.allclose(w.accel_mps2[ramp], accel, atol=1e-9)


def test_start_off_the_path_converges_with_baumgarte():
    off = plan(mission_with("circle", initial_state__q=[0.51, 0.25, 0.3, 0.25]))
    start = np.abs(off.residual_pos[0]).max()
    late = np.abs(off.residual_pos[off.t > 20]).max()
    assert start == pytest.approx(0.01, rel=1e-9)
    assert late <= start * 1e-6
    free = plan(
        mission_with(
            "circle", initial_state__q=[0.51, 0.25, 0.3, 0.25], solver={"baumgarte_omega": 0.0}
        )
    )
    assert np.abs(free.residual_pos[free.t > 20]).max() > start * 0.5  # no stabilisation, no decay


def test_paper_model_keeps_energy_when_the_wheels_swing():
    prof = plan(mission_with("circle", initial_state__qd=[0.0, 0.25, 0.0, 0.6]))
    energy = prof.kinetic_energy_j
    assert np.abs(energy / energy[0] - 1).max() <= 1e-9
    assert np.ptp(prof.q[:, 3] - prof.q[:, 1]) > 0.5  # wheel 2 really swings round wheel 1


def test_coasting_diff_drive_keeps_energy():
    params = (1.2, 0.008, 2e-5, 0.0325, 0.16)
    v, w, phi = 0.2, 0.7, 0.3
    y0 = np.array(
        [
            0,
            0,
            phi,
            0,
            0,
            v * math.cos(phi),
            v * math.sin(phi),
            w,
            (v + 0.08 * w) / 0.0325,
            (v - 0.08 * w) / 0.0325,
        ]
    )
    case = cases.Case("coast", diff_drive_coast, params, y0, 1.0, 2.0, 1e-9)
    sol = dop853(case.rhs, 0.0, y0, 30.0, 1e-11, 1e-12)
    y = sol(np.linspace(0, 30, 301))
    energy = diff_drive_coast.kinetic_energy_v(y[:, :5], y[:, 5:], np.zeros((301, 0)), params)[0]
    assert np.abs(energy / energy[0] - 1).max() <= 1e-9


def test_own_dop853_agrees_with_scipy_solve_ivp():
    case, _ = build_case(mission_with("circle", initial_state__q=[0.52, 0.25, 0.28, 0.3]))
    ours = dop853(case.rhs, 0.0, case.y0, 10.0, 1e-11, 1e-12)
    ref = scipy_solve(case.rhs, 0.0, case.y0, 10.0, 1e-11, 1e-12)
    times = np.linspace(0, 10, 101)
    assert np.abs(ours(times) - ref(times)).max() <= 1e-9


def test_plan_with_scipy_solve_ivp_gives_the_same_profile():
    kw = {"initial_state__q": [0.52, 0.25, 0.28, 0.3], "duration": 8.0}
    ours = plan(mission_with("circle", **kw))
    ref = plan(mission_with("circle", solver={"method": "scipy-DOP853"}, **kw))
    assert np.abs(ours.q - ref.q).max() <= 1e-9
    assert np.abs(ours.right.speed_mps - ref.right.speed_mps).max() <= 1e-9


def test_limits_are_reported_as_violations():
    prof = plan(
        mission_with("diff-circle", robot__max_wheel_speed=0.16, robot__max_wheel_accel=0.21)
    )
    found = {(v.wheel, v.quantity) for v in prof.violations}
    assert found == {("right", "speed"), ("right", "accel")}
    speed = next(v for v in prof.violations if v.quantity == "speed")
    assert speed.value == pytest.approx(0.15 * (1 + 0.08 / 0.5), abs=1e-6)
    # The right wheel passes 0.16 m/s during the ramp: v (1 + l/2R) = 0.16 at t = v/0.2.
    assert speed.t_s == pytest.approx(0.16 / 1.16 / 0.2, abs=0.011)
    assert not prof.feasible
