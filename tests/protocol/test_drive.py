"""DRIVE on every target (the Python emulator and the firmware on simavr): streamed setpoints in
RATE and PWM mode, their legality, the hold_ms failsafe, STOP, and the polarity swap bits.

Expected numbers come from protocol/uktool-protocol.yaml: a RATE reference slews by stop_ramp per
tick, a DRIVE's hold expires on the first tick at least hold_ms after it (whole ticks counted from
the one after it, as the link timeout), PWM setpoints are clamped to pwm_limit."""

from __future__ import annotations

import math
import time

import pytest

from uktool.device.session import PARAMS_BY_NAME, Device
from uktool.wire import generated as g
from uktool.wire.link import NakError

E, M = g.ErrorCode, g.DriveMode
TICK_MS = 10
END_EVENTS = (g.EventCode.STOPPED, g.EventCode.FAULT_RAISED, g.EventCode.DRIVE_TIMEOUT)


@pytest.fixture
def dev(robot_factory):
    with robot_factory() as robot, Device.open(robot.url) as d:
        yield d


# The error a request gets, as a name (the host-side checks of Device.drive bypassed).
def refusal(dev: Device, msg) -> str:
    reply = dev.link.request(msg, check=False)
    assert isinstance(reply, g.Nak), f"{msg.NAME} was not refused: {reply}"
    return E(reply.error).name


# Drive with (mode, left, right, hold_ms), repeating the DRIVE every `resend_ticks` ticks of
# device time until `ticks`, then STOP (stop=True) or fall silent; collect until an end event
# (STOPPED, FAULT_RAISED, and DRIVE_TIMEOUT unless `past_timeout`).
def drive_collect(
    dev: Device,
    mode: int,
    left: int,
    right: int,
    *,
    hold_ms: int = 2000,
    ticks: int = 0,
    resend_ticks: int = 25,
    stop: bool = False,
    past_timeout: bool = False,
    timeout_s: float = 60.0,
) -> tuple[list[g.Telemetry], list[g.Event]]:
    dev.drive(mode, left, right, hold_ms)
    telemetry: list[g.Telemetry] = []
    events: list[g.Event] = []
    deadline = time.monotonic() + timeout_s
    last_sent, stopped = 0, False
    for msg in dev.messages():
        assert time.monotonic() < deadline, "the drive did not end"
        if isinstance(msg, g.Telemetry):
            telemetry.append(msg)
            if msg.state != g.State.DRIVING or stopped:
                continue
            if msg.tick >= ticks:
                if stop:
                    dev.request(g.Stop())
                    stopped = True
            elif msg.tick - last_sent >= resend_ticks:
                dev.drive(mode, left, right, hold_ms)
                last_sent = msg.tick
            continue
        if msg.code == g.EventCode.BOOT:
            continue  # the power-up's, not yet taken
        events.append(msg)
        if msg.code == g.EventCode.DRIVE_TIMEOUT and past_timeout and mode == M.RATE:
            continue
        if msg.code in END_EVENTS:
            break
    return telemetry, events


def test_drive_legality_and_bounds(dev):
    dev.request(g.ParamDefaults())
    limit_q16 = g.DRIVE_RATE_MAX_Q16
    for bad in (
        g.Drive(M.PWM, g.PWM_FULL_SCALE + 1, 0, 100),
        g.Drive(M.PWM, 0, -g.PWM_FULL_SCALE - 1, 100),
        g.Drive(M.RATE, limit_q16 + 1, 0, 100),
        g.Drive(M.RATE, 0, -limit_q16 - 1, 100),
        g.Drive(M.RATE, 0, 0, 0),
        g.Drive(M.RATE, 0, 0, g.DRIVE_HOLD_MS_MAX + 1),
        g.Drive(2, 0, 0, 100),
    ):
        assert refusal(dev, bad) == "OUT_OF_RANGE", bad
    assert dev.status().state in (g.State.IDLE, g.State.READY)  # refused: nothing changed
    dev.drive(M.PWM, 0, 0, 2000)
    assert dev.status().state == g.State.DRIVING
    assert refusal(dev, g.Drive(M.RATE, 0, 0, 2000)) == "ILLEGAL_STATE"  # stop first
    assert refusal(dev, g.Drive(M.PWM, 2000, 0, 2000)) == "OUT_OF_RANGE"
    assert refusal(dev, g.UploadBegin(100, 0)) == "ILLEGAL_STATE"
    assert refusal(dev, g.Run(0)) == "ILLEGAL_STATE"
    assert refusal(dev, g.ParamSet(PARAMS_BY_NAME["kp"][0], 1)) == "ILLEGAL_STATE"
    assert refusal(dev, g.ParamDefaults()) == "ILLEGAL_STATE"
    assert isinstance(dev.request(g.ClearFault()), g.Ack)  # noop
    assert isinstance(dev.request(g.ParamGet(PARAMS_BY_NAME["kp"][0])), g.ParamValue)
    dev.drive(M.PWM, 10, -10, 2000)  # same mode: new setpoints
    assert dev.status().state == g.State.DRIVING
    dev.estop()
    with pytest.raises(NakError, match="FAULT_ACTIVE"):
        dev.drive(M.PWM, 0, 0, 100)
    assert dev.estop_clear().state in (g.State.IDLE, g.State.READY)


def test_rate_drive_reaches_the_set_rate_within_the_ramp(dev):
    dev.request(g.ParamDefaults())
    ramp_q16 = PARAMS_BY_NAME["stop_ramp"][6]
    rate = 6.0  # counts per tick
    target = round(rate * 65536)
    telemetry, events = drive_collect(dev, M.RATE, target, -target, ticks=170, stop=True)
    assert [g.EventCode(e.code).name for e in events] == ["STOPPED"]
    driving = [t for t in telemetry if t.state == g.State.DRIVING]
    assert driving[0].tick == 1 and driving[0].left_ref_rate_q16 == ramp_q16
    ramp_ticks = math.ceil(target / ramp_q16)
    by_tick = {t.tick: t for t in driving}
    assert by_tick[ramp_ticks].left_ref_rate_q16 == target
    assert by_tick[ramp_ticks].right_ref_rate_q16 == -target
    assert by_tick[ramp_ticks - 1].left_ref_rate_q16 == target - ramp_q16
    # Once the reference has settled (the ramp plus the controller's few ticks), the wheels turn
    # at the set rate: over 100 ticks the counts follow the reference within a revolution's 2 %.
    a, b = by_tick[ramp_ticks + 40], by_tick[ramp_ticks + 140]
    for side, sign in (("left", 1), ("right", -1)):
        meas = getattr(b, f"{side}_meas_counts") - getattr(a, f"{side}_meas_counts")
        assert abs(meas - sign * rate * 100) <= 0.02 * 1440, (side, meas)
        err = getattr(b, f"{side}_ref_counts") - getattr(b, f"{side}_meas_counts")
        assert abs(err) < PARAMS_BY_NAME["following_error_max"][6] / 4, (side, err)
    stopping = [t for t in telemetry if t.state == g.State.STOPPING]
    assert stopping and len(stopping) <= ramp_ticks + 2  # the normal STOP ramp
    assert dev.status().state in (g.State.IDLE, g.State.READY)


def test_pwm_drive_turns_each_wheel_the_commanded_way(dev):
    dev.request(g.ParamDefaults())
    dev.param_set("pwm_limit", 500)
    telemetry, events = drive_collect(dev, M.PWM, 400, -600, ticks=60, stop=True)
    assert [g.EventCode(e.code).name for e in events] == ["STOPPED"]
    driving = [t for t in telemetry if t.state == g.State.DRIVING]
    last = driving[-1]
    assert (last.left_pwm, last.right_pwm) == (400, -500)  # clamped to pwm_limit
    assert last.flags & g.TelemetryFlag.SAT_RIGHT and not last.flags & g.TelemetryFlag.SAT_LEFT
    assert last.left_meas_counts > 100 and last.right_meas_counts < -100
    for t in driving:  # open loop: no reference but the measurement
        assert (t.left_ref_rate_q16, t.right_ref_rate_q16) == (0, 0)
        assert (t.left_ref_counts, t.right_ref_counts) == (t.left_meas_counts, t.right_meas_counts)
    st = dev.status()  # STOP in PWM mode: motors off at once, no ramp
    assert st.state in (g.State.IDLE, g.State.READY)
    assert not [t for t in telemetry if t.state == g.State.STOPPING]
    dev.request(g.ParamDefaults())


@pytest.mark.parametrize("mode", [M.PWM, M.RATE])
def test_hold_expiry_stops_the_wheels(dev, mode):
    dev.request(g.ParamDefaults())
    hold_ms = 150
    value = 300 if mode == M.PWM else 4 << 16
    telemetry, events = drive_collect(
        dev, mode, value, value, hold_ms=hold_ms, ticks=10**6, resend_ticks=10**6, past_timeout=True
    )
    codes = [g.EventCode(e.code).name for e in events]
    assert codes == (["DRIVE_TIMEOUT"] if mode == M.PWM else ["DRIVE_TIMEOUT", "STOPPED"])
    timeout = events[0]
    expire_tick = hold_ms // TICK_MS + 1  # the first tick at least hold_ms after the DRIVE
    assert timeout.tick == timeout.detail == expire_tick
    assert not timeout.fault_bits  # not a fault
    if mode == M.PWM:  # motors off in the tick that expired
        assert timeout.state in (g.State.IDLE, g.State.READY)
        assert (telemetry[-1].tick, telemetry[-1].left_pwm) == (expire_tick, 0)
    else:  # the STOP ramp from the next tick: 4 counts/tick at 0.5 per tick
        ramp_ticks = math.ceil((4 << 16) / PARAMS_BY_NAME["stop_ramp"][6])
        assert events[1].tick <= expire_tick + ramp_ticks + 1
    assert not [t for t in telemetry if t.tick > events[-1].tick]
    assert dev.status().state in (g.State.IDLE, g.State.READY)


@pytest.mark.parametrize(("polarity", "moves"), [(16, "right"), (48, "left")])
def test_swap_bits_route_commands_and_counts(dev, polarity, moves):
    dev.request(g.ParamDefaults())
    dev.param_set("polarity", polarity)
    telemetry, _events = drive_collect(dev, M.PWM, 400, 0, ticks=50, stop=True)
    last = [t for t in telemetry if t.state == g.State.DRIVING][-1]
    # bit 4: the left command drives the right-hand motor; bit 5 as well: its counts come back
    # as the left wheel's.
    still = "left" if moves == "right" else "right"
    assert getattr(last, f"{moves}_meas_counts") > 100, last
    assert getattr(last, f"{still}_meas_counts") == 0, last
    dev.request(g.ParamDefaults())
