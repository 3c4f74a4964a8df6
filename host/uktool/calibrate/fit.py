"""Identify a MotorModel from one direction of a sweep run (pure functions on telemetry arrays).

Inputs: `pwm[k]`, the command of run tick k + 1 (held for the tick after it), and the telemetry
ticks `t` (1-based run ticks, increasing, gaps allowed) with the wheel's encoder position `c` at
each. The position at run tick j is the travel during the ticks 1 .. j - 1.

First a direct reading gives a starting point: the steady rate of every long level (a line
rate = gain * (u - u0) through them), the time constant from the first step (the position's
asymptote lags by tau), the friction from the coast-downs (a coasting wheel stops after
tau * y0 - f * tau * ln(1 + y0 / f) counts). Then all four parameters are refined together by
least squares on the counts travelled between telemetry frames, simulating the whole run.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uktool.calibrate.model import MotorModel, simulate

MIN_LEVEL_TICKS = 8
MIN_FIT_RATE = 1.5  # counts/tick: levels slower than this are too near the threshold for the line


class FitError(ValueError):
    """The data does not determine the model (the wheel did not turn, too few levels...)."""


@dataclass(frozen=True)
class Level:
    """A run of constant command: its PWM, first and end tick index (end exclusive)."""

    pwm: int
    start: int
    end: int


@dataclass(frozen=True)
class FitResult:
    """The identified model, its starting point and how well it explains the data."""

    model: MotorModel
    initial: MotorModel
    rms_counts: float  # RMS of the per-frame residual, counts
    levels: tuple[tuple[int, float], ...]  # (pwm, measured steady rate) of the long levels


# Runs of constant command in a PWM sequence.
def levels_of(pwm: np.ndarray) -> list[Level]:
    out, k = [], 0
    while k < len(pwm):
        end = k
        while end < len(pwm) and pwm[end] == pwm[k]:
            end += 1
        out.append(Level(int(pwm[k]), k, end))
        k = end
    return out


# Encoder position at every run tick 1 .. n + 1 by linear interpolation of the telemetry.
def position_at(t: np.ndarray, c: np.ndarray, n: int) -> np.ndarray:
    return np.interp(np.arange(1, n + 2), t, c)


# Mean rate over the second half of a level (counts/tick), from positions indexed by tick.
def steady_rate(pos: np.ndarray, lv: Level) -> float:
    a = lv.start + (lv.end - lv.start) // 2
    return float((pos[lv.end] - pos[a]) / (lv.end - a))


# Line rate = gain * (u - u0) through the steady levels that clearly turn: (gain, u0).
def sweep_line(points: list[tuple[int, float]]) -> tuple[float, float]:
    use = [(u, y) for u, y in points if u > 0 and y > MIN_FIT_RATE]
    if len(use) < 3:
        raise FitError(
            f"only {len(use)} PWM levels turned the wheel faster than "
            f"{MIN_FIT_RATE} counts/tick; 3 are needed"
        )
    u, y = np.array(use, dtype=float).T
    slope, intercept = np.polyfit(u, y, 1)
    if slope <= 0:
        raise FitError(f"the steady rate does not grow with PWM (slope {slope:.3g})")
    return float(slope), float(-intercept / slope)


# Time constant (ticks) from a step from rest: the tail of the position is y_ss * (t - tau).
def step_tau(pos: np.ndarray, lv: Level) -> float:
    t = np.arange(lv.start, lv.end + 1) - lv.start
    p = pos[lv.start : lv.end + 1] - pos[lv.start]
    tail = t >= len(t) // 2
    slope, intercept = np.polyfit(t[tail], p[tail], 1)
    if slope <= 0:
        raise FitError("the wheel did not turn during the step")
    return max(0.2, float(-intercept / slope))


# Friction (counts/tick) from a coast from steady rate y0 over `dist` counts with time constant
# tau: solve dist = tau * y0 - f * tau * ln(1 + y0 / f) for f.
def coast_friction(y0: float, dist: float, tau: float) -> float:
    from scipy.optimize import brentq

    def excess(f: float) -> float:
        return tau * y0 - f * tau * math.log1p(y0 / f) - dist

    lo, hi = 1e-6 * y0, 10.0 * y0
    if excess(lo) <= 0:
        return 0.0
    if excess(hi) >= 0:
        return hi
    return float(brentq(excess, lo, hi))


# Starting point from the direct readings of one direction's data.
def initial_model(pwm: np.ndarray, pos: np.ndarray) -> tuple[MotorModel, list[tuple[int, float]]]:
    lvls = [lv for lv in levels_of(pwm) if lv.end - lv.start >= MIN_LEVEL_TICKS]
    points = [(lv.pwm, steady_rate(pos, lv)) for lv in lvls]
    gain, u0 = sweep_line(points)
    first = next((lv for lv in lvls if lv.pwm > 0), None)
    if first is None:
        raise FitError("no step in the data")
    tau = step_tau(pos, first)
    frictions = []
    for prev, lv in itertools.pairwise(lvls):
        y0 = steady_rate(pos, prev)
        if lv.pwm == 0 and y0 > MIN_FIT_RATE:
            frictions.append(coast_friction(y0, float(pos[lv.end] - pos[lv.start]), tau))
    f = float(np.median(frictions)) if frictions else 0.1 * gain * u0
    f = min(f, 0.95 * gain * max(u0, 0.0))
    return MotorModel(gain, max(u0, 0.0) - f / gain, f, tau), points


# Residuals: counts travelled between telemetry frames, model minus measurement.
def residuals(m: MotorModel, pwm: np.ndarray, t: np.ndarray, c: np.ndarray) -> np.ndarray:
    travel = np.concatenate(([0.0], np.cumsum(simulate(m, pwm))))
    idx = np.clip(t - 1, 0, len(travel) - 1).astype(int)
    return np.diff(travel[idx]) - np.diff(c)


# Identify the model of one wheel in one direction (commands and counts made positive).
def fit_motor(pwm: np.ndarray, t: np.ndarray, c: np.ndarray) -> FitResult:
    from scipy.optimize import least_squares

    pwm, t, c = np.asarray(pwm), np.asarray(t), np.asarray(c, dtype=float)
    pos = position_at(t, c, len(pwm))
    init, points = initial_model(pwm, pos)

    def unpack(x: Sequence[float] | np.ndarray) -> MotorModel:
        gain, u0, share, tau = x
        return MotorModel(gain, u0 * (1.0 - share), share * gain * u0, tau)

    u0 = init.threshold_pwm
    x0 = np.array(
        [
            init.gain,
            u0,
            min(max(init.friction / (init.gain * u0), 0.0), 1.0) if u0 > 0 else 0.0,
            init.tau_ticks,
        ]
    )
    lo, hi = np.array([1e-6, 0.0, 0.0, 0.05]), np.array([np.inf, 1024.0, 1.0, 1e4])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    sol = least_squares(
        lambda x: residuals(unpack(x), pwm, t, c),
        x0,
        bounds=(lo, hi),
        x_scale=np.maximum(np.abs(x0), [1e-3, 1.0, 0.05, 0.5]),
    )
    model = unpack([float(v) for v in sol.x])
    rms = float(np.sqrt(np.mean(sol.fun**2))) if len(sol.fun) else 0.0
    return FitResult(model, init, rms, tuple(points))
