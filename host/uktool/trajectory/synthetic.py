"""Synthetic wheel-rate profiles for tests and benchmarks (no planner needed).

Each builder returns a `Profile` sampled at `sample_hz` whose wheel speeds follow a closed-form
law; the figure-eight uses the differential-flatness formula v ± ω·l/2 on a Gerono lemniscate.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uktool.planning.motion import Profile, WheelProfile

SpeedLaw = Callable[[np.ndarray], np.ndarray]


# Build a Profile from two surface-speed laws of time (m/s) and the robot's geometry.
def profile_from_speeds(
    left: SpeedLaw,
    right: SpeedLaw,
    duration_s: float,
    *,
    wheel_radius_m: float = 0.033,
    track_width_m: float = 0.2,
    counts_per_rev: int = 1440,
    sample_hz: float = 1000.0,
) -> Profile:
    n = round(duration_s * sample_hz) + 1
    t = np.linspace(0.0, duration_s, n)
    wheels = []
    for law in (left, right):
        speed = np.broadcast_to(np.asarray(law(t), dtype=np.float64), t.shape).copy()
        wheels.append(
            WheelProfile(
                speed_mps=speed, rate_radps=speed / wheel_radius_m, accel_mps2=np.gradient(speed, t)
            )
        )
    empty = np.zeros((n, 0))
    return Profile(
        model="synthetic",
        t=t,
        coords=(),
        q=empty,
        qd=empty,
        left=wheels[0],
        right=wheels[1],
        residual_names=(),
        residual_pos=empty,
        residual_vel=empty,
        kinetic_energy_j=np.zeros(n),
        wheel_radius_m=wheel_radius_m,
        track_width_m=track_width_m,
        counts_per_rev=counts_per_rev,
        lap_time_s=None,
    )


# Constant wheel speeds: the paper's circle is 0.125 and 0.075 m/s for 26 s.
def constant(left_mps: float, right_mps: float, duration_s: float, **robot) -> Profile:
    return profile_from_speeds(
        lambda t: np.full_like(t, left_mps),
        lambda t: np.full_like(t, right_mps),
        duration_s,
        **robot,
    )


# A Gerono figure-eight x = a sin θ, y = a sin θ cos θ, θ = 2π t / lap, by flatness.
def figure_eight(
    duration_s: float = 60.0, lap_s: float = 30.0, size_m: float = 1.0, **robot
) -> Profile:
    half = robot.get("track_width_m", 0.2) / 2
    w = 2 * np.pi / lap_s

    def wheel(sign: float) -> SpeedLaw:
        def law(t: np.ndarray) -> np.ndarray:
            th = w * t
            xd, yd = size_m * w * np.cos(th), size_m * w * np.cos(2 * th)
            xdd, ydd = -size_m * w * w * np.sin(th), -2 * size_m * w * w * np.sin(2 * th)
            v = np.hypot(xd, yd)
            omega = (xd * ydd - yd * xdd) / (v * v)
            return v + sign * omega * half

        return law

    return profile_from_speeds(wheel(-1.0), wheel(1.0), duration_s, **robot)
