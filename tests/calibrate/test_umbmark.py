"""UMBmark: the exact square model, the error angles' signs in the truth frame, the round trip."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from uktool.calibrate import umbmark as um
from uktool.calibrate.umbmark import Geometry
from uktool.errors import InputError

R_M = 0.0325  # the project's nominal wheel radius and track
B_M = 0.2
NOMINAL = Geometry(R_M, R_M, B_M)
SIDE_M = 1.0
STRAIGHT_M = 2.0


# A true geometry from per-wheel radius factors and a track factor on a nominal one.
def true_geometry(left: float, right: float, track: float, nominal: Geometry = NOMINAL) -> Geometry:
    return Geometry(
        nominal.wheel_radius_left_m * left,
        nominal.wheel_radius_right_m * right,
        nominal.track_width_m * track,
    )


# The Ed and Eb a true geometry has by definition (Eb relative to the mean radius factor).
def true_ratios(nominal: Geometry, true: Geometry) -> tuple[float, float, float]:
    f_left = true.wheel_radius_left_m / nominal.wheel_radius_left_m
    f_right = true.wheel_radius_right_m / nominal.wheel_radius_right_m
    mean = (f_left + f_right) / 2
    return f_right / f_left, true.track_width_m / nominal.track_width_m / mean, mean


# The simulated end (x_m, y_m) of one square.
def end_of(direction: um.Direction, nominal: Geometry, true: Geometry) -> tuple[float, float]:
    pose = um.simulate_square(SIDE_M, direction, nominal, true)
    return pose.x_m, pose.y_m


# UMBmark on simulated runs (noise-free: one run per direction is the cluster centre).
def mark_of(nominal: Geometry, true: Geometry, runs: int = 1) -> um.Umbmark:
    cw, ccw = end_of("cw", nominal, true), end_of("ccw", nominal, true)
    return um.umbmark([cw] * runs, [ccw] * runs, SIDE_M, nominal)


CASES = {
    "right +2 %": (1.0, 1.02, 1.0),
    "left -1.5 %, right +1 %": (0.985, 1.01, 1.0),
    "track +3 %": (1.0, 1.0, 1.03),
    "track -2.5 %, right +1 %": (1.0, 1.01, 0.975),
}
LOOP_CASES = {
    **CASES,
    "scale +0.8 %, right +0.5 %, track +1 %": (1.008, 1.013, 1.01),
}
UNEQUAL = Geometry(0.0320, 0.0330, 0.21)  # a nominal robot whose wheels differ by design


# --- the exact model ------------------------------------------------------------------------


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_a_perfect_robot_ends_where_it_started(direction):
    for g in (NOMINAL, UNEQUAL):
        end = um.simulate_square(SIDE_M, direction, g, g)
        assert (end.x_m, end.y_m, end.heading_rad) == pytest.approx((0, 0, 0), abs=1e-12)


def test_turns_of_60_degrees_end_at_the_closed_form():
    # Track 1.5 × nominal: each commanded 90° turn turns 90° / 1.5 = 60°, the legs are straight.
    # By hand: legs at 0°, 60°, 120°, 180° sum to L (1 + 1/2 - 1/2 - 1, √3/2 + √3/2 + 0) =
    # (0, √3 L); the heading ends at 240° = -120°. Turning right mirrors it in x.
    true = true_geometry(1.0, 1.0, 1.5)
    ccw = um.simulate_square(SIDE_M, "ccw", NOMINAL, true)
    cw = um.simulate_square(SIDE_M, "cw", NOMINAL, true)
    root3 = math.sqrt(3)
    assert (ccw.x_m, ccw.y_m, ccw.heading_rad) == pytest.approx(
        (0, root3 * SIDE_M, -2 * math.pi / 3), abs=1e-12
    )
    assert (cw.x_m, cw.y_m, cw.heading_rad) == pytest.approx(
        (0, -root3 * SIDE_M, 2 * math.pi / 3), abs=1e-12
    )


@pytest.mark.parametrize("track", [1.03, 0.975])
def test_a_track_error_only_square_is_four_straight_legs_at_turned_headings(track):
    # With equal true radii the legs are straight, of length L, and each turn is ±90° / Eb.
    true = true_geometry(1.0, 1.0, track)
    directions: tuple[tuple[um.Direction, int], ...] = (("ccw", 1), ("cw", -1))
    for direction, sign in directions:
        turn = sign * math.pi / 2 / track
        x = sum(SIDE_M * math.cos(k * turn) for k in range(4))
        y = sum(SIDE_M * math.sin(k * turn) for k in range(4))
        end = um.simulate_square(SIDE_M, direction, NOMINAL, true)
        heading = math.remainder(4 * turn, 2 * math.pi)
        assert (end.x_m, end.y_m, end.heading_rad) == pytest.approx((x, y, heading), abs=1e-12)


def test_a_straight_with_a_larger_right_wheel_is_the_circular_arc():
    # Right wheel 1 + e: the wheels travel L and L (1 + e), the heading turns L e / b and the
    # midpoint follows a circle of radius L (1 + e/2) / (L e / b) centred to the left.
    e = 0.02
    true = true_geometry(1.0, 1.0 + e, 1.0)
    turn = STRAIGHT_M * e / B_M
    radius = STRAIGHT_M * (1 + e / 2) / turn
    end = um.simulate_straight(STRAIGHT_M, NOMINAL, true)
    expected = (radius * math.sin(turn), radius * (1 - math.cos(turn)), turn)
    assert (end.x_m, end.y_m, end.heading_rad) == pytest.approx(expected, abs=1e-12)
    # e = π b / (2 L) makes a quarter circle: it ends at (R, R) facing +y.
    quarter = um.simulate_straight(STRAIGHT_M, NOMINAL, true_geometry(1, 1 + math.pi * 0.05, 1))
    r = STRAIGHT_M * (1 + math.pi * 0.025) / (math.pi / 2)
    assert (quarter.x_m, quarter.y_m, quarter.heading_rad) == pytest.approx(
        (r, r, math.pi / 2), abs=1e-12
    )


def test_a_turn_on_the_spot_with_unequal_true_wheels_turns_by_the_mean_factor():
    # Left wheel 0.99, right 1.01: a 90° command turns (π/2) × mean factor / track factor and the
    # midpoint moves along a tiny arc (the wheels' travel differs by (π/4) b × 0.02).
    true = true_geometry(0.99, 1.01, 1.02)
    left, right = um.turn_angles_rad(math.pi / 2, NOMINAL)
    assert (left, right) == pytest.approx((-math.pi / 4 * B_M / R_M, math.pi / 4 * B_M / R_M))
    pose = um._drive(um.Pose(0, 0, 0), left, right, true)
    assert pose.heading_rad == pytest.approx(math.pi / 2 / 1.02)
    arc = math.pi / 8 * B_M * 0.02  # (sL + sR) / 2; the chord is arc × sin(turn/2) / (turn/2)
    half = pose.heading_rad / 2
    assert math.hypot(pose.x_m, pose.y_m) == pytest.approx(arc * math.sin(half) / half, rel=1e-9)


def test_small_errors_move_the_ends_along_the_first_order_diagonals():
    # ccw end = 2 L (beta - alpha) (1, -1), cw end = -2 L (beta + alpha) (1, 1); the neglected
    # terms are second order: below L (4 phi)^2, the square of the heading error accumulated
    # over the four corners, phi = |alpha| + |beta| being the per-corner heading error.
    true = true_geometry(0.9999, 1.0001, 1.0002)
    _, eb, _ = true_ratios(NOMINAL, true)
    beta = (
        SIDE_M * (true.wheel_radius_right_m - true.wheel_radius_left_m) / R_M / true.track_width_m
    )
    alpha = math.pi / 2 * (1 - 1 / eb)
    phi = abs(alpha) + abs(beta)
    tol = SIDE_M * (4 * phi) ** 2
    ccw, cw = end_of("ccw", NOMINAL, true), end_of("cw", NOMINAL, true)
    d_ccw, d_cw = 2 * SIDE_M * (beta - alpha), -2 * SIDE_M * (beta + alpha)
    assert ccw == pytest.approx((d_ccw, -d_ccw), abs=tol)
    assert cw == pytest.approx((d_cw, d_cw), abs=tol)
    assert tol < 0.05 * max(abs(d_ccw), abs(d_cw))  # the check means something


# --- the error angles and their signs -------------------------------------------------------


def test_the_published_x_formulas_hold_as_printed_in_the_truth_frame():
    cw, ccw = (-0.12, -0.05), (0.08, -0.03)
    alpha, beta = um.error_angles(cw, ccw, SIDE_M, "x")
    assert alpha == pytest.approx((cw[0] + ccw[0]) / (-4 * SIDE_M))
    assert beta == pytest.approx((cw[0] - ccw[0]) / (-4 * SIDE_M))
    alpha_y, beta_y = um.error_angles(cw, ccw, SIDE_M, "y")
    both = um.error_angles(cw, ccw, SIDE_M)
    assert both == pytest.approx(((alpha + alpha_y) / 2, (beta + beta_y) / 2))


@pytest.mark.parametrize("coordinates", ["x", "y", "xy"])
def test_each_errors_sign_in_the_truth_frame(coordinates):
    # A wider true track turns less than 90° (alpha > 0, Eb > 1); a larger right wheel curves
    # the legs to the left (beta > 0, Ed > 1).
    wide = true_geometry(1.0, 1.0, 1.01)
    cw, ccw = end_of("cw", NOMINAL, wide), end_of("ccw", NOMINAL, wide)
    a, b = um.error_angles(cw, ccw, SIDE_M, coordinates)
    assert a == pytest.approx(math.pi / 2 * (1 - 1 / 1.01), rel=0.05) and abs(b) < 1e-12
    # beta = L × 0.005 / b = 0.025 rad to first order (5 %: second-order terms of a few beta);
    # the mean radius is 0.25 % larger too, so the turns overshoot: alpha ~ -0.004 rad.
    right = true_geometry(1.0, 1.005, 1.0)
    cw, ccw = end_of("cw", NOMINAL, right), end_of("ccw", NOMINAL, right)
    a, b = um.error_angles(cw, ccw, SIDE_M, coordinates)
    assert b == pytest.approx(SIDE_M * 0.005 / B_M, rel=0.05) and -0.2 * b < a < 0


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("nominal", [NOMINAL, UNEQUAL], ids=["equal", "unequal"])
def test_umbmark_recovers_ed_and_eb_to_first_order(name, nominal):
    true = true_geometry(*CASES[name], nominal=nominal)
    ed, eb, _ = true_ratios(nominal, true)
    mark = mark_of(nominal, true)
    # One round: the error is second order in phi = |alpha| + |beta| (rad per corner). Over
    # these cases it stays below 0.35 phi^2 in Eb and 0.35 (b/L) phi^2 in Ed (Ed - 1 is b/L
    # times beta); 0.5 leaves a margin. For the curving cases phi is 0.1..0.13 rad: Eb to ~0.5 %.
    phi2 = (abs(mark.alpha_rad) + abs(mark.beta_rad)) ** 2
    assert mark.ed == pytest.approx(ed, abs=0.5 * nominal.track_width_m / SIDE_M * phi2)
    assert mark.eb == pytest.approx(eb, abs=0.5 * phi2)
    assert (mark.ed > 1) == (ed > 1 + 1e-9) and (mark.eb > 1) == (eb > 1)
    assert mark.e_max_syst_m == pytest.approx(max(mark.cw.distance_m, mark.ccw.distance_m))
    assert mark.cw.spread_m == 0 and mark.ccw.spread_m == 0
    assert "ccw: one run only: its spread (the random error) is unknown" in mark.warnings


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("nominal", [NOMINAL, UNEQUAL], ids=["equal", "unequal"])
def test_refine_solves_the_exact_model(name, nominal):
    true = true_geometry(*CASES[name], nominal=nominal)
    ed, eb, mean = true_ratios(nominal, true)
    fit = um.refine(mark_of(nominal, true, runs=3), nominal, es=mean)
    # Noise-free ends and the right scale: only rounding and the solver's tolerance remain.
    assert (fit.ed, fit.eb) == pytest.approx((ed, eb), abs=1e-9)
    assert fit.residual_m < 1e-12 and fit.iterations <= 6


def test_beta_zero_means_equal_diameters_and_an_infinite_radius():
    mark = um.umbmark([(-0.1, -0.1)] * 2, [(-0.1, 0.1)] * 2, SIDE_M, NOMINAL)
    assert mark.beta_rad == 0 and mark.radius_m == math.inf and mark.ed == 1
    assert mark.alpha_rad == pytest.approx(0.05) and mark.eb == pytest.approx(
        (math.pi / 2) / (math.pi / 2 - 0.05)
    )
    assert um.diameter_ratio(0.0, SIDE_M, B_M) == 1 and um.curve_radius_m(0.0, SIDE_M) == math.inf
    # Away from zero the R-free form equals the published (R + b/2) / (R - b/2).
    r = um.curve_radius_m(0.03, SIDE_M)
    assert r == pytest.approx(SIDE_M / 2 / math.sin(0.015))
    assert um.diameter_ratio(0.03, SIDE_M, B_M) == pytest.approx((r + B_M / 2) / (r - B_M / 2))


def test_clusters_give_centres_spreads_and_the_systematic_error():
    cw = [(-0.10, -0.08), (-0.12, -0.08), (-0.11, -0.06), (-0.11, -0.10)]
    ccw = [(0.05, -0.02), (0.07, -0.04), (0.06, -0.03)]
    mark = um.umbmark(cw, ccw, SIDE_M, NOMINAL)
    assert (mark.cw.x_m, mark.cw.y_m, mark.cw.runs) == pytest.approx((-0.11, -0.08, 4))
    assert mark.cw.spread_m == pytest.approx(math.sqrt((0.01**2 * 2 + 0.02**2 * 2) / 4))
    assert mark.ccw.spread_m == pytest.approx(math.sqrt(2 * (0.01**2 + 0.01**2) / 3))
    assert mark.e_max_syst_m == pytest.approx(math.hypot(-0.11, -0.08))
    assert mark.warnings == ("4 cw runs but 3 ccw runs: the clusters weigh unequally",)


# --- the correction and the round trip --------------------------------------------------------


def test_the_factor_that_grows_with_ed_is_the_right_wheels():
    left, right = um.wheel_factors(1.02)
    assert right / left == pytest.approx(1.02) and (left + right) / 2 == pytest.approx(1)
    g = um.corrected(UNEQUAL, 1.02, 1.03, 1.01)
    assert g.wheel_radius_left_m == pytest.approx(UNEQUAL.wheel_radius_left_m * left * 1.01)
    assert g.wheel_radius_right_m == pytest.approx(UNEQUAL.wheel_radius_right_m * right * 1.01)
    assert g.track_width_m == pytest.approx(UNEQUAL.track_width_m * 1.03 * 1.01)


# The calibrated geometry from squares and a straight, one round or refined.
def calibrate(nominal: Geometry, true: Geometry, refined: bool) -> Geometry:
    mark = mark_of(nominal, true, runs=5)
    ed, eb = mark.ed, mark.eb
    if refined:  # the scale is not known yet: 1 (the ends scale with it, a second-order effect)
        first = um.refine(mark, nominal)
        ed, eb = first.ed, first.eb
    # The straight is run with the Ed-corrected radii so that it is straight and the measured
    # start-to-end distance is the arc length (a chord shorter by turn^2 / 24 otherwise).
    straight = um.simulate_straight(STRAIGHT_M, um.corrected(nominal, ed, eb), true)
    es = um.scale_from_straight(STRAIGHT_M, math.hypot(straight.x_m, straight.y_m))
    if refined:
        fit = um.refine(mark, nominal, es)
        ed, eb = fit.ed, fit.eb
    return um.corrected(nominal, ed, eb, es)


# Largest relative errors (radius, track) of a calibrated geometry against the true one.
def relative_errors(got: Geometry, true: Geometry) -> tuple[float, float]:
    radius = max(
        abs(got.wheel_radius_left_m / true.wheel_radius_left_m - 1),
        abs(got.wheel_radius_right_m / true.wheel_radius_right_m - 1),
    )
    return radius, abs(got.track_width_m / true.track_width_m - 1)


# Largest end distance of the two squares.
def square_error_m(nominal: Geometry, true: Geometry) -> float:
    return max(math.hypot(*end_of(d, nominal, true)) for d in ("cw", "ccw"))


@pytest.mark.parametrize("name", LOOP_CASES)
def test_the_refined_round_trip_gives_back_the_true_geometry(name):
    true = true_geometry(*LOOP_CASES[name])
    got = calibrate(NOMINAL, true, refined=True)
    # Left: the straight run is done with the ratio refined at scale 1, off by d ~ (Es - 1)
    # (Ed - 1) <= 2e-4. The wheels' mean travel is then off by d (Ed - 1) / 4 <= 1e-6 (the mean
    # of the factors is kept only at the true Ed; the chord's shortening, (2e-3 rad)^2 / 24 ~
    # 2e-7, is smaller). Es carries it into all three lengths; allow 2e-6.
    radius, track = relative_errors(got, true)
    assert radius < 2e-6 and track < 2e-6
    assert square_error_m(got, true) < 1e-3 * square_error_m(NOMINAL, true)


@pytest.mark.parametrize("name", LOOP_CASES)
def test_one_round_gets_the_square_ten_times_closer(name):
    true = true_geometry(*LOOP_CASES[name])
    got = calibrate(NOMINAL, true, refined=False)
    radius, track = relative_errors(got, true)
    # One round's second-order error: on these cases up to 0.05 % in the radii and 0.5 % in the
    # track (the curving cases, 0.1 rad per leg); the track-only case is within 0.1 %.
    assert radius < 5e-4 and track < 5e-3
    if name == "track +3 %":
        assert track < 1e-3
    assert square_error_m(got, true) < 0.1 * square_error_m(NOMINAL, true)


# --- the refusals ---------------------------------------------------------------------------


# The InputError a call raises, for its field and message.
def refusal(call, *args, **kwargs) -> InputError:
    with pytest.raises(InputError) as info:
        call(*args, **kwargs)
    assert "\n" not in str(info.value)
    return info.value


GOOD = [(-0.1, -0.08), (-0.11, -0.09)]


def test_a_direction_without_runs_is_refused():
    e = refusal(um.umbmark, [], GOOD, SIDE_M, NOMINAL)
    assert e.field == "cw" and "at least one run" in e.problem
    assert refusal(um.umbmark, GOOD, [], SIDE_M, NOMINAL).field == "ccw"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_position_is_refused_by_field(bad):
    ccw = [(0.05, -0.02), (0.06, -0.03), (0.05, -0.02), (bad, -0.03)]
    e = refusal(um.umbmark, GOOD, ccw, SIDE_M, NOMINAL, source="runs.yaml")
    assert (e.source, e.field) == ("runs.yaml", "ccw[3].x_m") and repr(bad) in e.problem


def test_an_end_in_millimetres_or_from_a_failed_run_is_refused():
    e = refusal(um.umbmark, [(-0.1, -0.08), (-0.1, -85.0)], GOOD, SIDE_M, NOMINAL)
    assert e.field == "cw[1].y_m" and "-85" in e.problem and "mm rather than m" in e.problem
    e = refusal(um.umbmark, GOOD, [(0.7, -0.02)], SIDE_M, NOMINAL)
    assert e.field == "ccw[0].x_m" and "0.7" in e.problem and "did the run fail" in e.problem
    assert refusal(um.umbmark, GOOD, [(0.1,)], SIDE_M, NOMINAL).field == "ccw[0]"


def test_a_cluster_dominated_by_random_error_is_refused():
    # Centre (-0.1, -0.08), 128 mm from the start; the runs 100 mm from it: spread > 0.5 × 128.
    wide = [(0.0, -0.08), (-0.2, -0.08), (-0.1, 0.02), (-0.1, -0.18)]
    e = refusal(um.umbmark, wide, GOOD, SIDE_M, NOMINAL)
    assert e.field == "cw" and "100.0 mm" in e.problem and "128.1 mm" in e.problem


def test_a_centre_within_the_floor_is_accepted_with_a_warning():
    # 2 mm from the start with a 3 mm spread: no systematic error to speak of, not a refusal.
    near = [(0.005, 0.0), (-0.001, 0.0), (0.002, 0.003), (0.002, -0.003)]
    mark = um.umbmark(near, GOOD, SIDE_M, NOMINAL)
    assert any("within 5 mm" in w and w.startswith("cw:") for w in mark.warnings)


def test_an_implausible_ratio_is_refused():
    # A track as wide as the side makes Ed = (1 + q) / (1 - q) with q = b sin(beta/2) / L large.
    wide_robot = replace(NOMINAL, track_width_m=0.6)
    e = refusal(um.umbmark, [(-0.2, -0.2)], [(0.2, -0.2)], 0.5, wide_robot)
    assert e.field == "ed" and "1.27" in e.problem and "0.8..1.25" in e.problem
    # Eb cannot leave the range within END_SHARE; refine's solution can: a track 30 % wide.
    true = true_geometry(1.0, 1.0, 1.3)
    centre = um.Cluster(1, *end_of("cw", NOMINAL, true), 0.3, 0.0)
    other = um.Cluster(1, *end_of("ccw", NOMINAL, true), 0.3, 0.0)
    mark = um.Umbmark(SIDE_M, centre, other, 0.3, 0.0, math.inf, 1.0, 1.2, 0.3, ())
    assert refusal(um.refine, mark, NOMINAL).field == "eb"


def test_bad_side_and_nominal_geometry_are_refused():
    assert refusal(um.umbmark, GOOD, GOOD, 0.0, NOMINAL).field == "side_m"
    bad = replace(NOMINAL, wheel_radius_right_m=math.nan)
    assert refusal(um.umbmark, GOOD, GOOD, SIDE_M, bad).field == "nominal.wheel_radius_right_m"


def test_the_straight_runs_scale_and_its_refusals():
    assert um.scale_from_straight(2.0, 2.016) == pytest.approx(1.008)
    e = refusal(um.scale_from_straight, 2.0, 2016.0)
    assert e.field == "measured_m" and "mm rather than m" in e.problem
    assert refusal(um.scale_from_straight, 2.0, 3.0).field == "es"
    assert refusal(um.scale_from_straight, 0.0, 2.0).field == "commanded_m"
    assert refusal(um.scale_from_straight, 2.0, -2.0).field == "measured_m"
