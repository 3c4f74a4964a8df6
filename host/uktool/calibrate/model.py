"""The motor model that calibration identifies, in the controller's own units.

Per wheel, with the rate y in encoder counts per control tick, time in ticks and the command u in
PWM units (PWM_FULL_SCALE = 100 % duty):

    tau * dy/dt = gain * sgn(u) * max(|u| - deadband, 0) - y - friction * sgn(y)

a first-order lag with a dead band and Coulomb friction (a wheel at rest stays at rest while the
drive is at most `friction`). The steady state above the threshold u0 = deadband + friction/gain
is y = gain * (u - u0): the feed-forward gain 1/gain and the dead-band compensation u0 make the
open loop track a reference rate. The command is held for a whole tick (as the firmware holds it),
so one tick is integrated exactly, zero crossings included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MotorModel:
    """One wheel (one direction) in controller units: counts/tick, PWM, ticks."""

    gain: float  # counts/tick of steady rate per PWM unit above the dead band
    deadband_pwm: float  # |u| below which the motor makes no torque
    friction: float  # counts/tick of steady rate that Coulomb friction removes
    tau_ticks: float  # time constant, control ticks

    @property
    def threshold_pwm(self) -> float:
        """|u| at which the wheel starts to turn (dead band plus friction)."""
        return self.deadband_pwm + self.friction / self.gain

    # Steady-state rate for a constant command u.
    def steady_rate(self, u: float) -> float:
        return math.copysign(max(abs(u) - self.threshold_pwm, 0.0) * self.gain, u)


@dataclass(frozen=True)
class RealModel:
    """The same model in SI units (what the emulator's plant options mean)."""

    gain_radps_per_duty: float
    deadband_duty: float
    friction_radps: float
    time_constant_s: float


# A controller-unit model in SI units, for `cpr` counts per revolution and a `period_s` tick.
def to_real(m: MotorModel, cpr: int, period_s: float, full_scale: int = 1024) -> RealModel:
    radps_per_rate = 2.0 * math.pi / (cpr * period_s)  # rad/s per count/tick
    return RealModel(
        gain_radps_per_duty=m.gain * full_scale * radps_per_rate,
        deadband_duty=m.deadband_pwm / full_scale,
        friction_radps=m.friction * radps_per_rate,
        time_constant_s=m.tau_ticks * period_s,
    )


# Exact first-order lag over dt towards `target`: (new rate, distance travelled).
def _lag(y: float, target: float, tau: float, dt: float) -> tuple[float, float]:
    decay = math.exp(-dt / tau)
    return target + (y - target) * decay, target * dt + (y - target) * tau * (1.0 - decay)


# One tick of the model from rate y with command u: (rate at the end, counts travelled).
def tick(m: MotorModel, y: float, u: float) -> tuple[float, float]:
    drive = math.copysign(max(abs(u) - m.deadband_pwm, 0.0) * m.gain, u)
    f, tau = m.friction, m.tau_ticks
    direction = math.copysign(1.0, y) if y != 0.0 else 0.0
    if direction == 0.0:
        if abs(drive) <= f:
            return 0.0, 0.0
        direction = math.copysign(1.0, drive)
    target = drive - f * direction
    end, dist = _lag(y, target, tau, 1.0)
    if end * direction >= 0.0:
        return end, dist
    t_stop = tau * math.log((y - target) / -target)  # the rate reaches zero inside the tick
    dist = _lag(y, target, tau, t_stop)[1]
    if abs(drive) <= f:
        return 0.0, dist
    end, more = _lag(0.0, drive - f * math.copysign(1.0, drive), tau, 1.0 - t_stop)
    return end, dist + more


# Counts travelled during each tick for a sequence of per-tick commands, from rate y0.
def simulate(m: MotorModel, pwm: np.ndarray, y0: float = 0.0) -> np.ndarray:
    out = np.empty(len(pwm))
    y = y0
    for k, u in enumerate(pwm):
        y, out[k] = tick(m, y, float(u))
    return out
