"""Plant model of the differential-drive robot, the same equations as firmware/sim/plant.c.

Per wheel a DC motor is a first-order lag from signed PWM duty to wheel rate,

    tau * w' = K (1 + m) * sgn(u) * max(|u| - d, 0) - w - f * sgn(w),

with gain K (rad/s per unit duty), time constant tau, dead band d (duty), Coulomb friction f
(expressed as the steady-state rate it removes, rad/s; a wheel at rest stays there while the drive
is at most f) and a per-wheel gain mismatch m. Within each fixed step of STEP_S = 100 µs the duty is
constant and the lag is integrated exactly (zero crossings located exactly). The encoder count is
floor(angle * counts_per_rev / 2π) (counts_per_rev counts the ×4 quadrature edges). The pose is
advanced per step with the midpoint heading: ds = r (Δθl + Δθr)/2, Δφ = r (Δθr − Δθl)/W.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Protocol

from uktool.errors import InputError
from uktool.sim.wiring import parse_wiring

STEP_S = 100e-6  # fixed plant integration step, s
TWO_PI = 6.283185307179586
DEFAULT_HEADROOM = 1.5  # gain = headroom * max wheel speed / radius, so full duty can exceed it


class RobotLike(Protocol):
    """The fields of a mission's robot section that the plant uses."""

    wheel_radius_m: float
    track_width_m: float
    counts_per_rev: int
    max_wheel_speed_mps: float


@dataclass(frozen=True)
class PlantParams:
    """Robot geometry, motor model and emulator options (index 0 = left, 1 = right)."""

    wheel_radius_m: float = 0.033
    track_width_m: float = 0.2
    counts_per_rev: int = 1440
    gain_radps_per_duty: float = DEFAULT_HEADROOM * 0.5 / 0.033
    time_constant_s: float = 0.05
    deadband_duty: float = 0.05
    friction_radps: float = 0.3
    gain_mismatch: tuple[float, float] = (0.0, 0.0)
    block_at_s: tuple[float | None, float | None] = (None, None)  # wheel blocked from then on
    wiring: tuple[str, ...] = ()  # wiring faults between the MCU and the plant (sim/wiring.py)

    @classmethod
    def from_robot(
        cls, robot: RobotLike, source: str = "mission", **options: object
    ) -> PlantParams:
        """Parameters from a mission's robot section plus emulator options (validated)."""
        gain = DEFAULT_HEADROOM * robot.max_wheel_speed_mps / robot.wheel_radius_m
        params = cls(
            wheel_radius_m=float(robot.wheel_radius_m),
            track_width_m=float(robot.track_width_m),
            counts_per_rev=int(robot.counts_per_rev),
            gain_radps_per_duty=gain,
        )
        known = {f.name for f in fields(cls)}
        for name in options:
            if name not in known:
                raise InputError(source, name, f"unknown plant option (known: {sorted(known)})")
        params = replace(params, **options)  # type: ignore[arg-type]
        params.validate(source)
        return params

    def with_mismatch(self, mismatch: float) -> PlantParams:
        """The same robot with the left gain × (1 + mismatch) and the right × (1 − mismatch)."""
        return replace(self, gain_mismatch=(mismatch, -mismatch))

    def validate(self, source: str = "plant") -> None:
        """Raise InputError naming the first field that makes no physical sense."""
        checks = [
            ("wheel_radius_m", self.wheel_radius_m > 0, "must be > 0 m"),
            ("track_width_m", self.track_width_m > 0, "must be > 0 m"),
            ("counts_per_rev", self.counts_per_rev >= 1, "must be >= 1"),
            ("gain_radps_per_duty", self.gain_radps_per_duty >= 0, "must be >= 0 rad/s"),
            ("time_constant_s", self.time_constant_s > 0, "must be > 0 s"),
            ("deadband_duty", 0 <= self.deadband_duty < 1, "must be in [0, 1)"),
            ("friction_radps", self.friction_radps >= 0, "must be >= 0 rad/s"),
        ]
        for name, ok, problem in checks:
            if not ok:
                raise InputError(source, name, f"{problem}, got {getattr(self, name)!r}")
        for i, m in enumerate(self.gain_mismatch):
            if not m > -1:
                raise InputError(source, f"gain_mismatch[{i}]", f"must be > -1, got {m!r}")
        parse_wiring(source, "wiring", ",".join(self.wiring))

    def harness_args(self) -> list[str]:
        """The same parameters as options of firmware/sim's uk_sim and plant_driver."""
        args = [
            "--wheel-radius",
            repr(self.wheel_radius_m),
            "--track-width",
            repr(self.track_width_m),
            "--counts-per-rev",
            str(self.counts_per_rev),
            "--gain",
            repr(self.gain_radps_per_duty),
            "--tau",
            repr(self.time_constant_s),
            "--deadband",
            repr(self.deadband_duty),
            "--friction",
            repr(self.friction_radps),
            "--mismatch-left",
            repr(self.gain_mismatch[0]),
            "--mismatch-right",
            repr(self.gain_mismatch[1]),
        ]
        for side, at in zip(("left", "right"), self.block_at_s, strict=True):
            if at is not None:
                args += [f"--block-{side}-at", repr(float(at))]
        if self.wiring:
            args += ["--wiring", ",".join(self.wiring)]
        return args


@dataclass(frozen=True)
class PlantState:
    """Plant state: time, wheel rates and angles, pose (x, y, heading) in the start frame."""

    t_s: float = 0.0
    rate_radps: tuple[float, float] = (0.0, 0.0)
    angle_rad: tuple[float, float] = (0.0, 0.0)
    x_m: float = 0.0
    y_m: float = 0.0
    heading_rad: float = 0.0


def _sgn(x: float) -> float:
    """Sign of x as -1.0, 0.0 or 1.0."""
    return float((x > 0.0) - (x < 0.0))


def drive_radps(params: PlantParams, wheel: int, duty: float) -> float:
    """Drive rate a duty produces after clamping and the dead band, before friction."""
    duty = min(1.0, max(-1.0, duty))
    excess = abs(duty) - params.deadband_duty
    if excess <= 0.0:
        return 0.0
    return params.gain_radps_per_duty * (1.0 + params.gain_mismatch[wheel]) * _sgn(duty) * excess


def _lag(rate: float, target: float, tau: float, dt: float) -> tuple[float, float]:
    """Exact first-order lag over dt: (new rate, angle travelled)."""
    decay = math.exp(-dt / tau)
    angle = target * dt + (rate - target) * tau * (1.0 - decay)
    return target + (rate - target) * decay, angle


def wheel_step(params: PlantParams, rate: float, drive: float, dt: float) -> tuple[float, float]:
    """One wheel over dt with Coulomb friction: (new rate, angle travelled)."""
    tau, f = params.time_constant_s, params.friction_radps
    direction = _sgn(rate)
    if direction == 0.0:
        direction = _sgn(drive) if abs(drive) > f else 0.0
    if direction == 0.0:
        return 0.0, 0.0
    target = drive - f * direction
    end = target + (rate - target) * math.exp(-dt / tau)
    if end * direction >= 0.0:
        return _lag(rate, target, tau, dt)
    t0 = min(dt, tau * math.log((rate - target) / (-target)))
    angle = 0.0
    angle += _lag(rate, target, tau, t0)[1]
    if abs(drive) <= f:
        return 0.0, angle
    new_rate, more = _lag(0.0, drive - f * _sgn(drive), tau, dt - t0)
    return new_rate, angle + more


def _blocked(params: PlantParams, wheel: int, t_s: float) -> bool:
    """True when the wheel is blocked during the step that starts at t_s."""
    at = params.block_at_s[wheel]
    return at is not None and at >= 0.0 and t_s + 0.5 * STEP_S >= at


def step(params: PlantParams, state: PlantState, duty: tuple[float, float]) -> PlantState:
    """Advance the plant by one STEP_S with the signed duties (left, right) held constant."""
    rates, angles, delta = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
    for i in (0, 1):
        if _blocked(params, i, state.t_s):
            rates[i], angles[i] = 0.0, state.angle_rad[i]
            continue
        rates[i], delta[i] = wheel_step(
            params, state.rate_radps[i], drive_radps(params, i, duty[i]), STEP_S
        )
        angles[i] = state.angle_rad[i] + delta[i]
    d_left = angles[0] - state.angle_rad[0]
    d_right = angles[1] - state.angle_rad[1]
    ds = params.wheel_radius_m * (d_left + d_right) / 2.0
    dphi = params.wheel_radius_m * (d_right - d_left) / params.track_width_m
    mid = state.heading_rad + dphi / 2.0
    return PlantState(
        t_s=state.t_s + STEP_S,
        rate_radps=(rates[0], rates[1]),
        angle_rad=(angles[0], angles[1]),
        x_m=state.x_m + ds * math.cos(mid),
        y_m=state.y_m + ds * math.sin(mid),
        heading_rad=state.heading_rad + dphi,
    )


def advance(
    params: PlantParams, state: PlantState, duty: tuple[float, float], steps: int
) -> PlantState:
    """Advance the plant by `steps` fixed steps at constant duty."""
    for _ in range(steps):
        state = step(params, state, duty)
    return state


def counts(params: PlantParams, state: PlantState, wheel: int) -> int:
    """Quantised encoder count of a wheel (×4 quadrature edges, signed)."""
    return math.floor(state.angle_rad[wheel] * params.counts_per_rev / TWO_PI)


def quadrature_phase(count: int) -> tuple[int, int]:
    """Levels (A, B) of the encoder pins for a count: phases 0..3 are 00, 01, 11, 10.

    Counting up (forward), channel B leads channel A, the order the firmware's x4 decoder counts
    up for."""
    phase = count & 3
    return int(phase >= 2), int(phase in (1, 2))
