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
from dataclasses import replace
from functools import cache
from pathlib import Path

import pytest

from tests.commands import assert_log_is_reference
from tests.commands import uktool_ok as uktool
from tests.examples import EXAMPLES, mission_with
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


# Upload and run a channel-mode table on `robot_factory`'s robot: every tick's reference rate and
# counts must be the reference executor's wheel outputs, the last tick's counts its final ones
# (held after the end by a table that ends at rest); with `travel_pct`, each wheel's measured
# travel at the end within that share of its reference.
def run_matches_the_reference(robot_factory, tmp_path, data: bytes, travel_pct: float | None):
    table = decode_table(data)
    assert table.header.channels
    ukt = tmp_path / "table.ukt"
    ukt.write_bytes(data)
    log_path = tmp_path / "run.csv"
    with robot_factory() as robot:
        up = json.loads(uktool("upload", str(ukt), "--port", robot.url, "--json"))
        run = json.loads(uktool("run", "--port", robot.url, "--log", str(log_path), "--json"))
    assert up["size_bytes"] == len(data)
    assert run["outcome"] == "completed", run
    total = table.header.total_ticks
    ref = replay(table)
    cols = read_runlog(log_path).columns
    assert_log_is_reference(cols, ref, total)  # one TELEMETRY per tick
    after = [i for i, t in enumerate(cols["tick"]) if t > total]
    assert after, "no row after the table's last tick"
    last = cols["tick"].index(total)  # the table's last tick is logged
    for side in ("left", "right"):
        rates, counts = cols[f"{side}_ref_rate_q16"], cols[f"{side}_ref_counts"]
        want_rate, want_pos = ref[side]["rate_q16"], ref[side]["position_q16"]
        # the final position: the reference's last one at the last tick, and held after it when
        # the table ends at rest (one that ends moving is followed by the STOP ramp to rest)
        assert counts[last] == want_pos[-1] >> 16, side
        if want_rate[-1] == 0:
            assert {counts[i] for i in after} == {want_pos[-1] >> 16}, side
        assert rates[after[-1]] == 0, side
        if travel_pct is not None:  # the closed loop followed it
            meas = cols[f"{side}_meas_counts"][after[-1]]
            assert abs(meas - counts[after[-1]]) <= travel_pct / 100 * abs(counts[after[-1]]), side
    # the wheels' rates differ (the half-difference channel is not zero): by over 0.25 count/tick
    pairs = zip(ref["left"]["rate_q16"], ref["right"]["rate_q16"], strict=True)
    assert max(abs(a - b) for a, b in pairs) > 65536 // 4


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ["figure_eight", "channels_every_kind"])
def test_a_channel_mode_table_runs_as_the_reference_executor(robot_factory, tmp_path, name):
    # the figure-eight's travel within 1 %, as tests/e2e/test_circle_run.py asks of a run (the
    # golden table moves a few counts: its travel is not measured)
    travel_pct = 1.0 if name == "figure_eight" else None
    run_matches_the_reference(robot_factory, tmp_path, table_bytes(name), travel_pct)


# Issue 19's figure-eight: examples/figure-eight.yaml at a constant 0.2 m/s for 150 s, compiled
# for an Uno's table slot (the compiler picks channel mode for it).
@cache
def issue19_table() -> bytes:
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    m = load_mission(EXAMPLES / "figure-eight.yaml")
    speed = replace(m.speed, law="constant", speed_mps=0.2)
    mission = replace(m, speed=speed, duration_s=150.0, laps=None)
    options = CompileOptions(period_us=10_000, capacity_bytes=UNO_TABLE_SLOT)
    return compile_profile(plan(mission), options).data


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_150_s_of_figure_eight_at_0_2_m_s_run_from_an_unos_slot(robot_factory, tmp_path):
    data = issue19_table()
    assert len(data) <= UNO_TABLE_SLOT and decode_table(data).header.channels
    run_matches_the_reference(robot_factory, tmp_path, data, 1.0)
