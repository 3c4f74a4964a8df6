"""Runs on the Python simulated device: telemetry, STOP, ESTOP, link timeout, stall, end of table,
closed loop against a gain mismatch, and the controller's bit-exactness with the firmware's C++."""

from __future__ import annotations

import itertools
import subprocess
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.sim.emu_helpers import (
    CHAR_US,
    PERIOD_US,
    open_emu,
    session,
    table_crc,
    trapezoid,
    until_event,
    upload,
)
from uktool.sim import plant as pm
from uktool.sim.controller import Gains, WheelController, product_sum
from uktool.sim.drive import advance_plant
from uktool.wire import codec
from uktool.wire import generated as g

EV = g.EventCode
REPO = Path(__file__).resolve().parents[2]


def _started(state, table=None, **opts):
    port = open_emu(state, eeprom_ms=0, **opts)
    link, _ = session(port)
    table = table or trapezoid()
    upload(link, table)
    return port, link, table


def _telemetry(msgs):
    return [m for m in msgs if isinstance(m, g.Telemetry)]


@pytest.mark.parametrize("divider", [1, 4])
def test_telemetry_rate_and_end_of_table(tmp_path, divider):
    port, link, table = _started(tmp_path / "s.json")
    link.request(g.ParamSet(14, divider))
    link.request(g.Run(table_crc(table)))
    msgs = until_event(link, EV.STOPPED)
    tel = _telemetry(msgs)
    ticks = [t.tick for t in tel]
    total = 2 * 50 + 100 + 1
    # ticks count from 1; every `divider`-th one is sent, and the tick that ends the run (the
    # end-of-table ramp, immediate because the table ends at rate 0, one tick after the last)
    assert ticks[:-1] == list(range(1, total + 2, divider))[: len(ticks) - 1]
    assert ticks[-1] == total + 1 and tel[-1].state == g.State.READY
    assert (tel[-1].left_pwm, tel[-1].right_pwm) == (0, 0)
    assert tel[-1].flags & g.TelemetryFlag.TABLE_END
    events = [m for m in msgs if isinstance(m, g.Event)]
    assert [e.code for e in events] == [EV.BOOT, EV.RUN_STARTED, EV.TABLE_DONE, EV.STOPPED]
    assert (events[2].tick, events[2].state) == (total, g.State.STOPPING)
    assert (events[3].detail, events[3].state) == (total + 1, g.State.READY)
    assert port.device.duty == (0.0, 0.0)
    assert link.request(g.StatusGet()).state == g.State.READY


def test_stop_with_a_steep_ramp_zeroes_pwm_on_the_next_tick(tmp_path):
    port, link, table = _started(tmp_path / "s.json")
    link.request(g.ParamSet(9, 16777216))  # stop_ramp 256 counts/tick per tick: immediate
    link.request(g.Run(table_crc(table)))
    run_arrival = port.device.last_rx_us  # the RUN frame's last byte reached the device here
    link.pump(lambda: port.sim_time_us > 0.9e6, 10)
    link.request(g.Stop())
    stop_arrival = port.device.last_rx_us
    tel = _telemetry(until_event(link, EV.STOPPED))
    first_tick = run_arrival // PERIOD_US + 1  # ticks fire at multiples of the period

    def tick_time(k):  # run ticks count from 1
        return (first_tick + k - 1) * PERIOD_US

    zero = min(t.tick for t in tel if tick_time(t.tick) > stop_arrival)
    moving = [t for t in tel if tick_time(t.tick) <= stop_arrival]
    assert moving[-1].left_pwm != 0  # still driving up to the STOP
    assert tick_time(zero) - stop_arrival <= PERIOD_US  # one tick at most after the frame
    final = next(t for t in tel if t.tick == zero)
    assert (final.left_pwm, final.right_pwm, final.state) == (0, 0, g.State.READY)


def test_default_stop_ramp_lasts_rate_over_ramp_ticks(tmp_path):
    port, link, table = _started(tmp_path / "s.json")
    link.request(g.Run(table_crc(table)))
    link.pump(lambda: port.sim_time_us > 1.2e6, 10)
    link.request(g.Stop())
    tel = _telemetry(until_event(link, EV.STOPPED))
    stopping = [t for t in tel if t.state == g.State.STOPPING]
    rate = 50 * 6554  # Q16 counts/tick reached after the ramp up
    ramp = 32768
    assert abs(len(stopping) - rate / ramp) <= 1
    refs = [t.left_ref_rate_q16 for t in stopping]
    assert all(a - b == ramp for a, b in itertools.pairwise(refs) if b)


def test_estop_cuts_the_motors_at_once(tmp_path):
    port, link, table = _started(tmp_path / "s.json")
    link.request(g.Run(table_crc(table)))
    link.pump(lambda: port.sim_time_us > 0.8e6, 10)
    assert port.device.duty != (0.0, 0.0)
    port.write(codec.encode(g.Estop(), 0))
    t_sent = port.sim_time_us
    msgs = until_event(link, EV.FAULT_RAISED)
    assert port.device.duty == (0.0, 0.0)
    assert port.device.plant_state.t_s * 1e6 <= t_sent + 6 * CHAR_US + PERIOD_US
    st_ = link.request(g.StatusGet())
    boot_bits = g.Fault.PARAMS_CORRUPT  # latched at boot from the blank EEPROM
    assert (st_.state, st_.fault_bits & ~boot_bits) == (g.State.FAULT, g.Fault.ESTOP)
    assert [m for m in msgs if isinstance(m, g.Event)][-1].detail == g.Fault.ESTOP
    assert link.request(g.ClearFault(), check=False).error == g.ErrorCode.FAULT_ACTIVE  # latched
    link.request(g.EstopClear())
    assert link.request(g.StatusGet()).state == g.State.READY


def test_link_timeout_stops_within_timeout_plus_one_tick(tmp_path):
    port, link, table = _started(tmp_path / "s.json")
    link.request(g.ParamSet(12, 150))
    link.request(g.Run(table_crc(table)))
    t_last = port.sim_time_us  # the RUN frame was the last one the device received
    msgs = until_event(link, EV.FAULT_RAISED)
    t_fault = port.device.plant_state.t_s * 1e6
    # the firmware counts whole ticks since the frame (since_frame_ms_ += 10 per tick), so the
    # fault comes on the tick where 150 ms of ticks have passed: within one tick of the timeout
    assert 150_000 - PERIOD_US < t_fault - t_last <= 150_000 + PERIOD_US
    assert msgs[-1].detail == g.Fault.LINK_TIMEOUT and port.device.duty == (0.0, 0.0)


def test_blocked_wheel_raises_stall(tmp_path):
    port, link, table = _started(tmp_path / "s.json", block="left", block_at=0.5)
    link.request(g.Run(table_crc(table)))
    msgs = until_event(link, EV.FAULT_RAISED)
    assert msgs[-1].detail == g.Fault.STALL_LEFT
    assert port.device.plant_state.t_s >= 0.5 + 0.5  # stall_time_ms = 500 after the block


def _travel_error(tmp_path, name, closed_loop):
    table = trapezoid(hold=600)  # ~3,300 counts per wheel in 7 s
    _, link, table = _started(tmp_path / f"{name}.json", table, mismatch=0.2)
    if not closed_loop:  # no feedback, no following-error check (16)
        for pid in (1, 2, 3, 16):
            link.request(g.ParamSet(pid, 0))
    link.request(g.Run(table_crc(table)))
    tel = _telemetry(until_event(link, EV.STOPPED))
    end = tel[-1]
    return [
        abs(m - r) / r
        for m, r in (
            (end.left_meas_counts, end.left_ref_counts),
            (end.right_meas_counts, end.right_ref_counts),
        )
    ]


def test_closed_loop_corrects_a_20_percent_gain_mismatch(tmp_path):
    closed = _travel_error(tmp_path, "closed", True)
    opened = _travel_error(tmp_path, "open", False)
    assert max(closed) < 0.01
    assert min(opened) > 0.05  # open loop: each wheel off by several per cent


def test_tick_plant_step_matches_fine_steps():
    params = pm.PlantParams(gain_mismatch=(0.2, -0.2))
    coarse = fine = pm.PlantState()
    for k in range(300):
        duty = (0.4 * (k < 150) - 0.1, 0.3 if k % 40 < 20 else -0.2)
        coarse = advance_plant(params, coarse, duty, (k + 1) * 0.01, fine=False)
        fine = advance_plant(params, fine, duty, (k + 1) * 0.01, fine=True)
        for i in (0, 1):
            assert abs(pm.counts(params, coarse, i) - pm.counts(params, fine, i)) <= 1
    assert abs(coarse.x_m - fine.x_m) < 1e-6 and abs(coarse.heading_rad - fine.heading_rad) < 1e-6


# The extremes the AVR control tick must hold: every gain it multiplies fits three bytes (below
# 2^23) and the product sum fits its 48-bit accumulator (|sum| < 2^47), for every input in range.
@given(
    st.sampled_from([0, 1, 2**26 - 1, 2**26]),
    st.sampled_from([0, 2**26]),
    st.sampled_from([-(2**30) + 1, 2**30 - 1, -1, 0]),
    st.sampled_from([-32768, 32767]),
    st.sampled_from([-32767, 32767]),
    st.sampled_from([-(2**19), 2**19 - 1]),
)
def test_the_product_sum_fits_the_firmware_widths(gain, other, ref, e_rate8, integral4, e_pos4):
    g = Gains(other, gain, gain, gain, 0, 1024)
    for shifted in (g.kp_q16 >> 8, g.ki_q16 >> 4, g.kx_q16 >> 4, g.ff_q16 >> 8):
        assert 0 <= shifted < 2**23
    assert abs(product_sum(g, ref, e_rate8, integral4, e_pos4)) < 2**47


DRIVER = r"""
#include <cstdio>
#include "controller.h"
int main() {
    uk::WheelController c; c.reset();
    long kp, ki, kx, ff, db, lim, n;
    if (scanf("%ld %ld %ld %ld %ld %ld %ld", &kp, &ki, &kx, &ff, &db, &lim, &n) != 7) return 1;
    const uk::ControllerGains g = uk::controller_gains(kp, ki, kx, ff, (int16_t)db, (int16_t)lim);
    for (long i = 0; i < n; ++i) {
        long r, p, m, mr; uk::ControllerInput in;
        if (scanf("%ld %ld %ld %ld", &r, &p, &m, &mr) != 4) return 1;
        in.ref_rate_q16 = r; in.ref_pos_q8 = (uint32_t)p; in.meas_counts = m;
        in.meas_rate_q16 = mr;
        uk::ControllerOutput o = c.step(g, in);
        printf("%d %d %d\n", o.pwm, o.saturated ? 1 : 0, c.integral_q16());
    }
    return 0;
}
"""


def test_controller_is_bit_exact_with_the_firmware(tmp_path):
    core = REPO / "firmware" / "src" / "core"
    src = tmp_path / "driver.cpp"
    src.write_text(DRIVER)
    exe = tmp_path / "driver"
    sources = [str(core / n) for n in ("controller.cpp", "fixed.cpp") if (core / n).exists()]
    try:
        subprocess.run(
            [
                "g++",
                "-std=c++11",
                "-O1",
                f"-I{core}",
                f"-I{REPO / 'firmware/include'}",
                str(src),
                *sources,
                "-o",
                str(exe),
            ],
            check=True,
            capture_output=True,
            timeout=60,
        )
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f"cannot build the firmware controller natively: {exc}")
    import random

    rng = random.Random(7)
    gains = Gains(611_123, 40_961, 97_003, 1_900_417, 73, 700)  # not powers of two
    rows = []
    pos = meas = 0
    for i in range(3000):
        rate = rng.randrange(-20 << 16, 20 << 16)
        pos = (pos + rate) & 0xFFFFFFFF
        meas += rng.randrange(-25, 26)
        meas_rate = rng.randrange(-30 << 16, 30 << 16)
        if i % 7 == 0:  # the extremes: rate clamp, saturated errors, position errors of any size
            rate = rng.choice(
                [-(2**31), -(2**30), 2**30, 2**31 - 1, rng.randrange(-(2**31), 2**31)]
            )
            meas_rate = rng.choice([0, rng.randrange(-(2**31), 2**31)])
            meas = rng.randrange(-(2**31), 2**31)
        rows.append((rate, pos, meas, meas_rate))
    text = " ".join(
        map(
            str,
            (
                gains.kp_q16,
                gains.ki_q16,
                gains.kx_q16,
                gains.ff_q16,
                gains.deadband_pwm,
                gains.pwm_limit,
                len(rows),
            ),
        )
    )
    text += "\n" + "\n".join(" ".join(map(str, r)) for r in rows) + "\n"
    out = subprocess.run(
        [str(exe)], input=text, capture_output=True, text=True, check=True, timeout=60
    ).stdout.split("\n")
    ctl = WheelController()
    for row, line in zip(rows, out, strict=False):
        pwm, sat = ctl.step(gains, *row)
        assert f"{pwm} {int(sat)} {ctl.integral_q16}" == line, row
