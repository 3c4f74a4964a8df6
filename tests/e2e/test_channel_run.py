"""A channel-mode table (trajectory.md section 4: the streams are the mean and half-difference
travel, the wheels their sum and difference) run on both emulated robots, the firmware on simavr
among them: the firmware integrates the wheels and rebuilds the channels' values at each segment
entry, and must give exactly the reference executor's wheel outputs.

The tables: examples/figure-eight.yaml in 30 s (one lap) compiled in channel mode (every kind of
segment in each channel, entries on one channel alone after the first tick), and the golden
vector channels_every_kind (entries on the same tick in both channels, in every kind). The log's
reference rate and counts of every tick must be the reference executor's, the counts held after
the end its final ones, and the same streams read as wheels would be a different run (so the
test sees the mode)."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from functools import cache
from pathlib import Path

import pytest

from tests.examples import mission_with
from uktool.device.runlog import read_runlog
from uktool.trajectory.executor import replay
from uktool.trajectory.format import CURVE, KEEP, SLOPE, SLOPE_CURVE, decode_table

UNO_TABLE_SLOT = 854  # the largest table an Uno stores (protocol/spec.md section 10)
VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors" / "tables"


# The 30 s figure-eight compiled in channel mode (planned and compiled once per test process).
@cache
def channel_table() -> bytes:
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    m = mission_with("figure-eight", duration=30.0, laps=1)
    options = CompileOptions(period_us=10_000, channels=True, source="figure-eight")
    return compile_profile(plan(m), options).data


# The tables the run test runs, by name.
def table_bytes(name: str) -> bytes:
    if name == "figure_eight":
        return channel_table()
    return bytes.fromhex(json.loads((VECTORS / f"{name}.json").read_text())["hex"])


# `uktool ARGS` in a subprocess: stdout; the test fails with stderr on a non-zero exit.
def uktool(*args: str) -> str:
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, f"uktool {' '.join(args)} failed:\n{proc.stderr}"
    return proc.stdout


def test_the_channel_table_is_a_channel_mode_table_an_uno_stores():
    data = channel_table()
    table = decode_table(data)
    assert table.header.channels and len(data) <= UNO_TABLE_SLOT
    # every kind in each channel, and entries on the same tick in both and in one alone
    for segs in (table.left, table.right):
        assert {s.kind for s in segs} == {SLOPE, CURVE, KEEP, SLOPE_CURVE}
    starts = []
    for segs in (table.left, table.right):
        t, ticks = 0, set()
        for s in segs:
            ticks.add(t)
            t += s.ticks
        starts.append(ticks)
    assert 0 in starts[0] & starts[1] and starts[0] ^ starts[1]
    # read as wheels, the same streams are another trajectory
    as_wheels = replay(replace(table, header=replace(table.header, channels=False)))
    ref = replay(table)
    assert as_wheels["left"]["position_q16"][-1] != ref["left"]["position_q16"][-1]


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ["figure_eight", "channels_every_kind"])
def test_a_channel_mode_table_runs_as_the_reference_executor(robot_factory, tmp_path, name):
    data = table_bytes(name)
    assert decode_table(data).header.channels
    ukt = tmp_path / f"{name}.ukt"
    ukt.write_bytes(data)
    log_path = tmp_path / "run.csv"
    with robot_factory() as robot:
        up = json.loads(uktool("upload", str(ukt), "--port", robot.url, "--json"))
        run = json.loads(uktool("run", "--port", robot.url, "--log", str(log_path), "--json"))
    assert up["size_bytes"] == len(data)
    assert run["outcome"] == "completed", run
    table = decode_table(data)
    total = table.header.total_ticks
    ref = replay(table)
    cols = read_runlog(log_path).columns
    running = [i for i, t in enumerate(cols["tick"]) if 1 <= t <= total]
    # one TELEMETRY per tick: a frame or two may be lost on a loaded machine's pty (the ticks
    # present say which), never a wrong value
    assert len(running) == len({cols["tick"][i] for i in running}) >= total - 20
    after = [i for i, t in enumerate(cols["tick"]) if t > total]
    assert after, "no row after the table's last tick"
    for side in ("left", "right"):
        rates, counts = cols[f"{side}_ref_rate_q16"], cols[f"{side}_ref_counts"]
        want_rate, want_pos = ref[side]["rate_q16"], ref[side]["position_q16"]
        for i in running:
            t = cols["tick"][i]
            assert rates[i] == want_rate[t - 1], (side, t)
            assert counts[i] == want_pos[t - 1] >> 16, (side, t)
        # the final position: the reference's last one, held once the table has ended
        assert counts[after[-1]] == want_pos[-1] >> 16, side
        assert rates[after[-1]] == 0, side
        if name == "figure_eight":  # the closed loop followed it, as test_circle_run.py asks:
            # each wheel's measured travel within 1 % of its reference
            meas = cols[f"{side}_meas_counts"][after[-1]]
            assert abs(meas - counts[after[-1]]) <= 0.01 * abs(counts[after[-1]]), side
    # the wheels' rates differ (the half-difference channel is not zero): by over 0.25 count/tick
    rates = zip(ref["left"]["rate_q16"], ref["right"]["rate_q16"], strict=True)
    turn = (abs(a - b) for a, b in rates)
    assert max(turn) > 65536 // 4
