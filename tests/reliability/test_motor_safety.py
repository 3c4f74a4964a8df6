"""Motor safety on both targets (issue 13): a wheel that cannot follow its reference raises
FOLLOWING_ERROR and stops instead of reversing at full power when its position error wraps.

Each test runs on the Python emulator and on the firmware on simavr (the `target` fixture)."""

from __future__ import annotations

import pytest

from tests.protocol.test_targets import constant_table
from uktool.device.session import Device
from uktool.sim.controller import Gains, WheelController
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
