"""What the firmware's control tick does during a run (firmware/src/core/device_control.cpp).

Per tick: the encoder deltas of the last period, the reference executor (or the STOP ramp, or the
streamed DRIVE setpoints), the bit-exact controller, the PWM command, stall, link-timeout and
DRIVE hold checks, the telemetry decision. The plant integrates between ticks with the PWM held,
as the motor driver holds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uktool.sim import plant as pm
from uktool.sim.controller import Gains, WheelController, as_i32
from uktool.trajectory.executor import TableExecutor, wrap32, wrap64
from uktool.trajectory.format import Table
from uktool.wire.generated import (
    STOP_DEADLINE_TICKS,
    STOP_RAMP_TICKS,
    DriveMode,
    Fault,
    TelemetryFlag,
)

PWM_TIMER_TOP = 800  # firmware/src/core/config.h PWM_TOP: Timer1 counts per PWM period
# The fastest encoder the ATmega328P's pin-change decoder samples without missing edges, measured
# on simavr (bench/encoder_rate.py: 109,600 counts/s counted exactly, 111,600 overran, with the
# assembly interrupt of encoder_avr.S): beyond it both channels change between two samples and
# the firmware faults with ENCODER_OVERRUN.
ENCODER_MAX_COUNTS_PER_S = 110_000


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
    drive_timeout: bool = False  # DRIVING: the last DRIVE's hold_ms ran out on this tick


# Phases of a run's tick: the table replays, the STOP ramp runs, or DRIVE setpoints drive.
RUNNING, STOPPING, DRIVING = "running", "stopping", "driving"


# Move a Q16 rate towards zero by `step`, never past zero (the STOP ramp).
def ramp_to_zero(rate: int, step: int) -> int:
    if rate > 0:
        return rate - step if rate > step else 0
    if rate < 0:
        return rate + step if rate < -step else 0
    return 0


# Move a Q16 rate towards `target` by at most `step` (the RATE-mode DRIVE slew, slew_toward()).
def slew_toward(rate: int, target: int, step: int) -> int:
    if rate < target:
        return rate + step if target - rate > step else target
    if rate > target:
        return rate - step if rate - target > step else target
    return rate


# An open-loop PWM setpoint clamped to +-pwm_limit: (pwm, saturation direction).
def clamp_pwm(setpoint: int, limit: int) -> tuple[int, int]:
    if setpoint > limit:
        return limit, 1
    if setpoint < -limit:
        return -limit, -1
    return setpoint, 0


@dataclass
class DriveSetpoints:
    """The streamed setpoints of DRIVING (firmware DriveState): mode, targets, hold timer."""

    mode: int  # DriveMode
    target: list[int]  # RATE: Q16.16 counts/tick; PWM: PWM_FULL_SCALE units
    hold_ms: int
    since_ms: int = 0  # whole ticks since the DRIVE, in ms


@dataclass
class Run:
    """One run of a stored table (or of a streamed one: its executor is given; or a drive: no
    table), with the firmware's per-run state and tick arithmetic."""

    table: Table | None
    drive: DriveSetpoints | None = None
    executor: TableExecutor | None = None  # a streamed run's is set after construction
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
        if self.table is not None:
            self.executor = TableExecutor(self.table)
        self.controllers = (WheelController(), WheelController())

    # True while PWM-mode DRIVE setpoints drive the motors open loop.
    @property
    def open_loop(self) -> bool:
        return self.drive is not None and self.drive.mode == DriveMode.PWM

    # The integer counts of a Q32 position (bits 32..63 as int32) for telemetry.
    def ref_counts(self, w: int) -> int:
        return as_i32(self.ref_pos_q32[w] >> 32)

    # STOPPING from the next tick (Device::begin_stop): each wheel's step is stop_ramp, or
    # 4 ((|rate| >> 8) + 1) (more than |rate| / 64) when that is more, so that any rate reaches 0
    # within STOP_RAMP_TICKS.
    def begin_stop(self, stop_ramp: int) -> None:
        assert STOP_RAMP_TICKS == 64
        self.drive = None
        self.stop_ticks = 0
        for w in (0, 1):
            fast = (((abs(self.ref_rate_q16[w]) & 0xFFFFFFFF) >> 8) + 1) << 2
            self.stop_step[w] = max(fast, stop_ramp)

    # The references of a tick: the executor's, the STOP ramp's or the DRIVE setpoints'; True
    # once the STOP ramp reached zero.
    def _references(self, phase: str, stop_ramp: int) -> bool:
        if phase == RUNNING:
            assert self.executor is not None  # a table run
            self.executor.step()
            for w in (0, 1):
                pos_q32, rate_q32 = self.executor.wheel_q32(w)
                self.ref_rate_q16[w] = wrap32(rate_q32 >> 16)
                self.ref_pos_q32[w] = pos_q32
            return False
        for w in (0, 1):
            if phase == STOPPING:
                self.ref_rate_q16[w] = ramp_to_zero(self.ref_rate_q16[w], self.stop_step[w])
            elif self.open_loop:
                self.ref_rate_q16[w] = 0
            else:
                assert self.drive is not None  # DRIVING
                target = self.drive.target[w]
                self.ref_rate_q16[w] = slew_toward(self.ref_rate_q16[w], target, stop_ramp)
            self.ref_pos_q32[w] = wrap64(self.ref_pos_q32[w] + (self.ref_rate_q16[w] << 16))
        return phase == STOPPING and self.ref_rate_q16 == [0, 0]

    # PWM-mode DRIVING after the controllers ran: the clamped setpoints replace their commands
    # (Device::open_loop_step), with the saturation the flags report.
    def _open_loop(self, pwm_limit: int) -> None:
        assert self.drive is not None
        for w in (0, 1):
            self.pwm[w], self.controllers[w].sat_dir = clamp_pwm(self.drive.target[w], pwm_limit)

    # DRIVING: true once the last DRIVE's hold_ms has surely passed (whole ticks since the one
    # after it: the DRIVE came up to a tick earlier, as for the link timeout).
    def _hold_expired(self, tick_ms: int) -> bool:
        assert self.drive is not None
        if self.drive.since_ms < 0xFFFF - tick_ms:
            self.drive.since_ms += tick_ms
        return self.drive.since_ms >= self.drive.hold_ms + tick_ms

    # One running, stopping or driving tick with the encoder deltas of the last period.
    def step(
        self,
        delta: tuple[int, int],
        phase: str,
        gains: tuple[Gains, Gains],
        params: dict[str, int],
        tick_ms: int,
    ) -> TickResult:
        self.tick += 1
        running = phase == RUNNING
        ramp_done = self._references(phase, params["stop_ramp"])
        flags, bits = 0, 0
        if any(abs(d) * 1000 > ENCODER_MAX_COUNTS_PER_S * tick_ms for d in delta):
            bits |= Fault.ENCODER_OVERRUN  # what the AVR decoder reports (hal tick_counts)
        for w in (0, 1):
            self._measure_and_control(w, delta[w], gains[w])
        if self.open_loop:
            self._open_loop(params["pwm_limit"])
        for w in (0, 1):
            flags |= (self.controllers[w].sat_dir != 0) << w
            bits |= self._stall(w, delta[w], params, tick_ms) << (1 + w)  # STALL_LEFT: bit 1
        if phase == STOPPING:  # the ramp ends within STOP_RAMP_TICKS; if not, the deadline does
            self.stop_ticks += 1
            if self.stop_ticks > STOP_DEADLINE_TICKS:
                bits |= Fault.STOP_TIMEOUT
        follow_q4 = params["following_error_max"] * 16  # the controller's Q4 error; 0: off
        over = any(abs(c.e_pos4) > follow_q4 for c in self.controllers)
        if follow_q4 and over and not self.open_loop:  # open loop: no reference to follow
            bits |= Fault.FOLLOWING_ERROR  # Device::following_error_faults
        if params["link_timeout_ms"]:
            if self.since_frame_ms < 0xFFFF - tick_ms:
                self.since_frame_ms += tick_ms
            # whole ticks since the one after the frame: the frame came up to a tick earlier,
            # so the timeout has surely passed one tick later (device_control.cpp, spec §8)
            if self.since_frame_ms >= params["link_timeout_ms"] + tick_ms:
                bits |= Fault.LINK_TIMEOUT
        done_now = running and self.executor is not None and self.executor.finished
        self.table_end |= done_now
        expired = phase == DRIVING and self._hold_expired(tick_ms)
        send = ramp_done or bits != 0 or expired
        divider = params["telemetry_divider"]
        if divider:
            self.countdown = (self.countdown - 1) & 0xFF
            if self.countdown == 0:
                self.countdown, send = divider, True
        flags |= TelemetryFlag.TABLE_END * self.table_end
        return TickResult(
            (self.pwm[0], self.pwm[1]), int(flags), int(bits), done_now, ramp_done, send, expired
        )

    # Measurement and controller of one wheel (control_wheel_portable).
    def _measure_and_control(self, w: int, delta: int, g: Gains) -> None:
        self.meas_counts[w] = as_i32(self.meas_counts[w] + delta)
        self.meas_rate_q16[w] = as_i32(delta << 16)
        self.pwm[w], _sat = self.controllers[w].step(
            g,
            self.ref_rate_q16[w],
            (self.ref_pos_q32[w] >> 24) & 0xFFFFFFFF,
            self.meas_counts[w],
            self.meas_rate_q16[w],
        )

    # Stall check of one wheel after its command is known (Device::stall_faults): stalled?
    def _stall(self, w: int, delta: int, params: dict[str, int], tick_ms: int) -> bool:
        pwm = self.pwm[w]
        stall_time = params["stall_time_ms"]
        if stall_time and pwm != 0 and abs(pwm) >= params["stall_pwm"] and delta == 0:
            self.stall_ms[w] = (self.stall_ms[w] + tick_ms) & 0xFFFF
            return self.stall_ms[w] >= stall_time
        self.stall_ms[w] = 0
        return False


# Signed duty (-1..1) for a PWM command: the firmware's timer compare value (|pwm| * 25) >> 5
# out of TOP = 800, negative when the command is (polarity bit `inverted` flips it).
def duty_of(pwm: int, inverted: bool) -> float:
    counts = (abs(pwm) * 25) >> 5
    duty = counts / PWM_TIMER_TOP
    return -duty if (pwm < 0) != inverted else duty
