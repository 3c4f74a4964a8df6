"""What the firmware's control tick does during a run (firmware/src/core/device_control.cpp).

Per tick: the encoder deltas of the last period, the reference executor (or the STOP ramp), the
bit-exact controller, the PWM command, stall and link-timeout checks, the telemetry decision. The
plant integrates between ticks with the PWM held, as the motor driver holds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uktool.sim import plant as pm
from uktool.sim.controller import Gains, WheelController, as_i32
from uktool.trajectory.executor import TableExecutor, wrap32, wrap64
from uktool.trajectory.format import Table
from uktool.wire.generated import STOP_DEADLINE_TICKS, STOP_RAMP_TICKS, Fault, TelemetryFlag

PWM_TIMER_TOP = 800  # firmware/src/core/config.h PWM_TOP: Timer1 counts per PWM period
# The fastest encoder the ATmega328P's pin-change decoder samples without missing edges, measured
# on simavr (bench/encoder_rate.py: 87,200 counts/s counted exactly, 93,500 overran): beyond it
# both channels change between two samples and the firmware faults with ENCODER_OVERRUN.
ENCODER_MAX_COUNTS_PER_S = 90_000


# Advance the plant from its time to `t_s` with `duty` held: one exact step (or 100 µs steps).
def advance_plant(
    params: pm.PlantParams, state: pm.PlantState, duty: tuple[float, float], t_s: float, fine: bool
) -> pm.PlantState:
    dt = t_s - state.t_s
    if dt <= 0.0:
        return state
    if fine or _block_inside(params, state.t_s, t_s):
        steps = math.floor(dt / pm.STEP_S + 1e-6)
        return pm.advance(params, state, duty, steps) if steps else state
    rates, delta = [0.0, 0.0], [0.0, 0.0]
    for i in (0, 1):
        at = params.block_at_s[i]
        if at is not None and at <= state.t_s + 0.5 * pm.STEP_S:
            continue  # blocked: rate 0, no travel
        rates[i], delta[i] = pm.wheel_step(
            params, state.rate_radps[i], pm.drive_radps(params, i, duty[i]), dt
        )
    ds = params.wheel_radius_m * (delta[0] + delta[1]) / 2.0
    dphi = params.wheel_radius_m * (delta[1] - delta[0]) / params.track_width_m
    mid = state.heading_rad + dphi / 2.0
    return pm.PlantState(
        t_s=t_s,
        rate_radps=(rates[0], rates[1]),
        angle_rad=(state.angle_rad[0] + delta[0], state.angle_rad[1] + delta[1]),
        x_m=state.x_m + ds * math.cos(mid),
        y_m=state.y_m + ds * math.sin(mid),
        heading_rad=state.heading_rad + dphi,
    )


# True when a wheel becomes blocked strictly inside (t0, t1): that interval needs fine steps.
def _block_inside(params: pm.PlantParams, t0: float, t1: float) -> bool:
    return any(at is not None and t0 + 0.5 * pm.STEP_S < at < t1 for at in params.block_at_s)


@dataclass
class TickResult:
    """What one control tick of a run produced (firmware Device::control_tick)."""

    pwm: tuple[int, int]
    flags: int  # TELEMETRY flags SAT_LEFT | SAT_RIGHT | TABLE_END
    fault_bits: int = 0  # stall and link-timeout bits raised on this tick
    table_done: bool = False  # the executor ran the table's last tick on this tick
    ramp_done: bool = False  # the STOP (or end-of-table) ramp reached zero: the run is over
    send: bool = False  # TELEMETRY goes out for this tick


# Move a Q16 rate towards zero by `step`, never past zero (the STOP ramp).
def ramp_to_zero(rate: int, step: int) -> int:
    if rate > 0:
        return rate - step if rate > step else 0
    if rate < 0:
        return rate + step if rate < -step else 0
    return 0


@dataclass
class Run:
    """One run of a stored table, with the firmware's per-run state and tick arithmetic."""

    table: Table
    executor: TableExecutor = field(init=False)
    controllers: tuple[WheelController, WheelController] = field(init=False)
    tick: int = 0  # run_tick: ticks since RUN, incremented first thing in a running tick
    ref_rate_q16: list[int] = field(default_factory=lambda: [0, 0])
    ref_pos_q32: list[int] = field(default_factory=lambda: [0, 0])  # 2^-32 count, int64
    meas_counts: list[int] = field(default_factory=lambda: [0, 0])
    meas_rate_q16: list[int] = field(default_factory=lambda: [0, 0])
    pwm: list[int] = field(default_factory=lambda: [0, 0])
    stall_ms: list[int] = field(default_factory=lambda: [0, 0])
    since_frame_ms: int = 0
    countdown: int = 1  # telemetry_countdown_: the first running tick sends
    table_end: bool = False
    stop_step: list[int] = field(default_factory=lambda: [0, 0])  # STOPPING: ramp steps, Q16
    stop_ticks: int = 0  # STOPPING: ticks since the ramp began

    def __post_init__(self) -> None:
        self.executor = TableExecutor(self.table)
        self.controllers = (WheelController(), WheelController())

    # The integer counts of a Q32 position (bits 32..63 as int32) for telemetry.
    def ref_counts(self, w: int) -> int:
        return as_i32(self.ref_pos_q32[w] >> 32)

    # STOPPING from the next tick (Device::begin_stop): each wheel's step is stop_ramp, or
    # 4 ((|rate| >> 8) + 1) (more than |rate| / 64) when that is more, so that any rate reaches 0
    # within STOP_RAMP_TICKS.
    def begin_stop(self, stop_ramp: int) -> None:
        assert STOP_RAMP_TICKS == 64
        self.stop_ticks = 0
        for w in (0, 1):
            fast = (((abs(self.ref_rate_q16[w]) & 0xFFFFFFFF) >> 8) + 1) << 2
            self.stop_step[w] = max(fast, stop_ramp)

    # One running or stopping tick with the encoder deltas of the last period.
    def step(
        self,
        delta: tuple[int, int],
        running: bool,
        gains: tuple[Gains, Gains],
        params: dict[str, int],
        tick_ms: int,
    ) -> TickResult:
        self.tick += 1
        ramp_done = False
        if running:
            self.executor.step()
            for w in (0, 1):
                wheel = self.executor.wheels[w]
                self.ref_rate_q16[w] = wrap32(wheel.r >> 16)
                self.ref_pos_q32[w] = wheel.p
        else:
            for w in (0, 1):
                self.ref_rate_q16[w] = ramp_to_zero(self.ref_rate_q16[w], self.stop_step[w])
                self.ref_pos_q32[w] = wrap64(self.ref_pos_q32[w] + (self.ref_rate_q16[w] << 16))
            ramp_done = self.ref_rate_q16 == [0, 0]
        flags, bits = 0, 0
        if any(abs(d) * 1000 > ENCODER_MAX_COUNTS_PER_S * tick_ms for d in delta):
            bits |= Fault.ENCODER_OVERRUN  # what the AVR decoder reports (hal tick_counts)
        for w in (0, 1):
            sat, stalled = self._control_wheel(w, delta[w], gains[w], params, tick_ms)
            flags |= sat << w
            bits |= stalled << (1 + w)  # STALL_LEFT = bit 1, STALL_RIGHT = bit 2
        if not running:  # the ramp ends within STOP_RAMP_TICKS; should it not, the deadline does
            self.stop_ticks += 1
            if self.stop_ticks > STOP_DEADLINE_TICKS:
                bits |= Fault.STOP_TIMEOUT
        follow_q4 = params["following_error_max"] * 16  # the controller's Q4 error; 0: off
        if follow_q4 and any(abs(c.e_pos4) > follow_q4 for c in self.controllers):
            bits |= Fault.FOLLOWING_ERROR  # Device::following_error_faults
        if params["link_timeout_ms"]:
            if self.since_frame_ms < 0xFFFF - tick_ms:
                self.since_frame_ms += tick_ms
            # whole ticks since the one after the frame: the frame came up to a tick earlier,
            # so the timeout has surely passed one tick later (device_control.cpp, spec §8)
            if self.since_frame_ms >= params["link_timeout_ms"] + tick_ms:
                bits |= Fault.LINK_TIMEOUT
        done_now = running and self.executor.finished
        self.table_end |= done_now
        send = ramp_done or bits != 0
        divider = params["telemetry_divider"]
        if divider:
            self.countdown = (self.countdown - 1) & 0xFF
            if self.countdown == 0:
                self.countdown, send = divider, True
        flags |= TelemetryFlag.TABLE_END * self.table_end
        return TickResult(
            (self.pwm[0], self.pwm[1]), int(flags), int(bits), done_now, ramp_done, send
        )

    # Controller and stall check of one wheel (Device::control_wheel): (saturated, stalled).
    def _control_wheel(
        self, w: int, delta: int, g: Gains, params: dict[str, int], tick_ms: int
    ) -> tuple[bool, bool]:
        self.meas_counts[w] = as_i32(self.meas_counts[w] + delta)
        self.meas_rate_q16[w] = as_i32(delta << 16)
        pwm, sat = self.controllers[w].step(
            g,
            self.ref_rate_q16[w],
            (self.ref_pos_q32[w] >> 24) & 0xFFFFFFFF,
            self.meas_counts[w],
            self.meas_rate_q16[w],
        )
        self.pwm[w] = pwm
        stall_time = params["stall_time_ms"]
        if stall_time and pwm != 0 and abs(pwm) >= params["stall_pwm"] and delta == 0:
            self.stall_ms[w] = (self.stall_ms[w] + tick_ms) & 0xFFFF
            return sat, self.stall_ms[w] >= stall_time
        self.stall_ms[w] = 0
        return sat, False


# Signed duty (-1..1) for a PWM command: the firmware's timer compare value (|pwm| * 25) >> 5
# out of TOP = 800, negative when the command is (polarity bit `inverted` flips it).
def duty_of(pwm: int, inverted: bool) -> float:
    counts = (abs(pwm) * 25) >> 5
    duty = counts / PWM_TIMER_TOP
    return -duty if (pwm < 0) != inverted else duty
