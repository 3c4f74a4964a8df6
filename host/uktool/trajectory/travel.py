"""The plan → compile boundary: what the compiler takes from a plan, built from a stream of chunks.

A plan arrives as consecutive `Profile` chunks (each a run of samples with the whole plan's
metadata; chunk k+1 starts at the sample after chunk k's last). `planned_travel` reads them once
and keeps only what the compiler needs: each wheel's planned travel in counts at every tick
boundary, and the findings that refuse a plan (limit violations, residual excess, the fastest
and the first non-finite speed of each wheel). Beyond the per-tick travel it holds one chunk and
a few numbers, whatever the mission's length. The travel is bit for bit the one computed from
the whole profile at once (tests/trajectory/test_streamed_compile.py `plan_targets`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from uktool.planning.motion import (
    Profile,
    ResidualWatch,
    Violation,
    ViolationWatch,
    WheelProfile,
)

SIDES = ("left", "right")
SAMPLES_AT_ONCE = 4_096  # a longer chunk is read this many samples at a time (its temporaries)


@dataclass(frozen=True)
class PlannedTravel:
    """What the compiler takes from a plan: per-tick travel targets, geometry and findings."""

    targets: dict[str, np.ndarray]  # per wheel, counts at every tick boundary (ticks + 1)
    ticks: int  # control ticks of the run: round(duration / period), at least 1
    period_s: float  # the control period the targets are sampled at
    duration_s: float  # last sample time minus the first
    samples: int  # how many samples the plan had
    sample_interval_s: float  # the second sample time minus the first (0 for one sample)
    counts_per_rev: int
    wheel_radius_left_m: float
    wheel_radius_right_m: float
    track_width_m: float
    violations: tuple[Violation, ...]  # as find_violations gives them on the whole plan
    residual_excess: tuple[tuple[str, float, float], ...]  # as motion.residual_excess gives them
    fastest: dict[str, tuple[float, float]]  # per wheel (speed m/s, t s) of the largest |speed|
    # (its first sample), meaningful only when the wheel has no non-finite speed
    non_finite_t_s: dict[str, float | None]  # per wheel the first non-finite speed's time, or None

    def radius_m(self, side: str) -> float:
        """The effective radius of the wheel named "left" or "right", m."""
        if side not in SIDES:
            raise ValueError(f"wheel must be 'left' or 'right', got {side!r}")
        return float(self.wheel_radius_left_m if side == "left" else self.wheel_radius_right_m)


# Build the planned travel at control period `period_s` from a plan's chunks, in one pass.
def planned_travel(chunks: Iterable[Profile], period_s: float) -> PlannedTravel:
    builder = TravelBuilder(period_s)
    for chunk in chunks:
        builder.add(chunk)
    return builder.finish()


class TravelBuilder:
    """Reads a plan's chunks one at a time (`add`) and gives its PlannedTravel (`finish`)."""

    def __init__(self, period_s: float) -> None:
        if not period_s > 0:
            raise ValueError(f"the control period must be > 0 s, got {period_s!r}")
        self.period_s = period_s
        self._first: Profile | None = None  # the first chunk (its metadata; arrays not kept)
        self._chunks = 0
        self._samples = 0
        self._t0 = self._t1 = self._last_t = np.float64(0.0)
        self._next_tick = 0  # the first tick boundary not computed yet
        self._parts: dict[str, list[np.ndarray]] = {side: [] for side in SIDES}
        self._last_rate = {side: np.float64(0.0) for side in SIDES}
        self._travel = {side: np.float64(0.0) for side in SIDES}  # travel at the last sample, rad
        self._summed = False  # whether any increment is in the travel sums yet
        self._counts_per_rad = 0.0
        self._violations = ViolationWatch()
        self._fastest: dict[str, tuple[float, float] | None] = {side: None for side in SIDES}
        self._non_finite: dict[str, float | None] = {side: None for side in SIDES}
        self._residuals = ResidualWatch()

    # Take the next chunk of samples.
    def add(self, chunk: Profile) -> None:
        n = len(chunk.t)
        if n == 0:
            return
        if self._first is None:
            self._first = chunk
            self._t0 = chunk.t[0]
            self._counts_per_rad = chunk.counts_per_rev / (2 * math.pi)
        else:
            self._check_continues(chunk)
        self._violations.add(chunk)
        wheels = {side: chunk.wheel(side) for side in SIDES}
        for start in range(0, n, SAMPLES_AT_ONCE):  # a whole profile, too, in small parts
            part = slice(start, start + SAMPLES_AT_ONCE)
            self._add_samples(
                chunk.t[part], wheels, part, chunk.residual_pos[part], chunk.residual_vel[part]
            )
        self._chunks += 1

    # Take the samples `part` of a chunk: times t, the wheels' motion, residuals φ and φ'.
    def _add_samples(
        self,
        t: np.ndarray,
        wheels: dict[str, WheelProfile],
        part: slice,
        pos: np.ndarray,
        vel: np.ndarray,
    ) -> None:
        if self._samples < 2:  # the first two sample times give the sample interval
            if self._samples == 0:
                self._t1 = t[1] if len(t) > 1 else self._t1
            else:
                self._t1 = t[0]
        self._add_targets(t, {side: w.rate_radps[part] for side, w in wheels.items()})
        for side, w in wheels.items():
            self._add_speeds(side, t, w.speed_mps[part])
        self._residuals.add(pos, vel)
        self._last_t = t[-1]
        self._samples += len(t)

    # Refuse a chunk that does not continue the plan: other metadata, or times not after the last.
    def _check_continues(self, chunk: Profile) -> None:
        first = self._first
        assert first is not None
        for name in (
            "counts_per_rev",
            "wheel_radius_left_m",
            "wheel_radius_right_m",
            "track_width_m",
        ):
            if getattr(chunk, name) != getattr(first, name):
                raise ValueError(f"chunk {self._chunks}: {name} differs from the first chunk's")
        if not chunk.t[0] > self._last_t:
            raise ValueError(
                f"chunk {self._chunks} starts at t = {float(chunk.t[0])!r} s, not after the "
                f"previous chunk's last sample at {float(self._last_t)!r} s"
            )

    # The travel at the tick boundaries up to these samples' last: the trapezoid sums continued
    # from the last sample (sequential, so the same floats as one sum over the whole plan) and
    # interpolated between the same pair of samples as over the whole plan.
    def _add_targets(self, t: np.ndarray, rates: dict[str, np.ndarray]) -> None:
        first = self._samples == 0
        if not first:  # the previous samples' last brackets the ticks before these
            t = np.concatenate(([self._last_t], t))
        ticks_t = self._tick_times(t[-1])
        for side in SIDES:
            rate = np.asarray(rates[side], dtype=np.float64)
            if not first:
                rate = np.concatenate(([self._last_rate[side]], rate))
            with np.errstate(invalid="ignore", over="ignore"):  # refused later, by check_feasible
                steps = np.diff(t) * (rate[1:] + rate[:-1]) / 2
                if self._summed:
                    travel = np.cumsum(np.concatenate(([self._travel[side]], steps)))
                else:  # no sum yet: as the whole plan's, 0 then the running sum
                    travel = np.concatenate(([0.0], np.cumsum(steps)))
                if len(ticks_t):
                    self._parts[side].append(np.interp(ticks_t, t, travel) * self._counts_per_rad)
            self._last_rate[side] = rate[-1]
            self._travel[side] = travel[-1]
        self._summed = self._summed or len(t) > 1
        self._next_tick += len(ticks_t)

    # The times of the tick boundaries not computed yet up to `last` (as the whole plan's:
    # first sample time + k * period), k from the first not computed.
    def _tick_times(self, last: np.float64) -> np.ndarray:
        start = self._next_tick
        end = max(start, math.floor(float(last - self._t0) / self.period_s) + 2)
        while True:
            times = self._t0 + np.arange(start, end + 1) * self.period_s
            keep = int(np.searchsorted(times, last, side="right"))
            if keep <= end - start:  # the last candidate is past `last`: all found
                return times[:keep]
            end += max(16, end - start)

    # One wheel's speeds at times t: the first non-finite one, the fastest (what check_feasible
    # refuses a plan for).
    def _add_speeds(self, side: str, t: np.ndarray, speed: np.ndarray) -> None:
        speed = np.asarray(speed, dtype=np.float64)
        if self._non_finite[side] is not None:
            return
        bad = ~np.isfinite(speed)
        if bad.any():
            self._non_finite[side] = float(t[int(np.argmax(bad))])
            return
        k = int(np.argmax(np.abs(speed)))
        fastest = self._fastest[side]
        if fastest is None or abs(speed[k]) > abs(fastest[0]):
            self._fastest[side] = (float(speed[k]), float(t[k]))

    # The PlannedTravel of every chunk taken.
    def finish(self) -> PlannedTravel:
        first = self._first
        if first is None:
            raise ValueError("the plan has no samples")
        duration = float(self._last_t - self._t0)
        ticks = max(1, round(duration / self.period_s))
        targets = {}
        for side in SIDES:
            parts = self._parts[side]
            missing = ticks + 1 - self._next_tick
            if missing > 0:  # past the last sample: its travel, as np.interp clamps
                parts.append(np.full(missing, self._travel[side]) * self._counts_per_rad)
            targets[side] = np.concatenate(parts)[: ticks + 1]
            self._parts[side] = []
        return PlannedTravel(
            targets=targets,
            ticks=ticks,
            period_s=self.period_s,
            duration_s=duration,
            samples=self._samples,
            sample_interval_s=float(self._t1 - self._t0) if self._samples > 1 else 0.0,
            counts_per_rev=first.counts_per_rev,
            wheel_radius_left_m=first.wheel_radius_left_m,
            wheel_radius_right_m=first.wheel_radius_right_m,
            track_width_m=first.track_width_m,
            violations=self._violations.violations(),
            residual_excess=tuple(self._residuals.excess()),
            fastest={side: self._fastest[side] or (0.0, 0.0) for side in SIDES},
            non_finite_t_s=dict(self._non_finite),
        )
