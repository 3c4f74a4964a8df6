"""The executor's whole-table replay (int64 arrays) against its tick loop, wrap-around included."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uktool.trajectory.executor import TableExecutor, replay, wheel_arrays, wheel_states
from uktool.trajectory.format import CURVE, KEEP, SLOPE, SLOPE_CURVE, Segment, Table, TableHeader

segments = st.lists(
    st.builds(
        Segment,
        kind=st.sampled_from([SLOPE, CURVE, KEEP, SLOPE_CURVE]),
        ticks=st.integers(1, 300),
        slope=st.integers(-(2**40), 2**40),
        curve=st.integers(-(2**30), 2**30),
    ),
    min_size=1,
    max_size=12,
)


# The tick loop's outputs of a table: per wheel, rate_q16 and position_q16 of every tick.
def stepped(table: Table) -> dict[str, dict[str, list[int]]]:
    ex = TableExecutor(table)
    out: dict[str, dict[str, list[int]]] = {
        side: {"rate_q16": [], "position_q16": []} for side in ("left", "right")
    }
    while not ex.finished:
        for side, (rate, pos) in zip(("left", "right"), ex.step(), strict=True):
            out[side]["rate_q16"].append(rate)
            out[side]["position_q16"].append(pos)
    return out


# Shifts up to 40 put 2^80-scale payloads through the registers: R, D and P wrap many times.
@settings(max_examples=150, deadline=None)
@given(segments, st.integers(0, 40), st.integers(0, 40))
def test_replay_equals_the_tick_loop(segs, slope_shift, curve_shift):
    left = tuple(segs)
    right = tuple(reversed(segs))
    total = sum(s.ticks for s in left)
    header = TableHeader(10_000, 1440, 32_500, 200_000, total, slope_shift, curve_shift)
    table = Table(header, left, right)
    assert replay(table) == stepped(table)
    arrays = wheel_arrays(left, slope_shift, curve_shift)
    states = list(wheel_states(left, slope_shift, curve_shift))
    assert [tuple(int(a[k]) for a in arrays) for k in range(total)] == states


def test_a_short_wheel_is_refused_like_the_tick_loop():
    segs = (Segment(SLOPE, 3, slope=5),)
    with pytest.raises(IndexError, match="hold 3 ticks, the table 4"):
        wheel_arrays(segs, 0, 0, 4)
    assert len(wheel_arrays(segs, 0, 0, 2)[0]) == 2
