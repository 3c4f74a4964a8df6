"""The firmware's per-wheel velocity controller (firmware/src/core/controller.cpp), bit for bit.

Integer PI on the rate error with feed-forward, dead-band compensation, a position-error term,
output clamp and conditional-integration anti-windup; every intermediate is the int32 value the
C++ computes (see protocol/spec.md §7 and firmware/README.md, "Controller arithmetic").
"""

from __future__ import annotations

from dataclasses import dataclass

Q16_OPERAND_LIMIT = 0x3FFFFFFF  # |reference rate| the controller accepts (2^30 - 1)
INTEGRAL_LIMIT_Q8 = 32767 * 16  # integrator clamp: 2047.9 counts in Q8
POSITION_ERROR_MAX_Q4 = (1 << 19) - 1  # position error range -2^19 .. 2^19 - 1 in Q4


# Clamp v to [-limit, limit] (fixed.h clamp_sym).
def clamp_sym(v: int, limit: int) -> int:
    return limit if v > limit else (-limit if v < -limit else v)


# Saturate to int16.
def sat16(v: int) -> int:
    return 32767 if v > 32767 else (-32768 if v < -32768 else v)


# Reinterpret the low 32 bits of an integer as int32 (a C cast).
def as_i32(v: int) -> int:
    v &= 0xFFFFFFFF
    return v - (1 << 32) if v & 0x80000000 else v


@dataclass(frozen=True)
class Gains:
    """One wheel's gains and limits, in the units of the protocol's params (Q16.16, PWM)."""

    kp_q16: int
    ki_q16: int
    kx_q16: int
    ff_q16: int
    deadband_pwm: int
    pwm_limit: int


# The four products of a tick, in Q16 PWM: each Q16.16 gain enters in the width the firmware
# multiplies it with (kp, ff >> 8 in Q8; ki, kx >> 4 in Q12), and the sum is exact.
def product_sum(g: Gains, ref: int, e_rate8: int, integral4: int, e_pos4: int) -> int:
    return (
        (g.ff_q16 >> 8) * (ref >> 8)
        + (g.kp_q16 >> 8) * e_rate8
        + (g.ki_q16 >> 4) * integral4
        + (g.kx_q16 >> 4) * e_pos4
    )


@dataclass
class WheelController:
    """Integrator and saturation memory of one wheel; reset() at RUN gives a bumpless start."""

    integral_q8: int = 0  # accumulated rate error, Q8 counts
    sat_dir: int = 0  # +1 / -1 when the previous tick saturated high / low
    e_pos4: int = 0  # the position error of the last tick, Q4 counts (saturated)

    @property
    def integral_q16(self) -> int:
        """The integrator as the firmware reports it (Q16 counts)."""
        return self.integral_q8 * 256

    # Zero the integrator and the saturation memory.
    def reset(self) -> None:
        self.integral_q8 = 0
        self.sat_dir = 0

    # One control tick (firmware/README.md, "Controller arithmetic"): returns (pwm, saturated).
    def step(
        self,
        g: Gains,
        ref_rate_q16: int,
        ref_pos_q8_low: int,
        meas_counts: int,
        meas_rate_q16: int,
    ) -> tuple[int, bool]:
        ref = clamp_sym(ref_rate_q16, Q16_OPERAND_LIMIT)
        e_rate8 = sat16(as_i32(ref - meas_rate_q16) >> 8)
        e_pos4 = as_i32(ref_pos_q8_low - (meas_counts << 8)) >> 4
        e_pos4 = max(-POSITION_ERROR_MAX_Q4 - 1, min(POSITION_ERROR_MAX_Q4, e_pos4))
        self.e_pos4 = e_pos4
        hold = (self.sat_dir > 0 and e_rate8 > 0) or (self.sat_dir < 0 and e_rate8 < 0)
        if not hold:
            self.integral_q8 = clamp_sym(self.integral_q8 + e_rate8, INTEGRAL_LIMIT_Q8)
        total = product_sum(g, ref, e_rate8, self.integral_q8 >> 4, e_pos4)
        u = total >> 16
        if ref > 0:
            u += g.deadband_pwm
        elif ref < 0:
            u -= g.deadband_pwm
        limit = g.pwm_limit
        self.sat_dir = 1 if u > limit else (-1 if u < -limit else 0)
        return clamp_sym(u, limit), self.sat_dir != 0
