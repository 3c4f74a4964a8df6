"""Failsafes on both targets, timed on the plant: a host that vanishes mid-run, a blocked wheel,
ESTOP during a run, in a flood of garbage bytes and during an upload.

Times are the device's own: the Python emulator's simulated clock, and on simavr the ground-truth
log's PWM duty (1 kHz) against the simulated cycle of the last byte the host sent. Bounds come
from protocol/spec.md: motors off within 250 ms of the link timeout, a stall after
stall_time_ms of |pwm| >= stall_pwm without counts, ESTOP within one control tick (10 ms)."""

from __future__ import annotations

import random
import time

import pytest

from tests.protocol.test_targets import constant_table
from tests.reliability.conftest import F_CPU, TICK_S, Rig, max_duty, motors_off_since, step_until
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.trajectory.standstill import table_of_size
from uktool.wire import generated as g
from uktool.wire.codec import CodecError, decode, encode

LINK_TIMEOUT_S = 0.200
ESTOP_WIRE = b"\x00" + encode(g.Estop(), 0)  # the leading delimiter flushes a half frame
TRUTH_STEP_S = 0.001  # the avr truth log's resolution


# Upload and start a long constant-rate run; returns after `ticks` telemetry frames. With
# `keepalive`, the link timeout is set and the host PINGs as uktool run does (every timeout / 4).
def start_run(dev: Device, ticks: int, keepalive: bool = False) -> list[g.Telemetry]:
    dev.request(g.ParamDefaults())
    if keepalive:
        dev.param_set("link_timeout_ms", int(LINK_TIMEOUT_S * 1000))
    dev.upload(constant_table(3000))
    dev.run()
    seen: list[g.Telemetry] = []
    for msg in dev.messages(keepalive_s=LINK_TIMEOUT_S / 4 if keepalive else None):
        if isinstance(msg, g.Event) and msg.code == g.EventCode.FAULT_RAISED:
            pytest.fail(f"fault during the run: bits 0x{msg.fault_bits:04x}")
        if isinstance(msg, g.Telemetry):
            seen.append(msg)
            if len(seen) >= ticks:
                return seen
    raise AssertionError("unreachable")


def test_host_vanishing_mid_run_stops_the_motors_after_the_link_timeout(rig_factory):
    # the host's keep-alive runs on the wall clock, so the emulator is paced to it here
    with rig_factory(realtime=1) as rig:
        dev = Device.open(rig.url)
        seen = start_run(dev, 100, keepalive=True)  # 1 s of running, 5 timeouts' worth
        assert seen[-1].left_pwm != 0 and seen[-1].state == g.State.RUNNING
        if rig.target == "python":
            emu = Rig.emu(dev)
            last_us = emu.last_rx_us
            off_us = step_until(emu, lambda: emu.duty == (0.0, 0.0), 2e6)
            assert emu.state == g.State.FAULT and emu.fault_bits & g.Fault.LINK_TIMEOUT
            after_timeout = off_us / 1e6 - (last_us / 1e6 + LINK_TIMEOUT_S)
        else:
            dev.close()  # the host is gone; simavr runs faster than the wall clock
            time.sleep(1.0)
            truth, stats = rig.finish()
            last_s = stats["uart"]["to_mcu_last_cycle"] / F_CPU
            off_s = motors_off_since(truth)
            assert off_s is not None, "motors still on at the end of the log"
            assert max_duty(truth, last_s, last_s + LINK_TIMEOUT_S - TICK_S) > 0.05
            after_timeout = off_s - (last_s + LINK_TIMEOUT_S)
        dev.close()
    print(f"figure: {rig.target}: motors off {1000 * after_timeout:.1f} ms after the link timeout")
    # not before the timeout (less one tick of granularity), and well within 250 ms after it
    assert -TICK_S - TRUTH_STEP_S <= after_timeout <= 0.250, after_timeout
    # Measured: the tick after the timeout. The timeout counts from when the device parses the
    # last frame, up to a byte time and a main-loop pass (< 1 ms) after its last byte arrived.
    assert after_timeout <= TICK_S + TRUTH_STEP_S + 0.001, after_timeout


def test_blocked_wheel_raises_stall_and_turns_the_motors_off(rig_factory):
    with rig_factory(block="left", block_at_s=2.0) as rig, Device.open(rig.url) as dev:
        dev.request(g.ParamDefaults())
        stall_pwm = dev.param_get("stall_pwm")
        stall_ticks = dev.param_get("stall_time_ms") // 10
        dev.upload(constant_table(3000))
        dev.run()
        telemetry, fault = [], None
        for msg in dev.messages():
            if isinstance(msg, g.Telemetry):
                telemetry.append(msg)
                assert len(telemetry) < 1000, "no stall fault within 10 s of running"
            elif msg.code == g.EventCode.FAULT_RAISED:
                fault = msg
                break
        emu_duty = Rig.emu(dev).duty if rig.target == "python" else None
    assert fault.detail == g.Fault.STALL_LEFT, hex(fault.detail)  # the new bits: left only
    counts = [t.left_meas_counts for t in telemetry]
    stuck = next(i for i in range(len(counts)) if counts[i:] == [counts[i]] * (len(counts) - i))
    high = next(t.tick for t in telemetry[stuck:] if abs(t.left_pwm) >= stall_pwm)
    print(f"figure: {rig.target}: stall fault {fault.tick - high} ticks after |pwm| >= stall_pwm")
    assert high + stall_ticks - 1 <= fault.tick <= high + stall_ticks + 1, (high, fault.tick)
    assert telemetry[-1].tick <= fault.tick and telemetry[-1].right_meas_counts > 0
    if rig.target == "python":
        assert emu_duty == (0.0, 0.0)
    else:
        truth, _stats = rig.finish()
        off_s = motors_off_since(truth)
        t_high = next(
            t
            for t, d in zip(truth["t_s"], truth["duty_left"], strict=True)
            if t >= 2.0 and abs(d) >= stall_pwm / 1024
        )
        assert off_s - t_high == pytest.approx(stall_ticks * TICK_S, abs=2 * TICK_S)


# ESTOP written raw during a run (after `garbage` bytes of noise); returns the delay from the
# ESTOP frame's last byte reaching the device to both motors off, in seconds.
def estop_delay_during_run(rig, garbage: bytes = b"") -> float:
    dev = Device.open(rig.url)
    start_run(dev, 50)
    if rig.target == "python":
        emu = Rig.emu(dev)
        dev.stream.write(garbage + ESTOP_WIRE)
        arrival_us = emu.to_device.free_at_us
        assert emu.duty != (0.0, 0.0)
        off_us = step_until(emu, lambda: emu.duty == (0.0, 0.0), 5e6)
        assert emu.fault_bits & g.Fault.ESTOP
        dev.close()
        return (off_us - arrival_us) / 1e6
    dev.stream.write(garbage + ESTOP_WIRE)
    deadline = time.monotonic() + 10
    for msg in dev.messages():  # listen only: the ESTOP stays the last byte the MCU receives
        assert time.monotonic() < deadline, "ESTOP not honoured"
        if isinstance(msg, g.Event) and msg.code == g.EventCode.FAULT_RAISED:
            assert msg.fault_bits & g.Fault.ESTOP
            break
    dev.close()
    truth, stats = rig.finish()
    arrival_s = stats["uart"]["to_mcu_last_cycle"] / F_CPU
    off_s = motors_off_since(truth)
    assert max_duty(truth, arrival_s - 0.05, arrival_s - TRUTH_STEP_S) > 0.05  # it was running
    return off_s - arrival_s


def test_estop_during_a_run_acts_within_one_tick(rig_factory):
    with rig_factory() as rig:
        delay = estop_delay_during_run(rig)
    print(f"figure: {rig.target}: ESTOP during a run: motors off after {1000 * delay:.2f} ms")
    assert 0 <= delay <= TICK_S + TRUTH_STEP_S, delay


def test_estop_in_a_flood_of_garbage_acts_within_one_tick(rig_factory):
    rng = random.Random(7)
    garbage = bytes(rng.randrange(256) for _ in range(3000))  # ~0.28 s of line time
    with rig_factory() as rig:
        delay = estop_delay_during_run(rig, garbage)
    print(
        f"figure: {rig.target}: ESTOP after 3000 garbage bytes: motors off after "
        f"{1000 * delay:.2f} ms"
    )
    assert 0 <= delay <= TICK_S + TRUTH_STEP_S, delay


# ESTOP written raw while an upload streams; returns (delay to FAULT in s or None, error text).
# Seconds from the last byte of the ESTOP frame reaching the firmware's UART to the first byte of
# the EVENT FAULT_RAISED it sends back, from the avr rig's UART log (simulated time).
def estop_to_fault_event_s(rig) -> float:
    log = rig.uart_log()
    rx = [b for b in log if b.to_mcu]
    wire = bytes(b.value for b in rx)
    at = wire.find(ESTOP_WIRE)
    assert at >= 0, "the ESTOP frame never reached the firmware"
    estop_cycle = rx[at + len(ESTOP_WIRE) - 1].cycle
    frame, start = bytearray(), None
    for b in (b for b in log if not b.to_mcu and b.cycle >= estop_cycle):
        if b.value != 0:
            start = b.cycle if not frame else start
            frame.append(b.value)
            continue
        if frame:
            try:
                _, msg = decode(bytes(frame))
            except CodecError:
                msg = None
            if isinstance(msg, g.Event) and msg.code == g.EventCode.FAULT_RAISED:
                return (start - estop_cycle) / F_CPU
        frame.clear()
    raise AssertionError("no EVENT FAULT_RAISED after the ESTOP")


def estop_during_upload(rig) -> tuple[float | None, str]:
    delay: list[float] = []
    with Device.open(rig.url) as dev:
        dev.upload(table_of_size(100), force=True)
        old = dev.status()

        def on_progress(done: int, total: int) -> None:
            if done >= 116 and not delay:
                dev.stream.write(ESTOP_WIRE)
                if rig.target != "python":
                    delay.append(float("nan"))  # measured from the UART log at the end
                    return
                emu = Rig.emu(dev)
                arrival_us = emu.to_device.free_at_us
                fault_us = step_until(emu, lambda: emu.state == g.State.FAULT, 5e6, 50.0)
                delay.append((fault_us - arrival_us) / 1e6)

        with pytest.raises(DeviceError) as exc:
            dev.upload(table_of_size(600), progress=on_progress)
        st = dev.status()
        assert st.state == g.State.FAULT and st.fault_bits & g.Fault.ESTOP
        assert (st.table_len, st.table_crc32) == (old.table_len, old.table_crc32)
        dev.estop_clear()
    if rig.target != "python":
        rig.finish()
        delay[0] = estop_to_fault_event_s(rig)
    return delay[0], str(exc.value)


def test_estop_during_an_upload_is_honoured_and_keeps_the_old_table(rig_factory):
    with rig_factory(eeprom_ms=0.0) as rig:
        delay, error = estop_during_upload(rig)
    assert "FAULT_ACTIVE" in error, error
    assert 0 <= delay <= TICK_S, delay


# An ESTOP behind an UPLOAD_DATA acts while that chunk's EEPROM writes are still going on (~190 ms
# per 58-byte chunk at 3.3 ms/byte on an Uno): the firmware watches the bytes behind a waiting
# request for an ESTOP. On avr the harness holds EEPE for 3.3 ms per byte as the chip does, and
# the delay runs to the EVENT FAULT_RAISED on the wire (an upper bound of when the motors stop).
def test_estop_during_an_upload_with_uno_eeprom_timing_acts_within_one_tick(rig_factory):
    with rig_factory(eeprom_ms=3.3) as rig:
        delay, error = estop_during_upload(rig)
    assert "FAULT_ACTIVE" in error, error
    print(
        f"figure: {rig.target}: ESTOP during an upload at 3.3 ms/EEPROM byte: FAULT after "
        f"{1000 * delay:.2f} ms"
    )
    assert 0 <= delay <= TICK_S, delay
