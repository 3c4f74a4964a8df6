"""What the firmware's control tick does during a run, in simulated time, with the plant attached.

Per tick: read both encoders, step the reference executor (or the STOP ramp), run the bit-exact
controller, set the PWM, check stall and the outputs for telemetry. The plant integrates between
ticks with the PWM held, as the motor driver holds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uktool.emulator import plant as pm
from uktool.emulator.controller import Gains, WheelController, as_i32
from uktool.protocol.generated import PWM_FULL_SCALE
from uktool.trajectory.executor import TableExecutor
from uktool.trajectory.format import Table


# Advance the plant from its time to `t_s` with `duty` held: one exact step (or 100 µs steps).
def advance_plant(params: pm.PlantParams, state: pm.PlantState, duty: tuple[float, float],
                  t_s: float, fine: bool) -> pm.PlantState:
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
        rates[i], delta[i] = pm.wheel_step(params, state.rate_radps[i],
                                           pm.drive_radps(params, i, duty[i]), dt)
    ds = params.wheel_radius_m * (delta[0] + delta[1]) / 2.0
    dphi = params.wheel_radius_m * (delta[1] - delta[0]) / params.track_width_m
    mid = state.heading_rad + dphi / 2.0
    return pm.PlantState(
        t_s=t_s, rate_radps=(rates[0], rates[1]),
        angle_rad=(state.angle_rad[0] + delta[0], state.angle_rad[1] + delta[1]),
        x_m=state.x_m + ds * math.cos(mid), y_m=state.y_m + ds * math.sin(mid),
        heading_rad=state.heading_rad + dphi,
    )


# True when a wheel becomes blocked strictly inside (t0, t1): that interval needs fine steps.
def _block_inside(params: pm.PlantParams, t0: float, t1: float) -> bool:
    return any(at is not None and t0 + 0.5 * pm.STEP_S < at < t1 for at in params.block_at_s)


@dataclass
class TickResult:
    """What one control tick of a run produced (for telemetry and the state machine)."""

    ref_counts: tuple[int, int]
    meas_counts: tuple[int, int]
    ref_rate_q16: tuple[int, int]
    meas_rate_q16: tuple[int, int]
    pwm: tuple[int, int]
    saturated: tuple[bool, bool]
    table_done: bool = False  # the executor passed its last tick on this tick
    stopped: bool = False  # the ramp reached zero: motors off, run over
    stalled: tuple[bool, bool] = (False, False)


@dataclass
class Run:
    """One run of a stored table: executor, STOP ramp, controllers and stall timers."""

    table: Table
    counts0: tuple[int, int]
    executor: TableExecutor = field(init=False)
    controllers: tuple[WheelController, WheelController] = field(init=False)
    tick: int = 0  # ticks executed since RUN
    stopping: bool = False
    past_end: bool = False
    ramp_rate_q16: list[int] = field(default_factory=lambda: [0, 0])
    ramp_pos_q16: list[int] = field(default_factory=lambda: [0, 0])
    prev_counts: tuple[int, int] = (0, 0)
    stall_us: list[int] = field(default_factory=lambda: [0, 0])
    last_pwm: tuple[int, int] = (0, 0)

    def __post_init__(self) -> None:
        self.executor = TableExecutor(self.table)
        self.controllers = (WheelController(), WheelController())
        self.prev_counts = self.counts0

    # Begin the controlled stop: ramp both references from their current rates.
    def start_stop(self) -> None:
        self.stopping = True

    # References of this tick, per wheel: (rate_q16, position_q16) from the executor or the ramp.
    def _references(self, stop_ramp_q16: int) -> tuple[list[tuple[int, int]], bool]:
        done_now = False
        if not self.stopping:
            if self.executor.finished:
                done_now = True
                self.past_end = True
                self.stopping = True
            else:
                out = self.executor.step()
                for i in (0, 1):
                    self.ramp_rate_q16[i], self.ramp_pos_q16[i] = out[i]
                return [out[0], out[1]], False
        refs = []
        for i in (0, 1):
            r = self.ramp_rate_q16[i]
            r = 0 if abs(r) <= stop_ramp_q16 else r - stop_ramp_q16 * (1 if r > 0 else -1)
            self.ramp_rate_q16[i] = r
            self.ramp_pos_q16[i] += r
            refs.append((r, self.ramp_pos_q16[i]))
        return refs, done_now

    # One control tick with the encoder counts read at its start; returns what it did.
    def step(self, counts: tuple[int, int], gains: tuple[Gains, Gains], stop_ramp_q16: int,
             stall_pwm: int, stall_time_us: int, period_us: int) -> TickResult:
        meas = tuple(as_i32(counts[i] - self.counts0[i]) for i in (0, 1))
        meas_rate = tuple(as_i32((counts[i] - self.prev_counts[i]) << 16) for i in (0, 1))
        stalled = self._stall(counts, stall_pwm, stall_time_us, period_us)
        self.prev_counts = counts
        refs, done_now = self._references(stop_ramp_q16)
        self.tick += 1
        ref_counts = tuple(as_i32(refs[i][1] >> 16) for i in (0, 1))
        if self.stopping and refs[0][0] == 0 and refs[1][0] == 0:
            self.last_pwm = (0, 0)
            return TickResult(ref_counts, meas, (0, 0), meas_rate, (0, 0), (False, False),
                              table_done=done_now, stopped=True, stalled=stalled)
        pwm, sat = [0, 0], [False, False]
        for i in (0, 1):
            pwm[i], sat[i] = self.controllers[i].step(gains[i], refs[i][0],
                                                      refs[i][1] & 0xFFFFFFFF, meas[i],
                                                      meas_rate[i])
        self.last_pwm = (pwm[0], pwm[1])
        return TickResult(ref_counts, meas, (refs[0][0], refs[1][0]), meas_rate,
                          self.last_pwm, (sat[0], sat[1]), table_done=done_now, stalled=stalled)

    # Stall timers: |pwm| at or above stall_pwm on the previous tick and no count since.
    def _stall(self, counts: tuple[int, int], stall_pwm: int, stall_time_us: int,
               period_us: int) -> tuple[bool, bool]:
        out = [False, False]
        for i in (0, 1):
            if stall_time_us and abs(self.last_pwm[i]) >= stall_pwm and \
                    counts[i] == self.prev_counts[i]:
                self.stall_us[i] += period_us
                out[i] = self.stall_us[i] >= stall_time_us
            else:
                self.stall_us[i] = 0
        return out[0], out[1]


# Signed duty (-1..1) the driver applies for a PWM command in PWM_FULL_SCALE units.
def duty_of(pwm: int, inverted: bool) -> float:
    duty = pwm / PWM_FULL_SCALE
    return -duty if inverted else duty
