"""UMBmark: a differential-drive robot's systematic odometry errors from squares driven both ways.

The test (Borenstein & Feng, 1996, "Measurement and correction of systematic odometry errors in
mobile robots"): the robot drives a square of side L, four times (straight L, then turn 90° on
the spot), n times turning left ("ccw") and n times turning right ("cw"). With a perfect geometry
it ends where it started; the measured end positions give the two systematic errors:

    alpha  the turn error: each commanded 90° turn actually turns 90° - alpha (the true track,
           relative to the mean wheel radius, is wider than believed when alpha > 0);
    beta   the curvature error: each straight leg actually curves, turning the heading by beta
           (counter-clockwise positive), because the wheels' diameters differ.

Frame (the truth frame): origin at the start pose, x forward along the initial heading, y to the
robot's left, heading counter-clockwise positive, metres. Unequal diameters and the turn error
move the ends, to first order in alpha and beta, along fixed diagonals:

    ccw end = 2 L (beta - alpha) * (+1, -1)        cw end = -2 L (beta + alpha) * (+1, +1)

(the four legs' heading errors are k (beta -/+ alpha) + beta / 2 for leg k = 0..3, each moving
the end sideways by L times it). So, from the centres of gravity (x, y) of the two clusters:

    from x (the published formulas, as printed):  alpha = (x_cw + x_ccw) / (-4 L)
                                                  beta  = (x_cw - x_ccw) / (-4 L)
    from y:                                       alpha = (y_ccw - y_cw) / (4 L)
                                                  beta  = (y_cw + y_ccw) / (-4 L)

In this frame x and y are equally sensitive (2 L per radian), so neither conditions the problem
better; `umbmark` uses both: the least-squares solution of the four equations, which is the mean
of the x and y estimates (the design's columns are orthogonal and of equal length). It halves
the variance of measurement noise and cancels part of the second-order terms (for a track 3 %
wide on a 1 m square, the Eb error is -0.15 % from x alone, +0.27 % from y alone, +0.06 % from
both). Then, with b the nominal track:

    R  = (L / 2) / sin(beta / 2)                   the legs' radius of curvature (signed)
    Ed = (R + b / 2) / (R - b / 2) = (1 + q) / (1 - q),  q = b sin(beta / 2) / L   (1 at beta = 0)
    Eb = (pi / 2) / (pi / 2 - alpha)

Ed is the true diameter ratio right / left over the believed one. Eb is the true track over the
believed one, both taken relative to the mean wheel radius (a square only sees the track over
the radius): Eb = (b_true / b_nominal) / Es. Es, the common scale (true over commanded distance),
comes from a straight run.

The effective geometry (`corrected`): the left radius times 2 / (Ed + 1), the right radius times
2 / (1 / Ed + 1) (their ratio changes by Ed, their mean is kept), the track times Eb, and all
three times Es. The paper prints these two factors with the sides the other way round (c_L =
2 / (1/Ed + 1), c_R = 2 / (Ed + 1)); with Ed = D_R / D_L as defined here the factor that grows
with Ed belongs to the right wheel, which the round trip in the tests checks. Es scales the track
as well as the radii, because the squares fixed the track relative to the radius.

The first-order formulas are one round. Their error is second order in the per-corner heading
errors (up to about 0.3 (|alpha| + |beta|)^2 in Eb): a 2 % diameter difference on a 1 m square
with a 0.2 m track curves each leg by 0.1 rad and leaves Eb 0.36 % off. `refine` removes it: a
Gauss-Newton solve of the exact model (`simulate_square`) for the Ed and Eb whose simulated
cluster centres match the measured ones (least squares over the four coordinates). The square's
ends scale with Es (the whole path does), so refine takes it: the order is squares, umbmark,
refine at Es = 1, a straight with those radii, scale_from_straight, refine at that Es.

The exact model: each segment's wheels turn in a constant ratio without slipping, so the
midpoint between the wheels follows a circular arc: the wheels' contact points travel sL and sR
(wheel angle times true radius), the heading turns (sR - sL) / b_true and the arc length is
(sR + sL) / 2. The wheel angles are the nominal geometry's: L / r for a straight leg; -(pi/4)
b / r_L and +(pi/4) b / r_R for a left turn of 90° (the signs swapped for a right turn).

Consistency checks raise InputError: no run in a direction, a non-finite value, an end farther
than END_SHARE L from the start in x or y (farther than L: probably millimetres), a cluster whose
spread exceeds SPREAD_SHARE times its centre's distance from the start when that distance is
above CENTRE_FLOOR_M (the random error dominates the systematic one; a centre within the floor
is accepted with a warning), and an Ed or Eb outside PLAUSIBLE. Unequal run counts and single
runs are warnings. END_SHARE is 0.5 rather than the 0.2 one might expect: with a 0.2 m track a 2 %
diameter difference already ends a 1 m square 0.26 m off in y.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from uktool.errors import InputError

Direction = Literal["cw", "ccw"]
Coordinates = Literal["x", "y", "xy"]

END_SHARE = 0.5  # an end farther than this share of the side from the start (in x or y) refused
SPREAD_SHARE = 0.5  # a cluster's rms spread above this share of its centre's distance: refused
CENTRE_FLOOR_M = 0.005  # a centre nearer the start than this: at the measurement's noise level
PLAUSIBLE = (0.8, 1.25)  # the range of Ed, Eb and Es accepted
MAX_ITERATIONS = 30  # Gauss-Newton steps refine takes at most (it needs 3 or 4)
STEP_TOLERANCE = 1e-12  # refine stops when Ed and Eb move less than this
DIFF_STEP = 1e-6  # central-difference step for the Jacobian (in Ed and Eb)


@dataclass(frozen=True)
class Geometry:
    """A differential-drive robot's wheel radii and track (wheel spacing)."""

    wheel_radius_left_m: float
    wheel_radius_right_m: float
    track_width_m: float


@dataclass(frozen=True)
class Pose:
    """A pose in the truth frame; heading wrapped to [-pi, pi]."""

    x_m: float
    y_m: float
    heading_rad: float


@dataclass(frozen=True)
class Cluster:
    """The end positions of the runs in one direction."""

    runs: int
    x_m: float  # centre of gravity
    y_m: float
    distance_m: float  # the centre's distance from the start (r_cg)
    spread_m: float  # rms distance of the runs from the centre


@dataclass(frozen=True)
class Umbmark:
    """The UMBmark result (first-order formulas, one round)."""

    side_m: float
    cw: Cluster
    ccw: Cluster
    alpha_rad: float  # turn error: each 90° turn is 90° - alpha
    beta_rad: float  # curvature error: each leg turns the heading by beta (ccw positive)
    radius_m: float  # the legs' signed radius of curvature R, math.inf when beta = 0
    ed: float  # true diameter ratio right / left, relative to the nominal ratio
    eb: float  # true track relative to the nominal, both relative to the mean wheel radius
    e_max_syst_m: float  # max(r_cg cw, r_cg ccw): the systematic error before correction
    warnings: tuple[str, ...]


@dataclass(frozen=True)
class Refined:
    """Ed and Eb that make the exact model reproduce the measured cluster centres."""

    ed: float
    eb: float
    es: float  # the scale the model was given
    iterations: int
    residual_m: float  # rms over the four centre coordinates of model minus measurement


# Wrap an angle to [-pi, pi].
def _wrap_rad(angle_rad: float) -> float:
    return math.remainder(angle_rad, 2 * math.pi)


# The pose after the wheels' contact points travel left_m and right_m in constant ratio: an arc.
def _arc(pose: Pose, left_m: float, right_m: float, track_m: float) -> Pose:
    turn_rad = (right_m - left_m) / track_m
    chord_m = (left_m + right_m) / 2 * float(np.sinc(turn_rad / (2 * math.pi)))
    mid_rad = pose.heading_rad + turn_rad / 2
    return Pose(
        pose.x_m + chord_m * math.cos(mid_rad),
        pose.y_m + chord_m * math.sin(mid_rad),
        pose.heading_rad + turn_rad,
    )


# The pose after the wheels turn by left_rad and right_rad (constant ratio) on the true robot.
def _drive(pose: Pose, left_rad: float, right_rad: float, true: Geometry) -> Pose:
    return _arc(
        pose,
        left_rad * true.wheel_radius_left_m,
        right_rad * true.wheel_radius_right_m,
        true.track_width_m,
    )


# Wheel angles (left, right) the nominal geometry commands for a straight of length_m.
def straight_angles_rad(length_m: float, nominal: Geometry) -> tuple[float, float]:
    return length_m / nominal.wheel_radius_left_m, length_m / nominal.wheel_radius_right_m


# Wheel angles (left, right) the nominal geometry commands for a turn on the spot (ccw positive).
def turn_angles_rad(turn_rad: float, nominal: Geometry) -> tuple[float, float]:
    half_arc_m = turn_rad * nominal.track_width_m / 2
    return -half_arc_m / nominal.wheel_radius_left_m, half_arc_m / nominal.wheel_radius_right_m


# The true end pose of a straight of length_m commanded with the nominal geometry.
def simulate_straight(length_m: float, nominal: Geometry, true: Geometry) -> Pose:
    end = _drive(Pose(0.0, 0.0, 0.0), *straight_angles_rad(length_m, nominal), true)
    return Pose(end.x_m, end.y_m, _wrap_rad(end.heading_rad))


# The true end pose of a square of side_m (4 × straight, turn 90°) commanded with the nominal.
def simulate_square(side_m: float, direction: Direction, nominal: Geometry, true: Geometry) -> Pose:
    if direction not in ("cw", "ccw"):
        raise ValueError(f"direction must be 'cw' or 'ccw', not {direction!r}")
    turn_rad = math.pi / 2 if direction == "ccw" else -math.pi / 2
    leg, corner = straight_angles_rad(side_m, nominal), turn_angles_rad(turn_rad, nominal)
    pose = Pose(0.0, 0.0, 0.0)
    for _ in range(4):
        pose = _drive(_drive(pose, *leg, true), *corner, true)
    return Pose(pose.x_m, pose.y_m, _wrap_rad(pose.heading_rad))


# alpha and beta (rad) from the cluster centres (x_m, y_m): the published x formulas, y, or both.
def error_angles(
    cw: tuple[float, float],
    ccw: tuple[float, float],
    side_m: float,
    coordinates: Coordinates = "xy",
) -> tuple[float, float]:
    (x_cw, y_cw), (x_ccw, y_ccw) = cw, ccw
    from_x = ((x_cw + x_ccw) / (-4 * side_m), (x_cw - x_ccw) / (-4 * side_m))
    from_y = ((y_ccw - y_cw) / (4 * side_m), (y_cw + y_ccw) / (-4 * side_m))
    if coordinates == "x":
        return from_x
    if coordinates == "y":
        return from_y
    return (from_x[0] + from_y[0]) / 2, (from_x[1] + from_y[1]) / 2


# The legs' signed radius of curvature R = (L/2) / sin(beta/2); math.inf when beta is 0.
def curve_radius_m(beta_rad: float, side_m: float) -> float:
    half_sin = math.sin(beta_rad / 2)
    return math.inf if half_sin == 0.0 else side_m / 2 / half_sin


# Ed = (R + b/2) / (R - b/2), written without R so that beta = 0 gives 1.
def diameter_ratio(beta_rad: float, side_m: float, track_width_m: float) -> float:
    q = track_width_m * math.sin(beta_rad / 2) / side_m
    return (1 + q) / (1 - q)


# Eb = (pi/2) / (pi/2 - alpha).
def track_ratio(alpha_rad: float) -> float:
    return (math.pi / 2) / (math.pi / 2 - alpha_rad)


# Factors (left, right) on the nominal radii that change their ratio by Ed and keep their mean.
def wheel_factors(ed: float) -> tuple[float, float]:
    return 2 / (ed + 1), 2 / (1 / ed + 1)


# A number's check: finite (and positive when asked); InputError naming the field otherwise.
def _finite(value: float, source: str, field: str, positive: bool = False) -> float:
    if not math.isfinite(value) or (positive and value <= 0):
        need = "a finite number > 0" if positive else "a finite number"
        raise InputError(source, field, f"must be {need}, not {value!r}")
    return float(value)


# A ratio's check: within PLAUSIBLE, else InputError naming it.
def plausible(value: float, source: str, field: str) -> float:
    low, high = PLAUSIBLE
    if not (low <= value <= high):
        raise InputError(
            source, field, f"{value:.4g} is outside the plausible {low}..{high}: check the runs"
        )
    return value


# The nominal geometry's check: every value finite and positive.
def _check_geometry(g: Geometry, source: str, name: str) -> None:
    for field in ("wheel_radius_left_m", "wheel_radius_right_m", "track_width_m"):
        _finite(getattr(g, field), source, f"{name}.{field}", positive=True)


# One run's end coordinate, checked: finite and within END_SHARE of the side.
def _end_coordinate(value: float, side_m: float, source: str, field: str) -> float:
    value = _finite(value, source, field)
    if abs(value) > END_SHARE * side_m:
        hint = ": is this in mm rather than m?" if abs(value) > side_m else ": did the run fail?"
        raise InputError(
            source,
            field,
            f"{value:.4g} m is more than {END_SHARE:.0%} of the {side_m:g} m side from the start"
            + hint,
        )
    return value


# One direction's end positions as an (n, 2) array, every value checked.
def _ends(ends: Sequence[tuple[float, float]], name: str, side_m: float, source: str) -> np.ndarray:
    if len(ends) < 1:
        raise InputError(source, name, "no run: UMBmark needs at least one run in each direction")
    rows = []
    for k, end in enumerate(ends):
        if len(end) != 2:
            raise InputError(source, f"{name}[{k}]", f"expected (x_m, y_m), not {end!r}")
        rows.append(
            [
                _end_coordinate(end[0], side_m, source, f"{name}[{k}].x_m"),
                _end_coordinate(end[1], side_m, source, f"{name}[{k}].y_m"),
            ]
        )
    return np.array(rows, dtype=float)


# A cluster's centre, distance and spread; refused when its random error dominates.
def _cluster(points: np.ndarray, name: str, source: str) -> Cluster:
    centre = points.mean(axis=0)
    distance_m = float(math.hypot(*centre))
    spread_m = float(math.sqrt(np.mean(np.sum((points - centre) ** 2, axis=1))))
    if distance_m > CENTRE_FLOOR_M and spread_m > SPREAD_SHARE * distance_m:
        raise InputError(
            source,
            name,
            f"the runs spread {spread_m * 1000:.1f} mm rms around a centre {distance_m * 1000:.1f}"
            f" mm from the start: the random error dominates (slip? loose measurement?)",
        )
    return Cluster(len(points), float(centre[0]), float(centre[1]), distance_m, spread_m)


# The warnings a valid set of runs still deserves.
def _warnings(cw: Cluster, ccw: Cluster) -> tuple[str, ...]:
    out = []
    if cw.runs != ccw.runs:
        out.append(f"{cw.runs} cw runs but {ccw.runs} ccw runs: the clusters weigh unequally")
    for name, c in (("cw", cw), ("ccw", ccw)):
        if c.runs == 1:
            out.append(f"{name}: one run only: its spread (the random error) is unknown")
        if c.distance_m <= CENTRE_FLOOR_M:
            out.append(
                f"{name}: the centre is {c.distance_m * 1000:.1f} mm from the start, within "
                f"{CENTRE_FLOOR_M * 1000:g} mm: the correction is at the measurement's noise level"
            )
    return tuple(out)


# UMBmark from the measured end positions (x_m, y_m) of the cw and ccw runs (one round).
def umbmark(
    cw_ends: Sequence[tuple[float, float]],
    ccw_ends: Sequence[tuple[float, float]],
    side_m: float,
    nominal: Geometry,
    source: str = "input",
) -> Umbmark:
    side_m = _finite(side_m, source, "side_m", positive=True)
    _check_geometry(nominal, source, "nominal")
    cw = _cluster(_ends(cw_ends, "cw", side_m, source), "cw", source)
    ccw = _cluster(_ends(ccw_ends, "ccw", side_m, source), "ccw", source)
    alpha_rad, beta_rad = error_angles((cw.x_m, cw.y_m), (ccw.x_m, ccw.y_m), side_m)
    ed = plausible(diameter_ratio(beta_rad, side_m, nominal.track_width_m), source, "ed")
    eb = plausible(track_ratio(alpha_rad), source, "eb")
    return Umbmark(
        side_m=side_m,
        cw=cw,
        ccw=ccw,
        alpha_rad=alpha_rad,
        beta_rad=beta_rad,
        radius_m=curve_radius_m(beta_rad, side_m),
        ed=ed,
        eb=eb,
        e_max_syst_m=max(cw.distance_m, ccw.distance_m),
        warnings=_warnings(cw, ccw),
    )


# The effective geometry: radii by the Ed factors, track by Eb, all three by Es.
def corrected(nominal: Geometry, ed: float, eb: float, es: float = 1.0) -> Geometry:
    left, right = wheel_factors(ed)
    return Geometry(
        wheel_radius_left_m=nominal.wheel_radius_left_m * left * es,
        wheel_radius_right_m=nominal.wheel_radius_right_m * right * es,
        track_width_m=nominal.track_width_m * eb * es,
    )


# Es = measured / commanded distance of a straight run (run it with the Ed-corrected radii).
def scale_from_straight(commanded_m: float, measured_m: float, source: str = "input") -> float:
    commanded_m = _finite(commanded_m, source, "commanded_m", positive=True)
    measured_m = _finite(measured_m, source, "measured_m", positive=True)
    es = measured_m / commanded_m
    if es > 100:
        raise InputError(
            source,
            "measured_m",
            f"{measured_m:g} for {commanded_m:g} m: is this in mm rather than m?",
        )
    return plausible(es, source, "es")


# The simulated cluster centres (x, y of cw, then of ccw) for a true geometry given by Ed, Eb, Es.
def _model_centres(side_m: float, nominal: Geometry, p: np.ndarray, es: float) -> np.ndarray:
    true = corrected(nominal, float(p[0]), float(p[1]), es)
    cw = simulate_square(side_m, "cw", nominal, true)
    ccw = simulate_square(side_m, "ccw", nominal, true)
    return np.array([cw.x_m, cw.y_m, ccw.x_m, ccw.y_m])


# The model centres' Jacobian in (Ed, Eb) by central differences.
def _jacobian(side_m: float, nominal: Geometry, p: np.ndarray, es: float) -> np.ndarray:
    columns = []
    for j in range(2):
        step = np.zeros(2)
        step[j] = DIFF_STEP
        high = _model_centres(side_m, nominal, p + step, es)
        low = _model_centres(side_m, nominal, p - step, es)
        columns.append((high - low) / (2 * DIFF_STEP))
    return np.column_stack(columns)


# Ed and Eb of the exact model fitted to the measured centres, starting from UMBmark's.
def refine(mark: Umbmark, nominal: Geometry, es: float = 1.0, source: str = "input") -> Refined:
    es = plausible(_finite(es, source, "es", positive=True), source, "es")
    measured = np.array([mark.cw.x_m, mark.cw.y_m, mark.ccw.x_m, mark.ccw.y_m])
    p = np.array([mark.ed, mark.eb])
    for iteration in range(1, MAX_ITERATIONS + 1):
        residual = _model_centres(mark.side_m, nominal, p, es) - measured
        jacobian = _jacobian(mark.side_m, nominal, p, es)
        step = np.linalg.lstsq(jacobian, -residual, rcond=None)[0]
        p = p + step
        plausible(float(p[0]), source, "ed")
        plausible(float(p[1]), source, "eb")
        if float(np.max(np.abs(step))) < STEP_TOLERANCE:
            final = _model_centres(mark.side_m, nominal, p, es) - measured
            rms_m = float(math.sqrt(np.mean(final**2)))
            return Refined(float(p[0]), float(p[1]), es, iteration, rms_m)
    raise InputError(
        source, "refine", f"the exact model did not converge in {MAX_ITERATIONS} steps"
    )
