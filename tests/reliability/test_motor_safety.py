"""Motor safety on both targets (issue 13): a wheel that cannot follow its reference raises
FOLLOWING_ERROR and stops instead of reversing at full power when its position error wraps; a
STOP (or the ramp after a table that ends at speed) always ends within a bounded time.

Each test runs on the Python emulator and on the firmware on simavr (the `target` fixture)."""

from __future__ import annotations

import time

import pytest

from tests.conftest import start_robot
from tests.protocol.test_targets import PERIOD_US, constant_table
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.sim.controller import Gains, WheelController
from uktool.trajectory.format import SLOPE, Segment, Table, TableHeader, encode_table
from uktool.wire import generated as g


# Run `table` until the device raises a fault (or `limit` telemetry frames): (telemetry, event).
def run_until_fault(dev: Device, table: bytes, limit: int = 3000) -> tuple[list, g.Event | None]:
    dev.upload(table)
    dev.run()
    telemetry: list[g.Telemetry] = []
    for msg in dev.messages():
        if isinstance(msg, g.Telemetry):
            telemetry.append(msg)
            if len(telemetry) >= limit:
                return telemetry, None
        elif msg.code == g.EventCode.FAULT_RAISED:
            return telemetry, msg
        elif msg.code == g.EventCode.STOPPED:
            return telemetry, None
    raise AssertionError("unreachable")


# The repro: pwm_limit 200 and a constant 40 counts/tick table. Before: at tick 988 the
# position error passed 32,768 counts, the PWM flipped from +200 to -200 and the wheels turned
# backwards with no fault. Now the following error stops the motors at following_error_max.
def test_a_wheel_that_cannot_follow_raises_following_error_instead_of_reversing(robot_factory):
    with robot_factory() as robot, Device.open(robot.url) as dev:
        dev.request(g.ParamDefaults())
        limit = dev.param_get("following_error_max")
        dev.param_set("pwm_limit", 200)
        telemetry, fault = run_until_fault(dev, constant_table(3000, 40.0))
        status = dev.status()
    assert fault is not None, "no fault in 30 s of a reference the motor cannot follow"
    assert fault.detail == g.Fault.FOLLOWING_ERROR, hex(fault.detail)
    assert status.state == g.State.FAULT and status.fault_bits & g.Fault.FOLLOWING_ERROR
    lag = [t.left_ref_counts - t.left_meas_counts for t in telemetry]
    print(
        f"figure: {robot.target}: FOLLOWING_ERROR at tick {fault.tick}, "
        f"lag {max(lag)} counts (limit {limit}), min pwm {min(t.left_pwm for t in telemetry)}"
    )
    assert all(t.left_pwm >= 0 and t.right_pwm >= 0 for t in telemetry), "a wheel reversed"
    assert max(lag) <= limit + 40  # the last frame is the fault's tick, the limit + 1 tick
    assert fault.tick < 988  # long before the old wrap


# The second repro: default parameters and a reference above the motor's top speed (before:
# full reverse for 265 ticks).
def test_a_reference_above_top_speed_raises_following_error(robot_factory):
    with robot_factory() as robot, Device.open(robot.url) as dev:
        dev.request(g.ParamDefaults())
        telemetry, fault = run_until_fault(dev, constant_table(3000, 100.0))
    assert fault is not None and fault.detail == g.Fault.FOLLOWING_ERROR, fault
    assert all(t.left_pwm >= 0 and t.right_pwm >= 0 for t in telemetry), "a wheel reversed"
    print(f"figure: {robot.target}: top-speed FOLLOWING_ERROR at tick {fault.tick}")


@pytest.mark.parametrize("lag", [32_767, 32_768, 40_000, 100_000, 2**23 - 1])
@pytest.mark.parametrize("sign", [1, -1])
def test_the_position_error_saturates_with_its_sign(lag, sign):
    # The controller twin (bit-exact with the firmware): only kx acts; the command is the full
    # pwm_limit in the direction of the error at any lag, where the Q16 error wrapped at 2^15.
    ctl = WheelController()
    meas = 1000
    pwm, sat = ctl.step(Gains(0, 0, 2 << 16, 0, 0, 200), 0, ((meas + sign * lag) << 8), meas, 0)
    assert (pwm, sat) == (sign * 200, True)


# A constant-rate table whose last tick still runs at the rate (no ramp down at the end).
def open_ended_table(ticks: int, rate_counts_per_tick: float, slope_shift: int = 24) -> bytes:
    a = round(rate_counts_per_tick * 2**32) >> slope_shift
    segs = (Segment(SLOPE, 1, a), Segment(SLOPE, ticks - 1, 0))
    header = TableHeader(PERIOD_US, 1440, 32_500, 200_000, ticks, slope_shift, 0)
    return encode_table(Table(header, segs, segs))


# Events of a run from RUN to its end (STOPPED or a fault) by code, with STOP sent after
# `stop_after` telemetry frames (None: no STOP); key -1: the first STOPPING telemetry frame.
def run_events(dev: Device, table: bytes, stop_after: int | None) -> dict[int, g.Event]:
    dev.upload(table)
    dev.run()
    events: dict[int, g.Event] = {}
    frames = 0
    for msg in dev.messages():
        if isinstance(msg, g.Telemetry):
            frames += 1
            if frames == stop_after:
                dev.request(g.Stop())
            if msg.state == g.State.STOPPING and -1 not in events:  # the ramp's first tick
                events[-1] = g.Event(
                    code=-1, state=msg.state, fault_bits=0, tick=msg.tick, detail=0
                )
            assert frames < 5000, "the run did not end"
        else:
            events[msg.code] = msg
            if msg.code in (g.EventCode.STOPPED, g.EventCode.FAULT_RAISED):
                return events
    raise AssertionError("unreachable")


# The repro: stop_ramp = 1 (2^-16 count/tick per tick) was legal, and 5 s after STOP the
# robot still ran at 20 counts/tick. Now a stop ends within STOP_RAMP_TICKS from any rate, up to
# the fastest the controller takes (16,384 counts/tick; the following-error and stall checks are
# off so that the wheels are still driven when STOP comes).
@pytest.mark.parametrize("rate", [20.0, 16_000.0])
def test_a_stop_at_the_smallest_stop_ramp_ends_within_the_ramp_bound(robot_factory, rate):
    with robot_factory() as robot, Device.open(robot.url) as dev:
        dev.request(g.ParamDefaults())
        for name, value in (("stop_ramp", 1), ("following_error_max", 0), ("stall_time_ms", 0)):
            dev.param_set(name, value)
        events = run_events(dev, constant_table(3000, rate), stop_after=50)
        status = dev.status()
    assert g.EventCode.STOPPED in events, events
    took = events[g.EventCode.STOPPED].tick - events[-1].tick + 1  # ramp ticks, the last included
    print(f"figure: {robot.target}: STOP from {rate:g} counts/tick at stop_ramp 1: {took} ticks")
    assert took <= g.STOP_RAMP_TICKS
    assert status.state == g.State.READY and status.fault_bits == 0


# A valid table whose last rate is not zero kept driving after TABLE_DONE at stop_ramp. The
# device always ramps down after the table (the compiled circle ends at speed); now that ramp
# ends within STOP_RAMP_TICKS too.
def test_a_table_ending_at_speed_ramps_down_within_the_bound(robot_factory):
    with robot_factory() as robot, Device.open(robot.url) as dev:
        dev.request(g.ParamDefaults())
        dev.param_set("stop_ramp", 1)
        events = run_events(dev, open_ended_table(200, 20.0), stop_after=None)
    done, stopped = events[g.EventCode.TABLE_DONE], events[g.EventCode.STOPPED]
    print(f"figure: {robot.target}: STOPPED {stopped.tick - done.tick} ticks after TABLE_DONE")
    assert done.tick == 200 and 0 < stopped.tick - done.tick <= g.STOP_RAMP_TICKS


# `uktool stop` (Device.stop) gave up after 10 s with rc 3 and never sent ESTOP. A device that
# does not stop (here an emulator whose STOP does nothing: the host's logic is what is tested)
# now gets an ESTOP once the device's own stop deadline has passed.
# Python emulator only: a firmware whose STOP does nothing cannot be made.
def test_stop_sends_estop_when_the_device_is_still_running_past_the_deadline(tmp_path, monkeypatch):
    from uktool.sim.emulator import SimDevice

    monkeypatch.setattr(SimDevice, "_do_stop", lambda self, msg: g.Ack())
    with start_robot("python", tmp_path, realtime=1) as robot, Device.open(robot.url) as dev:
        dev.request(g.ParamDefaults())
        dev.upload(constant_table(3000))
        dev.run()
        start = time.monotonic()
        with pytest.raises(DeviceError, match="ticks after STOP: sent ESTOP, the device is FAULT"):
            dev.stop()
        took = time.monotonic() - start
        status = dev.status()
    assert status.state == g.State.FAULT and status.fault_bits & g.Fault.ESTOP
    deadline = g.STOP_DEADLINE_TICKS * PERIOD_US / 1e6  # 1 s of device ticks, then 10 more
    assert deadline <= took <= deadline + 1.0, took


# Gains for a motor of gain 3000 rad/s per duty: a step to 650 counts/tick peaks near 740 (with the
# position term kx its overshoot reached 867, near the C++ decoder's ~87,000 counts/s limit), with
# the following-error and stall checks off (bench/encoder_rate.py uses them).
FAST_MOTOR_PARAMS = (
    ("ff_left", 9_750),
    ("ff_right", 9_750),
    ("kp", 16_384),
    ("ki", 1_024),
    ("kx", 0),
    ("following_error_max", 0),
    ("stall_time_ms", 0),
)


# A 2 s run at `rate` counts/tick on the fast motor: (telemetry, the fault event or None).
def fast_run(robot_factory, rate: float) -> tuple[list, g.Event | None]:
    with robot_factory(gain=3000.0) as robot, Device.open(robot.url) as dev:
        dev.request(g.ParamDefaults())
        for name, value in FAST_MOTOR_PARAMS:
            dev.param_set(name, value)
        telemetry, fault = run_until_fault(dev, constant_table(200, rate))
    return telemetry, fault


# The AVR encoder accumulator was one signed byte per wheel per 2 ms: above 63,500 counts/s it
# wrapped (71,414 counts/s read as -37,956). With 16-bit accumulators 65,000 counts/s is counted
# exactly on both targets.
def test_an_encoder_above_the_old_byte_limit_is_counted_exactly(robot_factory):
    telemetry, fault = fast_run(robot_factory, 650.0)
    assert fault is None, hex(fault.detail)
    steady = [t.left_meas_rate_q16 / 65536 for t in telemetry if 100 <= t.tick <= 190]
    print(f"figure: steady 65,000 counts/s measured {min(steady):.0f}..{max(steady):.0f}/tick")
    assert all(600 <= r <= 700 for r in steady), (min(steady), max(steady))
    end = telemetry[-1]
    assert abs(end.left_meas_counts - end.left_ref_counts) < 0.05 * end.left_ref_counts


# Faster than the decoder samples (~110,000 counts/s on the ATmega328P): both channels change
# between two samples; the device faults with ENCODER_OVERRUN instead of driving on wrong counts
# (before: a 100 counts/tick reference locked into a full-PWM runaway). The emulator models the
# same limit.
def test_an_encoder_faster_than_the_decoder_raises_encoder_overrun(robot_factory):
    telemetry, fault = fast_run(robot_factory, 1200.0)
    assert fault is not None and fault.detail & g.Fault.ENCODER_OVERRUN, fault
    top = max(t.left_meas_rate_q16 / 65536 for t in telemetry)
    print(f"figure: ENCODER_OVERRUN at tick {fault.tick}, largest measured {top:.0f} counts/tick")
    assert top > 0  # never a wrapped, negative rate
