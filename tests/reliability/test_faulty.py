"""faulty://: options, seeded fault statistics per direction, delay, recording, and use through
the real host stack and CLI."""

from __future__ import annotations

import math
import time

import pytest
import serial
from click.testing import CliRunner

from uktool.device.session import Device
from uktool.errors import InputError
from uktool.sim.faulty import FaultLine, FaultSpec, faulty_url, parse_url
from uktool.sim.urlhandler import register
from uktool.trajectory.standstill import table_of_size

N = 200_000


# A tolerance of 5 binomial standard deviations around n·p.
def within(count: int, n: int, p: float) -> bool:
    return abs(count - n * p) <= 5 * math.sqrt(n * p * (1 - p)) + 1


def test_url_round_trip_and_directions():
    inner = "emu://x?realtime=0&state=none"
    opts = parse_url(faulty_url(inner, corrupt=1e-3, drop=0.01, seed=7, dir="tx"))
    assert opts.inner == inner and opts.seed == 7
    assert (opts.tx.corrupt, opts.tx.drop) == (1e-3, 0.01)
    assert opts.rx == FaultSpec()


@pytest.mark.parametrize(
    ("query", "field", "problem"),
    [
        ("corrupt=2&inner=emu%3A%2F%2F", "corrupt", "expected 0..1, got '2'"),
        ("drop=x&inner=emu%3A%2F%2F", "drop", "expected a float, got 'x'"),
        ("burst_len=0&inner=emu%3A%2F%2F", "burst_len", "expected 1..4096, got '0'"),
        ("dir=up&inner=emu%3A%2F%2F", "dir", "expected both, tx or rx, got 'up'"),
        ("colour=red&inner=emu%3A%2F%2F", "colour", "unknown option"),
        ("corrupt=0.1", "inner", "missing"),
    ],
)
def test_bad_options_name_the_field_and_value(query, field, problem):
    with pytest.raises(InputError) as exc:
        parse_url(f"faulty://?{query}")
    assert exc.value.field == field and problem in exc.value.problem


@pytest.mark.parametrize("name", ["corrupt", "drop", "dup"])
def test_per_byte_rates_match_the_probability(name):
    line = FaultLine(FaultSpec(**{name: 0.01}), seed=3)
    data = bytes(range(1, 256)) * (N // 255)
    line.push(data, 0.0)
    out = line.pop_ready(0.0)
    c = line.counts
    hits = {"corrupt": c.corrupted, "drop": c.dropped, "dup": c.duplicated}[name]
    assert within(hits, len(data), 0.01), hits
    assert len(out) == len(data) - c.dropped + c.duplicated
    if name == "corrupt":  # one bit flipped in each damaged byte, none elsewhere
        flips = [bin(a ^ b).count("1") for a, b in zip(data, out, strict=True) if a != b]
        assert len(flips) == c.corrupted and set(flips) == {1}


def test_frame_drops_remove_whole_frames_and_bursts_their_length():
    frame = bytes(range(1, 40)) + b"\x00"
    line = FaultLine(FaultSpec(drop_frame=0.05), seed=5)
    line.push(frame * 10_000, 0.0)
    out = line.pop_ready(0.0)
    assert len(out) % len(frame) == 0 and out == frame * (len(out) // len(frame))
    assert within(line.counts.frames_dropped, 10_000, 0.05)
    burst = FaultLine(FaultSpec(burst=1e-3, burst_len=16), seed=5)
    burst.push(bytes(N), 0.0)
    damaged = sum(1 for b in burst.pop_ready(0.0) if b)
    assert within(burst.counts.bursts, N, 1e-3 * (1 - 16e-3))  # no burst starts inside one
    assert burst.counts.corrupted == pytest.approx(16 * burst.counts.bursts, abs=16)
    assert damaged <= burst.counts.corrupted


def test_same_seed_same_faults_and_delay_holds_bytes():
    spec = FaultSpec(corrupt=0.01, drop=0.01, dup=0.01, burst=1e-3)
    a, b = FaultLine(spec, 9), FaultLine(spec, 9)
    data = bytes(range(256)) * 100
    a.push(data, 0.0)
    for i in range(0, len(data), 7):  # chunking does not change the outcome
        b.push(data[i : i + 7], 0.0)
    assert a.pop_ready(0.0) == b.pop_ready(0.0)
    late = FaultLine(FaultSpec(delay_ms=50), 1)
    late.push(b"abc", 1.0)
    assert late.pop_ready(1.049) == b"" and late.pop_ready(1.050) == b"abc"


def test_delay_through_pyserial_adds_the_latency(tmp_path):
    register()
    inner = f"emu://d?realtime=1&state={tmp_path}/e.json"
    with Device.open(faulty_url(inner, delay_ms=40)) as dev:
        start = time.monotonic()
        dev.status()
        rtt = time.monotonic() - start
    assert 0.080 <= rtt <= 0.5  # 40 ms each way, plus the 6 + 27 wire bytes


def test_uploads_through_a_noisy_line_on_both_targets(robot_factory):
    # Enough faults that the link layer must recover whatever the byte streams' timing (~1,500
    # host bytes at 5e-3 and ~40 frames at 5 %: no fault on the way to the device has odds < 1e-4).
    with robot_factory() as robot:
        url = faulty_url(robot.url, corrupt=5e-3, drop_frame=0.05, dup=2e-3, seed=11)
        with Device.open(url) as dev:
            retransmits = 0
            for size in (100, 300, 200, 400):
                table = table_of_size(size)
                result = dev.upload(table, force=True)
                retransmits += result.retransmits
                st = dev.status()
                assert (st.table_len, st.table_crc32) == (size, result.crc32)
            counts = dev.stream.tx_line.counts, dev.stream.rx_line.counts
    assert sum(c.corrupted + c.dropped + c.duplicated for c in counts) > 0
    assert retransmits > 0


def test_every_command_takes_a_faulty_port(tmp_path):
    from uktool.cli import cli

    rec = tmp_path / "sent.bin"
    inner = f"emu://c?realtime=0&state={tmp_path}/e.json"
    url = faulty_url(inner, corrupt=1e-3, seed=2, record=str(rec))
    result = CliRunner().invoke(cli, ["status", "--port", url], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert rec.stat().st_size >= 11  # at least the HELLO went out through the wrapper
    with pytest.raises(serial.SerialException, match="cannot open inner port"):
        register()
        serial.serial_for_url(faulty_url("nosuch://x"))
