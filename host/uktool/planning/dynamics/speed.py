"""Speed laws v(t) along a path: constant, or a trapezoid that ramps up (and down) at a set rate."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpeedLaw:
    """Piecewise-linear v(t): 0 → cruise over `ramp_s`, cruise, cruise → 0 over `ramp_down_s`."""

    start_mps: float  # speed at t = 0 (the cruise speed for a constant law, else 0)
    cruise_mps: float
    ramp_s: float  # duration of the initial ramp (0 for a constant law)
    ramp_down_s: float  # duration of the final ramp (0 when the law does not stop)
    duration_s: float

    # Times where v'(t) jumps (the integrator restarts there).
    def breakpoints(self) -> list[float]:
        pts = [0.0, self.ramp_s, self.duration_s - self.ramp_down_s, self.duration_s]
        return sorted({p for p in pts if 0.0 <= p <= self.duration_s})

    # (v, v', v'') at time t.
    def at(self, t: float) -> tuple[float, float, float]:
        if t < self.ramp_s:
            slope = (self.cruise_mps - self.start_mps) / self.ramp_s
            return self.start_mps + slope * t, slope, 0.0
        down_from = self.duration_s - self.ramp_down_s
        if self.ramp_down_s > 0 and t > down_from:
            slope = -self.cruise_mps / self.ramp_down_s
            return self.cruise_mps + slope * (t - down_from), slope, 0.0
        return self.cruise_mps, 0.0, 0.0

    # (v, v', v'') at many times, shape (N, 3): `at` elementwise, the same arithmetic.
    def at_v(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.empty((len(t), 3))
        out[:, 0], out[:, 1], out[:, 2] = self.cruise_mps, 0.0, 0.0
        down_from = self.duration_s - self.ramp_down_s
        if self.ramp_down_s > 0:
            down = t > down_from
            slope = -self.cruise_mps / self.ramp_down_s
            out[down, 0] = self.cruise_mps + slope * (t[down] - down_from)
            out[down, 1] = slope
        up = t < self.ramp_s
        if up.any():
            slope = (self.cruise_mps - self.start_mps) / self.ramp_s
            out[up, 0] = self.start_mps + slope * t[up]
            out[up, 1] = slope
        return out

    # Distance travelled by time t (closed form of ∫v).
    def distance(self, t: float) -> float:
        up = min(t, self.ramp_s)
        d = self.start_mps * up + 0.5 * (self.cruise_mps - self.start_mps) * up**2 / max(
            self.ramp_s, 1e-300
        )
        down_from = self.duration_s - self.ramp_down_s
        d += self.cruise_mps * max(0.0, min(t, down_from) - self.ramp_s)
        if t > down_from and self.ramp_down_s > 0:
            tau = t - down_from
            d += self.cruise_mps * tau - 0.5 * self.cruise_mps / self.ramp_down_s * tau**2
        return d


# A constant speed for the whole duration.
def constant(speed_mps: float, duration_s: float) -> SpeedLaw:
    return SpeedLaw(speed_mps, speed_mps, 0.0, 0.0, duration_s)


# A trapezoid with the given cruise speed and ramp rate over a fixed duration.
def trapezoid(speed_mps: float, accel_mps2: float, duration_s: float, stop: bool) -> SpeedLaw:
    ramp = speed_mps / accel_mps2
    ramps = 2 if stop else 1
    if ramps * ramp > duration_s:  # too short to reach cruise: a triangle (or a pure ramp)
        ramp = duration_s / ramps
        speed_mps = accel_mps2 * ramp
    return SpeedLaw(0.0, speed_mps, ramp, ramp if stop else 0.0, duration_s)


# Duration a law needs to cover `distance_m` at `speed_mps` (trapezoid when accel_mps2 is set).
def duration_for(
    distance_m: float, speed_mps: float, accel_mps2: float | None, stop: bool
) -> float:
    if accel_mps2 is None:
        return distance_m / speed_mps
    ramps = 2 if stop else 1
    ramp_dist = ramps * speed_mps**2 / (2 * accel_mps2)
    if ramp_dist <= distance_m:
        return (distance_m - ramp_dist) / speed_mps + ramps * speed_mps / accel_mps2
    return ramps * math.sqrt(2 * distance_m / (ramps * accel_mps2))


# Cruise speed that covers `distance_m` in exactly `duration_s` (None if the ramps cannot).
def speed_for(
    distance_m: float, duration_s: float, accel_mps2: float | None, stop: bool
) -> float | None:
    if accel_mps2 is None:
        return distance_m / duration_s
    k = (2 if stop else 1) / (2 * accel_mps2)  # distance = v T − k v²
    disc = duration_s**2 - 4 * k * distance_m
    return None if disc < 0 else (duration_s - math.sqrt(disc)) / (2 * k)
