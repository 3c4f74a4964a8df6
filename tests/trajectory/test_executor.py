"""The reference executor: golden vectors, hand-computed ticks, closed forms and the end."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ukgen.table_vectors import build_vectors, dump
from uktool.trajectory.executor import TableExecutor, replay, wheel_states, wrap64
from uktool.trajectory.fit import WheelState
from uktool.trajectory.format import (
    CURVE,
    KEEP,
    SLOPE,
    SLOPE_CURVE,
    Segment,
    Table,
    TableHeader,
    decode_table,
)

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors" / "tables"
GOOD = [
    p for p in sorted(VECTORS.glob("*.json")) if "expect_error" not in json.loads(p.read_text())
]


# A one-wheel table (the right wheel mirrors the left) for hand-computed checks.
def table_of(segments: list[Segment], slope_shift: int = 0, curve_shift: int = 0) -> Table:
    total = sum(s.ticks for s in segments)
    header = TableHeader(10_000, 1440, 32_500, 200_000, total, slope_shift, curve_shift)
    return Table(header, tuple(segments), tuple(segments))


def test_vector_files_are_what_the_generator_builds():
    built = build_vectors()
    on_disk = {p.relative_to(VECTORS).as_posix() for p in VECTORS.rglob("*.json")}
    assert on_disk == set(built), "run: python tools/gen.py"
    for name, doc in built.items():
        assert (VECTORS / name).read_text() == dump(doc), f"{name} is stale"


@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.stem)
def test_golden_vectors_replay_exactly(path):
    doc = json.loads(path.read_text())
    table = decode_table(bytes.fromhex(doc["hex"]), path.name)
    run = replay(table)
    if "ticks" in doc:
        assert run == doc["ticks"]
    else:
        for point in doc["checkpoints"]:
            for side in ("left", "right"):
                k = point["tick"]
                assert [run[side]["rate_q16"][k], run[side]["position_q16"][k]] == point[side]
    ex = TableExecutor(table)
    while not ex.finished:
        ex.step()
    for side, (rate, pos) in zip(("left", "right"), ex.step(), strict=True):
        assert doc["after_end"][side] == {"rate_q16": rate, "position_q16": pos}
        assert rate == 0 and pos == run[side]["position_q16"][-1]


@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.stem)
def test_golden_vectors_stay_inside_the_documented_ranges(path):
    table = decode_table(bytes.fromhex(json.loads(path.read_text())["hex"]))
    h = table.header
    for side in ("left", "right"):
        for p, r, d, j in wheel_states(table.wheel(side), h.slope_shift, h.curve_shift):
            assert max(abs(r), abs(d), abs(j)) < 2**46 and abs(p) < 2**63


def test_a_step_then_hold_gives_constant_rate_and_linear_position():
    rate = 3 * 65536 + 1234  # Q16 counts per tick
    run = replay(table_of([Segment(SLOPE, 1, slope=rate << 16), Segment(SLOPE, 9, slope=0)]))
    assert run["left"]["rate_q16"] == [rate] * 10
    assert run["left"]["position_q16"] == [rate * (k + 1) for k in range(10)]


def test_a_ramp_rises_from_its_first_tick_and_keep_continues_it():
    # slope 300 * 2^8 per tick in Q32: tick k of the ramp has R = (k+1) * 76800
    run = replay(table_of([Segment(SLOPE, 5, slope=300), Segment(KEEP, 3)], slope_shift=8))
    expected_r = [(k + 1) * 76_800 for k in range(8)]
    assert run["left"]["rate_q16"] == [r >> 16 for r in expected_r]
    positions = [sum(expected_r[: k + 1]) >> 16 for k in range(8)]
    assert run["left"]["position_q16"] == positions


def test_negative_values_round_towards_minus_infinity():
    # R = -1 (Q32) each tick: rate_q16 is floor(-1 / 2^16) = -1, position floor(-k / 2^16) = -1
    run = replay(table_of([Segment(SLOPE, 1, slope=-1), Segment(SLOPE, 3, slope=0)]))
    assert run["left"]["rate_q16"] == [-1, -1, -1, -1]
    assert run["left"]["position_q16"] == [-1, -1, -1, -1]


def test_curve_keeps_the_slope_and_slope_curve_sets_both():
    segs = [
        Segment(SLOPE_CURVE, 2, slope=10, curve=1),
        Segment(CURVE, 2, curve=-2),
        Segment(KEEP, 2),
    ]
    states = list(wheel_states(tuple(segs), 0, 0))
    # D: 11, 12 | 10, 8 | 8, 8 ; R: 11, 23, 33, 41, 49, 57
    assert [s[2] for s in states] == [11, 12, 10, 8, 8, 8]
    assert [s[1] for s in states] == [11, 23, 33, 41, 49, 57]
    assert [s[0] for s in states] == [11, 34, 67, 108, 157, 214]


def test_arithmetic_wraps_like_a_64_bit_register():
    assert wrap64(2**63) == -(2**63) and wrap64(-(2**63) - 1) == 2**63 - 1
    states = list(wheel_states((Segment(SLOPE, 2, slope=2**62),), 1, 0))
    assert states[0][1] == -(2**63) and states[1][1] == 0


seg_strategy = st.builds(
    Segment,
    kind=st.sampled_from([SLOPE, CURVE, KEEP, SLOPE_CURVE]),
    ticks=st.integers(1, 60),
    slope=st.integers(-(2**20), 2**20),
    curve=st.integers(-(2**12), 2**12),
)


@settings(max_examples=80)
@given(st.lists(seg_strategy, min_size=1, max_size=8), st.integers(0, 12), st.integers(0, 12))
def test_the_compilers_closed_form_equals_the_tick_loop(segs, s1, s2):
    segs = [
        Segment(
            s.kind,
            s.ticks,
            s.slope if s.kind in (SLOPE, SLOPE_CURVE) else 0,
            s.curve if s.kind in (CURVE, SLOPE_CURVE) else 0,
        )
        for s in segs
    ]
    st_ = WheelState()
    for seg in segs:
        d = seg.slope << s1 if seg.kind in (SLOPE, SLOPE_CURVE) else st_.d
        j = seg.curve << s2 if seg.kind in (CURVE, SLOPE_CURVE) else 0
        st_.advance(seg.ticks, d, j)
    p, r, d, _ = list(wheel_states(tuple(segs), s1, s2))[-1]
    assert (st_.p, st_.r, st_.d) == (p, r, d)
