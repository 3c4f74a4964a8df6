"""The UMBmark runs as wheel profiles: a square driven clockwise or counter-clockwise, and a
straight run, each from rest to rest with the robot's believed geometry (no planner needed).

A square of side L is four times: straight L, stop, turn 90° on the spot, stop. A straight leg
moves both wheels' contact points by L; a turn moves them by ∓π b / 4 (b the believed track; the
left wheel backwards for a left, "ccw", turn). Each move follows a trapezoidal speed law (or a
triangle when it is too short to reach the cruise speed) and is followed by a pause so that the
wheel loops settle before the next one. Wheel rates are each wheel's speed over its own believed
radius, so what the table commands is what the robot believes a square is: its true geometry is
what the measured end positions then reveal (uktool.calibrate.umbmark).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uktool.planning.motion import Profile, WheelProfile

DIRECTIONS = ("cw", "ccw")


@dataclass(frozen=True)
class RunGeometry:
    """The geometry the robot believes it has (the one its table is compiled with)."""

    wheel_radius_left_m: float
    wheel_radius_right_m: float
    track_width_m: float
    counts_per_rev: int


@dataclass(frozen=True)
class Motion:
    """How fast the runs go: cruise speed and acceleration of a straight leg and of a turn's
    wheels, the pause after each move, and the sample rate of the profile."""

    speed_mps: float = 0.2
    accel_mps2: float = 0.25
    turn_speed_mps: float = 0.1
    turn_accel_mps2: float = 0.2
    pause_s: float = 0.5
    sample_hz: float = 1000.0


# Distance travelled at time t (array) of a rest-to-rest trapezoid over `distance` (>= 0).
def trapezoid_distance(t: np.ndarray, distance: float, speed: float, accel: float) -> np.ndarray:
    if distance <= 0:
        return np.zeros_like(t)
    ramp = speed / accel
    if accel * ramp * ramp >= distance:  # a triangle: never reaches the cruise speed
        ramp = math.sqrt(distance / accel)
        speed = accel * ramp
    cruise = distance / speed - ramp
    total = 2 * ramp + cruise
    t = np.clip(t, 0.0, total)
    up = 0.5 * accel * np.minimum(t, ramp) ** 2
    mid = speed * np.clip(t - ramp, 0.0, cruise)
    down_t = np.clip(t - ramp - cruise, 0.0, ramp)
    down = speed * down_t - 0.5 * accel * down_t**2
    return up + mid + down


# How long a trapezoid over `distance` lasts, s.
def trapezoid_duration(distance: float, speed: float, accel: float) -> float:
    if distance <= 0:
        return 0.0
    ramp = speed / accel
    if accel * ramp * ramp >= distance:
        return 2 * math.sqrt(distance / accel)
    return distance / speed + ramp


# The moves of a run: (left wheel distance, right wheel distance, speed, accel), metres.
def square_moves(
    side_m: float, direction: str, geometry: RunGeometry, motion: Motion
) -> list[tuple[float, float, float, float]]:
    if direction not in DIRECTIONS:
        raise ValueError(f"direction must be cw or ccw, got {direction!r}")
    arc = math.pi * geometry.track_width_m / 4
    sign = 1.0 if direction == "ccw" else -1.0
    leg = (side_m, side_m, motion.speed_mps, motion.accel_mps2)
    turn = (-sign * arc, sign * arc, motion.turn_speed_mps, motion.turn_accel_mps2)
    return [leg, turn] * 4


# A profile of rest-to-rest moves, each followed by the pause.
def moves_profile(
    moves: list[tuple[float, float, float, float]], geometry: RunGeometry, motion: Motion
) -> Profile:
    durations = [trapezoid_duration(max(abs(a), abs(b)), v, acc) for a, b, v, acc in moves]
    total = sum(durations) + motion.pause_s * (len(moves) + 1)
    n = round(total * motion.sample_hz) + 1
    t = np.linspace(0.0, total, n)
    travel = np.zeros((2, n))
    start = motion.pause_s
    for (left, right, v, acc), dur in zip(moves, durations, strict=True):
        longest = max(abs(left), abs(right))
        s = trapezoid_distance(t - start, longest, v, acc) / longest if longest else 0 * t
        travel[0] += left * s
        travel[1] += right * s
        start += dur + motion.pause_s
    return _profile(t, travel, geometry)


# The Profile of wheel contact-point travel (2, N) over t: speeds, rates, pose by dead reckoning.
def _profile(t: np.ndarray, travel: np.ndarray, g: RunGeometry) -> Profile:
    speed = np.gradient(travel, t, axis=1)
    radii = (g.wheel_radius_left_m, g.wheel_radius_right_m)
    wheels = [
        WheelProfile(
            speed_mps=speed[i], rate_radps=speed[i] / radii[i], accel_mps2=np.gradient(speed[i], t)
        )
        for i in range(2)
    ]
    d = np.diff(travel, axis=1, prepend=0.0)
    dphi = (d[1] - d[0]) / g.track_width_m
    phi = np.cumsum(dphi)
    mid = phi - dphi / 2
    ds = (d[0] + d[1]) / 2
    q = np.stack([np.cumsum(ds * np.cos(mid)), np.cumsum(ds * np.sin(mid)), phi], axis=1)
    qd = np.gradient(q, t, axis=0)
    empty = np.zeros((len(t), 0))
    return Profile(
        model="synthetic",
        t=t,
        coords=("x", "y", "phi"),
        q=q,
        qd=qd,
        left=wheels[0],
        right=wheels[1],
        residual_names=(),
        residual_pos=empty,
        residual_vel=empty,
        kinetic_energy_j=np.zeros(len(t)),
        wheel_radius_m=(radii[0] + radii[1]) / 2,
        track_width_m=g.track_width_m,
        counts_per_rev=g.counts_per_rev,
        lap_time_s=None,
        wheel_radius_left_m=radii[0],
        wheel_radius_right_m=radii[1],
    )


# A square of `side_m` turning `direction` ("cw" or "ccw") at every corner.
def square_profile(
    side_m: float, direction: str, geometry: RunGeometry, motion: Motion | None = None
) -> Profile:
    motion = motion or Motion()
    return moves_profile(square_moves(side_m, direction, geometry, motion), geometry, motion)


# A straight run of `length_m`.
def straight_profile(
    length_m: float, geometry: RunGeometry, motion: Motion | None = None
) -> Profile:
    motion = motion or Motion()
    move = (length_m, length_m, motion.speed_mps, motion.accel_mps2)
    return moves_profile([move], geometry, motion)
