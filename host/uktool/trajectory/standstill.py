"""Small tables built directly from segments: a table of an exact size and a constant-rate run
(tests, benchmarks), and a stand-still table (the smallest valid table, used to make room on a
device), also one matching another table's period and encoder."""

from __future__ import annotations

from uktool.trajectory.format import (
    KEEP,
    SLOPE,
    Segment,
    Table,
    TableHeader,
    decode_table,
    encode_table,
)

MIN_TABLE_BYTES = 42  # header 36 + one one-byte segment per wheel + CRC 4


# A valid table of exactly `size` bytes (>= 42) that stands still: per wheel n one-tick KEEP
# segments (one byte each); for an odd size the right wheel starts with a two-byte SLOPE 0.
def table_of_size(size: int, period_us: int = 10_000, counts_per_rev: int = 1440) -> bytes:
    if size < MIN_TABLE_BYTES:
        raise ValueError(f"a table has at least {MIN_TABLE_BYTES} bytes, asked for {size}")
    n = (size - 40) // 2
    left = (Segment(KEEP, 1),) * n
    first = Segment(SLOPE, 1, 0) if (size - 40) % 2 else Segment(KEEP, 1)
    right = (first, *(Segment(KEEP, 1),) * (n - 1))
    header = TableHeader(period_us, counts_per_rev, 32_500, 200_000, n, 0, 0)
    data = encode_table(Table(header, left, right))
    assert len(data) == size
    return data


# The smallest valid table: both wheels at rest for one tick.
def standstill_table(period_us: int = 10_000, counts_per_rev: int = 1440) -> bytes:
    return table_of_size(MIN_TABLE_BYTES, period_us, counts_per_rev)


# The stand-still table for the same control period and encoder as the encoded `table`.
def standstill_like(table: bytes) -> bytes:
    h = decode_table(table, "table").header
    return standstill_table(h.period_us, h.counts_per_rev)


# Both wheels at `rate_counts_per_tick` for `ticks` ticks: one tick up to the rate, the cruise, one
# tick down (slopes in units of 2^-32 count/tick per tick >> slope_shift).
def constant_rate_table(
    ticks: int, rate_counts_per_tick: float = 6.0, slope_shift: int = 24
) -> bytes:
    a = round(rate_counts_per_tick * 2**32) >> slope_shift
    segs = (Segment(SLOPE, 1, a), Segment(SLOPE, ticks - 2, 0), Segment(SLOPE, 1, -a))
    header = TableHeader(10_000, 1440, 32_500, 200_000, ticks, slope_shift, 0)
    return encode_table(Table(header, segs, segs))
