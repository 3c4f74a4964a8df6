"""Small tables built directly from segments: a table of an exact size and a constant-rate run
(tests, benchmarks), and a stand-still table (the smallest valid table, used to make room on a
device), also one matching another table's period and encoder."""

from __future__ import annotations

from uktool.trajectory.format import (
    CRC_BYTES,
    KEEP,
    SLOPE,
    Codes,
    Segment,
    Table,
    TableHeader,
    choose_codes,
    decode_table,
    encode_table,
    exp_golomb_bits,
    header_size,
    segment_bits,
)

# Room the device's store keeps free beside its largest table (firmware store.h
# SPARE_TABLE_BYTES): a stand-still table always fits beside any stored table, so a full device
# can swap its table for a stand-still one first, and then for another big one.
SPARE_TABLE_BYTES = 42
_FILLER_SLOPES = (None, 0, 1, 3, 7, 15, 31, 63)  # the left wheel's KEEP, or SLOPE of this payload


# A valid table of exactly `size` bytes that stands still: the left wheel one segment of n ticks
# (a KEEP, or a SLOPE whose payload adds the odd bits), the right wheel n one-tick KEEPs.
def table_of_size(size: int, period_us: int = 10_000, counts_per_rev: int = 1440) -> bytes:
    smallest = len(standstill_table(period_us, counts_per_rev))
    if size < smallest:
        raise ValueError(f"a stand-still table has at least {smallest} bytes, asked for {size}")
    guess = max(1, (8 * (size - smallest) // 3) - 16)
    for ticks in range(guess, guess + 64):
        header = TableHeader(period_us, counts_per_rev, 32_500, 200_000, ticks, 0, 0)
        # the n - 1 codes: ticks - 1 once and 0 `ticks` times, each order's bits in closed form
        k_ticks = min(
            range(16), key=lambda k: exp_golomb_bits(ticks - 1, k) + ticks * exp_golomb_bits(0, k)
        )
        for slope in _FILLER_SLOPES:
            left = Segment(KEEP, ticks) if slope is None else Segment(SLOPE, ticks, slope)
            codes = Codes(k_ticks, choose_codes((left,)).k_slope, 0)
            bits = segment_bits(left.kind, ticks, left.slope, 0, codes)
            bits += ticks * segment_bits(KEEP, 1, codes=codes)
            if header_size(header) + (bits + 7) // 8 + CRC_BYTES == size:
                data = encode_table(Table(header, (left,), (Segment(KEEP, 1),) * ticks))
                assert len(data) == size
                return data
    raise AssertionError(f"no stand-still table of {size} bytes")  # never: every size is reached


# The smallest stand-still table: both wheels at rest (KEEP) for one tick.
def standstill_table(period_us: int = 10_000, counts_per_rev: int = 1440) -> bytes:
    header = TableHeader(period_us, counts_per_rev, 32_500, 200_000, 1, 0, 0)
    return encode_table(Table(header, (Segment(KEEP, 1),), (Segment(KEEP, 1),)))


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
