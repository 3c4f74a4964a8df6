"""The simavr virtual robot (firmware/sim) proven feature by feature with its test firmware
(firmware/sim/testfw): PWM decode, encoders, UART, EEPROM, stop options, tick measurement."""

from __future__ import annotations

import itertools
import math
import os
import random
import signal
import time
from dataclasses import replace
from pathlib import Path

import pytest
import serial

from uktool.errors import DeviceError
from uktool.sim import avr
from uktool.sim.plant import PlantParams

pytestmark = pytest.mark.avr

TICK_PERIOD_CYCLES = 1024 * 156  # Timer2 CTC, prescaler 1024, OCR2A = 155
F_CPU = 16_000_000


@pytest.fixture(scope="module", autouse=True)
def built():
    """Build the harness and the test firmware once."""
    why = avr.tools_missing()
    if why:
        pytest.skip(why)
    avr.build()


def robot(tmp_path: Path, **kw) -> avr.AvrRobot:
    """An AvrRobot on the test firmware with a truth log in tmp_path."""
    kw.setdefault("truth_path", tmp_path / "truth.csv")
    return avr.AvrRobot(avr.TEST_FIRMWARE, **kw)


def connect(url: str) -> serial.SerialBase:
    """Open the harness port the way the host tool does."""
    return serial.serial_for_url(url, timeout=5)


def ask(port: serial.SerialBase, line: str) -> str:
    """Send one command line and return the reply line."""
    port.write(line.encode() + b"\n")
    reply = port.readline().decode().strip()
    assert reply, f"no reply to {line!r}"
    return reply


def plateaus(truth: avr.Truth) -> list[tuple[float, float]]:
    """Distinct (duty_left, duty_right) values in log order, ignoring one-row transients."""
    pairs = list(zip(truth["duty_left"], truth["duty_right"], strict=True))
    runs: list[list] = []
    for p in pairs:
        if runs and runs[-1][0] == p:
            runs[-1][1] += 1
        else:
            runs.append([p, 1])
    out: list[tuple[float, float]] = []
    for p, n in runs:
        if n >= 3 and (not out or out[-1] != p):
            out.append(p)
    return out


def test_pwm_duty_and_direction_decoded_exactly(tmp_path):
    # duty v/TOP signed by IN1/IN2 (OCR1x = |v| - 1 in mode 14); 0 and TOP use the PORT bit
    steps = [
        ("200 -600", 800),
        ("1 799", 800),
        ("-800 1", 800),
        ("800 -1", 800),
        ("333 -1000", 1000),
        ("-999 64", 1000),
        ("4000 -2", 4000),
    ]
    want = []
    with robot(tmp_path, truth_rate_hz=1000) as r, connect(r.url) as port:
        for duties, top in steps:  # between steps the motors are off: (0, 0) plateaus
            assert ask(port, "pwm 0 0") == "ok"
            assert ask(port, f"top {top}") == "ok"
            assert ask(port, f"pwm {duties}") == "ok"
            left, right = (int(v) for v in duties.split())
            want.append((left / top, right / top))
            time.sleep(0.05)
        assert r.stop() == 0
    truth = r.truth()
    spacing = [b - a for a, b in zip(truth["t_s"][:-2], truth["t_s"][1:-1], strict=True)]
    assert min(spacing) == pytest.approx(0.001, abs=1e-6) == max(spacing)  # --truth-rate 1000
    got = [p for p in plateaus(truth) if p != (0.0, 0.0)]
    assert len(got) == len(want)
    flat = [d for pair in got for d in pair]
    assert flat == pytest.approx([d for pair in want for d in pair], abs=1e-9)


def rest_counts(truth: avr.Truth) -> list[tuple[int, int]]:
    """Plant counts at the end of each period with both motors off and both wheels still,
    after the first motion."""
    rests: list[tuple[int, int]] = []
    at_rest_before = True
    for k in range(len(truth["cycle"])):
        at_rest = (
            truth["duty_left"][k] == 0 == truth["duty_right"][k]
            and truth["rate_left_radps"][k] == 0 == truth["rate_right_radps"][k]
        )
        here = (int(truth["counts_left"][k]), int(truth["counts_right"][k]))
        if at_rest and here != (0, 0):
            if at_rest_before and rests:
                rests[-1] = here
            else:
                rests.append(here)
        at_rest_before = at_rest
    return rests


def test_encoder_counts_match_the_plant_within_one_count_both_ways(tmp_path):
    replies = []
    with robot(tmp_path) as r, connect(r.url) as port:
        for duties in ("500 -300", "-700 650"):
            assert ask(port, f"pwm {duties}") == "ok"
            time.sleep(0.3)
            assert ask(port, "pwm 0 0") == "ok"
            time.sleep(0.3)  # friction stops the wheels in < 0.3 s simulated
            replies.append(tuple(int(v) for v in ask(port, "cnt").split()))
        assert r.stop() == 0
    rests = rest_counts(r.truth())
    assert len(rests) == 2
    first, second = rests
    # Forward left, backward right, then the other way: real motion, hundreds of counts each
    # (0.3 s of wall clock is less simulated time when the host is loaded; seen: -586 at -300).
    assert first[0] > 400 and first[1] < -250
    assert second[0] < first[0] - 500 and second[1] > first[1] + 500
    for fw, plant in zip(replies, rests, strict=True):
        assert abs(fw[0] - plant[0]) <= 1 and abs(fw[1] - plant[1]) <= 1, (replies, rests)


def test_encoder_pins_never_lag_more_than_one_step_at_high_edge_rates(tmp_path):
    plant = replace(PlantParams(), counts_per_rev=12_000)  # ~ 3.6 edges per 100 µs step at speed
    with robot(tmp_path, plant=plant, truth_rate_hz=1000) as r, connect(r.url) as port:
        assert ask(port, "pwm 200 -800") == "ok"  # slow start on the left, fast on the right
        time.sleep(0.1)
        assert ask(port, "pwm 800 -800") == "ok"
        time.sleep(0.1)
        r.stop()
    t = r.truth()
    edges_per_step = [
        abs(w) * plant.counts_per_rev / (2 * math.pi) * 1e-4 for w in t["rate_right_radps"]
    ]
    assert max(edges_per_step) > 3
    for side in ("left", "right"):
        pairs = zip(t[f"counts_{side}"], t[f"pin_counts_{side}"], strict=True)
        lag = [abs(a - b) for a, b in pairs]
        assert max(lag) <= max(edges_per_step) + 1


def test_uart_burst_of_20_kb_echoed_without_loss(tmp_path):
    data = random.Random(5).randbytes(20_000)
    with robot(tmp_path, truth_path=None) as r, connect(r.url) as port:
        assert ask(port, "echo") == "ok"
        port.write(data)
        back = port.read(len(data))
        assert r.stop() == 0
    assert len(back) == len(data) and back == data
    uart = r.stats()["uart"]
    assert uart["dropped_bytes"] == 0
    # the bridge keeps the line full: simavr paces 11 bits per byte, (UBRR + 1) * 8 cycles per bit.
    # Refilling only at its 100 us polls would lose ~7 %; a loaded host that feeds the socket late
    # costs up to ~0.5 % (seen), hence 2 %.
    ceiling = F_CPU / (11 * (16 + 1) * 8)
    span = uart["to_mcu_last_cycle"] - uart["to_mcu_first_cycle"]
    assert (uart["to_mcu_bytes"] - 1) * F_CPU / span == pytest.approx(ceiling, rel=0.02)


def test_eeprom_persists_across_a_restart(tmp_path):
    ee = tmp_path / "eeprom.bin"
    with robot(tmp_path, eeprom_path=ee) as r, connect(r.url) as port:
        assert ask(port, "er 10") == "255"  # erased
        assert ask(port, "ew 10 123") == "ok"
        assert ask(port, "ew 1023 7") == "ok"
    image = ee.read_bytes()
    assert len(image) == 1024 and image[10] == 123 and image[1023] == 7
    assert image.count(0xFF) == 1022
    with robot(tmp_path, eeprom_path=ee) as r, connect(r.url) as port:
        assert (ask(port, "er 10"), ask(port, "er 1023"), ask(port, "er 11")) == ("123", "7", "255")


def test_eeprom_saved_when_the_firmware_halts(tmp_path):
    ee = tmp_path / "eeprom.bin"
    with robot(tmp_path, eeprom_path=ee) as r, connect(r.url) as port:
        assert ask(port, "ew 5 99") == "ok"
        assert ask(port, "halt") == "ok"
        assert r.wait(timeout_s=5) == 0
    assert r.stats()["stop_reason"] == "firmware-done"
    assert ee.read_bytes()[5] == 99


def test_sigterm_exits_zero_promptly_and_reports(tmp_path):
    r = robot(tmp_path)
    r.start()
    time.sleep(0.2)
    t0 = time.monotonic()
    r._proc.send_signal(signal.SIGTERM)
    assert r.wait(timeout_s=5) == 0
    assert time.monotonic() - t0 < 1.0
    r.stop()
    assert r.stats()["stop_reason"] == "signal"
    assert "uk_sim: sim" in r.stderr and "tick count" in r.stderr


def test_periodic_report_lines(tmp_path):
    r = robot(tmp_path, duration_s=2.0, truth_path=None, extra_args=("--report-every", "0.5"))
    r.start()
    assert r.wait(timeout_s=10) == 0
    r.stop()
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("uk_sim: sim ")]
    assert len(lines) == 4 + 1  # at 0.5, 1.0, 1.5, 2.0 s and at exit


def busy_eeprom(path: Path, iterations: int) -> Path:
    """An EEPROM image that makes the test firmware's tick run _delay_loop_2(iterations)."""
    path.write_bytes(iterations.to_bytes(2, "little") + b"\xff" * 1022)
    return path


@pytest.mark.parametrize("iterations", [100, 500])
def test_tick_cycles_measured_on_the_scope_pin(tmp_path, iterations):
    ee = busy_eeprom(tmp_path / "ee.bin", iterations)
    r = robot(tmp_path, eeprom_path=ee, duration_s=2.0, truth_path=None)
    r.start()
    assert r.wait(timeout_s=20) == 0
    r.stop()
    tick = r.stats()["tick"]
    # _delay_loop_2 is 4 cycles per iteration; the pin writes and the loop setup add a few
    assert 4 * iterations <= tick["mean_cycles"] <= 4 * iterations + 12
    assert tick["max_cycles"] == tick["min_cycles"] == tick["mean_cycles"]
    assert abs(tick["count"] - 2.0 * F_CPU / TICK_PERIOD_CYCLES) <= 1
    assert tick["cpu_share"] == pytest.approx(tick["mean_cycles"] / TICK_PERIOD_CYCLES, rel=1e-3)


def test_tick_cycle_difference_is_exactly_the_loop(tmp_path):
    means = []
    for n in (100, 600):
        ee = busy_eeprom(tmp_path / f"ee{n}.bin", n)
        r = robot(tmp_path, eeprom_path=ee, duration_s=0.5, truth_path=None)
        r.start()
        r.wait(timeout_s=20)
        r.stop()
        means.append(r.stats()["tick"]["mean_cycles"])
    assert means[1] - means[0] == 4 * 500


def test_stop_after_the_kth_eeprom_write_saves_exactly_k_bytes(tmp_path):
    ee = tmp_path / "ee.bin"
    with robot(tmp_path, eeprom_path=ee, stop_after_eeprom_writes=20) as r, connect(r.url) as port:
        port.write(b"ewn 100 50 170\n")
        assert r.wait(timeout_s=10) == 0
    image = ee.read_bytes()
    assert image[100:120] == b"\xaa" * 20 and image[120:150] == b"\xff" * 30
    stats = r.stats()
    assert stats["eeprom_writes"] == 20 and stats["stop_reason"] == "eeprom-writes"


@pytest.mark.parametrize("write_us", [0.0, 3300.0])
def test_eeprom_write_time_and_the_uart_log(tmp_path, write_us):
    # 50 byte writes: avr-libc waits for EEPE before each, so "ok" (sent once the 50th has
    # started) comes 49 programming times after the command; the log has every byte and cycle.
    log = tmp_path / "uart.log"
    with (
        robot(
            tmp_path, eeprom_path=tmp_path / "ee.bin", eeprom_write_us=write_us, uart_log_path=log
        ) as r,
        connect(r.url) as port,
    ):
        assert ask(port, "ewn 100 50 170") == "ok"
        assert ask(port, "er 149") == "170"
    sent = avr.read_uart_log(log)
    rx = [b for b in sent if b.to_mcu]
    tx = [b for b in sent if not b.to_mcu]
    assert bytes(b.value for b in rx) == b"ewn 100 50 170\ner 149\n"
    assert bytes(b.value for b in tx) == b"ok\n170\n"
    assert all(a.cycle <= b.cycle for a, b in itertools.pairwise(sent))
    busy_s = (tx[0].cycle - rx[len("ewn 100 50 170\n") - 1].cycle) / 16e6
    assert 49 * write_us * 1e-6 <= busy_s <= 49 * write_us * 1e-6 + 0.002, busy_s


def test_stop_at_cycle(tmp_path):
    n = 3_000_000
    r = robot(tmp_path, stop_at_cycle=n, truth_path=None)
    r.start()
    assert r.wait(timeout_s=10) == 0
    r.stop()
    stats = r.stats()
    assert stats["stop_reason"] == "cycle" and n <= stats["cycles"] <= n + 4  # one instruction


def test_blocked_wheel_never_turns(tmp_path):
    plant = replace(PlantParams(), block_at_s=(0.0, None))
    with robot(tmp_path, plant=plant) as r, connect(r.url) as port:
        assert ask(port, "pwm 600 600") == "ok"
        time.sleep(0.3)
        left, right = (int(v) for v in ask(port, "cnt").split())
    assert left == 0 and right > 1000
    assert r.truth().last()["angle_left_rad"] == 0.0


def test_tb6612_outputs_follow_stby(tmp_path):
    with robot(tmp_path, driver="tb6612", truth_rate_hz=1000) as r, connect(r.url) as port:
        assert ask(port, "pwm 400 -400") == "ok"  # the test firmware holds STBY high
        time.sleep(0.05)
        assert ask(port, "stby 0") == "ok"
        time.sleep(0.05)
        r.stop()
    got = plateaus(r.truth())
    # (a leading rest plateau is there only if a truth row came before the first command)
    assert [p for p in got if p != (0.0, 0.0)] == [(0.5, -0.5)] and got[-1] == (0.0, 0.0), got


def test_harness_rearms_after_a_watchdog_reset(tmp_path):
    with robot(tmp_path) as r, connect(r.url) as port:
        assert ask(port, "reset") == "ok"
        time.sleep(0.1)
        ticks_after_reset = int(ask(port, "ticks"))  # the UART bridge was re-armed
        assert ask(port, "pwm 600 -600") == "ok"
        time.sleep(0.3)
        assert ask(port, "pwm 0 0") == "ok"
        time.sleep(0.3)
        fw = tuple(int(v) for v in ask(port, "cnt").split())
        r.stop()
    plant = rest_counts(r.truth())[-1]
    assert abs(fw[0] - plant[0]) <= 1 and abs(fw[1] - plant[1]) <= 1  # encoder pins re-armed
    assert plant[0] > 1000
    stats = r.stats()
    assert ticks_after_reset < stats["tick"]["count"]  # ticks restarted from 0 in the firmware
    assert stats["tick"]["count"] == pytest.approx(
        stats["sim_time_s"] * F_CPU / TICK_PERIOD_CYCLES, abs=3
    )


def test_realtime_pacing_holds_the_wall_clock(tmp_path):
    r = robot(tmp_path, realtime=True, duration_s=0.5, truth_path=None)
    r.start()
    r.wait(timeout_s=10)
    r.stop()
    # Paced every 1 ms, the harness is never ahead of the wall clock (unpaced it runs ~1.9x real
    # time here); it may fall behind when other processes hold the CPU, so no lower bound but a
    # loose one
    ratio = r.stats()["realtime_ratio"]
    assert 0.5 <= ratio <= 1.005


def test_a_second_client_can_connect_after_the_first_leaves(tmp_path):
    with robot(tmp_path, truth_path=None) as r:
        for _ in range(2):
            with connect(r.url) as port:
                assert ask(port, "cnt") == "0 0"
    assert r.stats()["uart"]["connections"] == 2


def test_bad_eeprom_file_is_a_one_line_error(tmp_path):
    ee = tmp_path / "short.bin"
    ee.write_bytes(b"\x00" * 10)
    with pytest.raises(DeviceError, match=r"short.bin: expected 1024 bytes of EEPROM, found 10"):
        robot(tmp_path, eeprom_path=ee).start()


def test_bad_plant_option_exits_2_naming_it(tmp_path):
    r = robot(tmp_path, truth_path=None, extra_args=("--tau", "-1"))
    with pytest.raises(DeviceError, match=r"option --tau: unknown option or bad value '-1'"):
        r.start()
    assert r.stop() == 2


def test_pty_transport(tmp_path):
    with robot(tmp_path, pty=True, truth_path=None) as r:
        assert os.path.exists(r.url) and r.url.startswith("/dev/")
        with serial.Serial(r.url, timeout=5) as port:
            assert ask(port, "cnt") == "0 0"
            assert ask(port, "pwm 100 100") == "ok"
