"""The reference executor: replays a table tick by tick with the firmware's integer arithmetic.

This is the normative code of protocol/trajectory.md §4. Every value is a Python int reduced to
a signed 64-bit two's complement after each addition, exactly as the C++ int64_t arithmetic.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from uktool.trajectory.format import CURVE, SLOPE, SLOPE_CURVE, Segment, Table

_MASK64 = 2**64 - 1
BLOCK_TICKS = 8_192  # ticks a blockwise replay (wheel_blocks) computes at once (64 kB an array)


# Reduce an integer to the value a signed 64-bit register holds after wrap-around.
def wrap64(value: int) -> int:
    value &= _MASK64
    return value - 2**64 if value >> 63 else value


# Reduce an integer to a signed 32-bit value (the `(int32)` cast of the spec).
def wrap32(value: int) -> int:
    value &= 0xFFFFFFFF
    return value - 2**32 if value >> 31 else value


@dataclass
class WheelExecutor:
    """One wheel's executor state: P, R, D, J (Q32), the segment cursor and ticks remaining."""

    segments: tuple[Segment, ...]
    slope_shift: int
    curve_shift: int
    p: int = 0
    r: int = 0
    d: int = 0
    j: int = 0
    index: int = 0
    remaining: int = 0

    # Enter the next segment: set D and/or J as its kind says.
    def _enter(self) -> None:
        seg = self.segments[self.index]
        self.index += 1
        if seg.kind in (SLOPE, SLOPE_CURVE):
            self.d = wrap64(seg.slope << self.slope_shift)
        if seg.kind in (CURVE, SLOPE_CURVE):
            self.j = wrap64(seg.curve << self.curve_shift)
        else:
            self.j = 0
        self.remaining = seg.ticks

    # Run one tick and return its outputs (rate_q16, position_q16).
    def step(self) -> tuple[int, int]:
        if self.remaining == 0:
            self._enter()
        self.d = wrap64(self.d + self.j)
        self.r = wrap64(self.r + self.d)
        self.p = wrap64(self.p + self.r)
        self.remaining -= 1
        return self.outputs()

    # The outputs of the current state: rate in Q16 counts/tick, position in Q16 counts.
    def outputs(self) -> tuple[int, int]:
        return wrap32(self.r >> 16), self.p >> 16


@dataclass
class TableExecutor:
    """Both streams of one table and the tick counter; after the last tick it outputs rate 0.

    `wheels` are the two streams' executors: the wheels', or with `header.channels` the mean's
    and the half-difference's; `wheel_q32` gives each wheel's P and R either way."""

    table: Table
    tick: int = 0

    def __post_init__(self) -> None:
        h = self.table.header
        self.wheels = (
            WheelExecutor(self.table.left, h.slope_shift, h.curve_shift),
            WheelExecutor(self.table.right, h.slope_shift, h.curve_shift),
        )

    @property
    def finished(self) -> bool:
        """True once every tick of the table has run."""
        return self.tick >= self.table.header.total_ticks

    # Wheel w's Q32 position and rate (P, R) in the current state: stream w's, or with channels
    # the mean's plus (left) or minus (right) the half-difference's.
    def wheel_q32(self, w: int) -> tuple[int, int]:
        if not self.table.header.channels:
            return self.wheels[w].p, self.wheels[w].r
        mean, half = self.wheels
        sign = 1 - 2 * w
        return wrap64(mean.p + sign * half.p), wrap64(mean.r + sign * half.r)

    # Wheel w's outputs: rate in Q16 counts/tick, position in Q16 counts.
    def _outputs(self, w: int) -> tuple[int, int]:
        p, r = self.wheel_q32(w)
        return wrap32(r >> 16), p >> 16

    # Run one tick; returns ((left rate_q16, left position_q16), (right ...)).
    def step(self) -> tuple[tuple[int, int], tuple[int, int]]:
        if self.finished:
            return (0, self._outputs(0)[1]), (0, self._outputs(1)[1])
        self.tick += 1
        self.wheels[0].step()
        self.wheels[1].step()
        return self._outputs(0), self._outputs(1)


# Replay a whole table: per wheel, the list of rate_q16 and position_q16 outputs of every tick
# (replay_arrays' values as Python ints; the same as stepping a TableExecutor to its end).
def replay(table: Table) -> dict[str, dict[str, list[int]]]:
    return {
        side: {name: values.tolist() for name, values in outputs.items()}
        for side, outputs in replay_arrays(table).items()
    }


# Replay a whole table at once: per wheel, rate_q16 and position_q16 of every tick as int64
# arrays (wheel_arrays' R and P after each tick, shifted as WheelExecutor.outputs does).
def replay_arrays(table: Table) -> dict[str, dict[str, np.ndarray]]:
    out = {}
    for side, (p, r, _, _) in zip(("left", "right"), table_wheel_arrays(table), strict=True):
        out[side] = {
            "rate_q16": (r >> 16).astype(np.int32).astype(np.int64),  # the (int32) cast
            "position_q16": p >> 16,
        }
    return out


# One wheel's Q32 state (P, R, D, J) after each of its first `ticks` ticks (all of them when
# None) as int64 arrays: WheelExecutor's arithmetic without the tick loop. Every operation is an
# addition or product modulo 2^64, which int64 arrays wrap exactly as wrap64 does: D after tick
# i of a segment is its entry value plus i·J, R and P are running sums of D and R (wheel_blocks
# in one block).
def wheel_arrays(
    segments: tuple[Segment, ...], slope_shift: int, curve_shift: int, ticks: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    total = _ticks_of(segments, ticks)
    empty = np.zeros(0, dtype=np.int64)
    blocks = wheel_blocks(segments, slope_shift, curve_shift, total, max(total, 1))
    return next(blocks, (empty, empty, empty, empty))


# One wheel's Q32 state (P, R, D, J) after each of its first `ticks` ticks (all of them when
# None) as wheel_arrays gives it, `block` ticks at a time: each block's arrays, P and R carried
# from the block before. A running sum continued from the last value wraps modulo 2^64 as the
# whole sum does, so the blocks joined are wheel_arrays' arrays bit for bit.
def wheel_blocks(
    segments: tuple[Segment, ...],
    slope_shift: int,
    curve_shift: int,
    ticks: int | None = None,
    block: int = BLOCK_TICKS,
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    if block < 1:
        raise ValueError(f"a block holds at least 1 tick, got {block}")
    total = _ticks_of(segments, ticks)
    entry, curve = [], []
    d = 0
    for seg in segments:
        if seg.kind in (SLOPE, SLOPE_CURVE):
            d = wrap64(seg.slope << slope_shift)
        j = wrap64(seg.curve << curve_shift) if seg.kind in (CURVE, SLOPE_CURVE) else 0
        entry.append(d)
        curve.append(j)
        d = wrap64(d + seg.ticks * j)
    return _blocks([seg.ticks for seg in segments], entry, curve, total, block)


# The ticks to replay of these segments: `ticks`, or all of them when None (IndexError if they
# hold fewer).
def _ticks_of(segments: tuple[Segment, ...], ticks: int | None) -> int:
    held = sum(seg.ticks for seg in segments)
    total = held if ticks is None else ticks
    if held < total:
        raise IndexError(f"the segments hold {held} ticks, the table {total}")
    return total


# wheel_blocks' arrays from each segment's length, D on entry and J (the generator it returns).
def _blocks(
    lengths: list[int], entry: list[int], curve: list[int], total: int, block: int
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    counts = np.array(lengths, dtype=np.int64)
    ends = np.cumsum(counts)
    starts = ends - counts
    entry_d, curve_j = np.array(entry, dtype=np.int64), np.array(curve, dtype=np.int64)
    p, r = np.int64(0), np.int64(0)
    for first in range(0, total, block):
        tick = np.arange(first, min(first + block, total), dtype=np.int64)
        seg = np.searchsorted(ends, tick, side="right")  # the segment each tick runs in
        j_tick = curve_j[seg]
        d_tick = entry_d[seg] + (tick - starts[seg] + 1) * j_tick
        r_tick = np.cumsum(d_tick, dtype=np.int64)
        r_tick += r
        p_tick = np.cumsum(r_tick, dtype=np.int64)
        p_tick += p
        p, r = p_tick[-1], r_tick[-1]
        yield p_tick, r_tick, d_tick, j_tick


# Both streams' Q32 state block by block (wheel_blocks of each stream's segments over the table's
# ticks): (first tick of the block, the first stream's (P, R, D, J), the second's).
def stream_blocks(
    table: Table, block: int = BLOCK_TICKS
) -> Iterator[tuple[int, tuple[np.ndarray, ...], tuple[np.ndarray, ...]]]:
    h = table.header
    first, second = (
        wheel_blocks(table.wheel(side), h.slope_shift, h.curve_shift, h.total_ticks, block)
        for side in ("left", "right")
    )
    start = 0
    for a, b in zip(first, second, strict=True):
        yield start, a, b
        start += len(a[0])


# Each stream's Q32 state (P, R, D, J) after each tick of the table (wheel_arrays of its segments).
def stream_arrays(table: Table) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    h = table.header
    first, second = (
        wheel_arrays(table.wheel(side), h.slope_shift, h.curve_shift, h.total_ticks)
        for side in ("left", "right")
    )
    return first, second


# Both wheels' Q32 state from the streams' (stream_arrays): the same arrays, or with channels the
# mean's plus and minus the half-difference's (int64 arrays wrap as wrap64).
def wheels_of(
    channels: bool, first: tuple[np.ndarray, ...], second: tuple[np.ndarray, ...]
) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    if not channels:
        return first, second
    left = tuple(a + b for a, b in zip(first, second, strict=True))
    right = tuple(a - b for a, b in zip(first, second, strict=True))
    return left, right


# Both wheels' Q32 state (P, R, D, J) after each tick of the table.
def table_wheel_arrays(table: Table) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    return wheels_of(table.header.channels, *stream_arrays(table))


# Iterate over the Q32 state (P, R, D, J) of one wheel after every tick (used by range checks).
def wheel_states(
    segments: tuple[Segment, ...], slope_shift: int, curve_shift: int
) -> Iterator[tuple[int, int, int, int]]:
    w = WheelExecutor(segments, slope_shift, curve_shift)
    for _ in range(sum(s.ticks for s in segments)):
        w.step()
        yield w.p, w.r, w.d, w.j
