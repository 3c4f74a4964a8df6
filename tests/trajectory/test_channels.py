"""Channel mode (trajectory.md section 4): the mean and half-difference streams and their wheels."""

from __future__ import annotations

import numpy as np
import pytest

from uktool.trajectory import synthetic
from uktool.trajectory.compiler import CompileOptions, compile_profile
from uktool.trajectory.executor import TableExecutor, WheelExecutor, replay, wrap64
from uktool.trajectory.format import (
    CURVE,
    KEEP,
    SLOPE,
    SLOPE_CURVE,
    Segment,
    Table,
    TableError,
    TableHeader,
    decode_table,
    encode_table,
)
from uktool.trajectory.travel import planned_travel

CPR, RADIUS = 1440, 0.033

# Both channels change segment on tick 3 and the half-difference alone on tick 7 and 12.
MEAN = (Segment(SLOPE, 3, slope=500), Segment(SLOPE_CURVE, 9, slope=-40, curve=7), Segment(KEEP, 8))
HALF = (
    Segment(SLOPE, 3, slope=-200),
    Segment(CURVE, 4, curve=-11),
    Segment(SLOPE, 5, slope=0),
    Segment(CURVE, 8, curve=3),
)


# A channel-mode table of MEAN and HALF (20 ticks) at shifts 10 and 6.
def channel_table(channels: bool = True) -> Table:
    header = TableHeader(10_000, CPR, 33_000, 200_000, 20, 10, 6, 0, channels)
    return Table(header, MEAN, HALF)


def test_the_channels_flag_is_bit_4_of_codes2_and_survives_a_round_trip():
    data = encode_table(channel_table())
    assert data[8] & 0x10 and not encode_table(channel_table(False))[8] & 0x10
    table = decode_table(data)
    assert table.header.channels and (table.left, table.right) == (MEAN, HALF)
    assert table.header.stream_names == ("mean", "half-difference")


def test_codes2_bits_5_to_7_are_still_refused():
    data = bytearray(encode_table(channel_table()))
    data[8] |= 0x20
    with pytest.raises(TableError, match="bits 5-7 must be 0"):
        decode_table(bytes(data))


# The wheels by hand: each channel run alone as a wheel, then their sum and difference.
def test_each_wheel_is_the_sum_or_the_difference_of_the_channels_at_every_tick():
    mean, half = WheelExecutor(MEAN, 10, 6), WheelExecutor(HALF, 10, 6)
    ex = TableExecutor(decode_table(encode_table(channel_table())))
    for _ in range(20):
        mean.step()
        half.step()
        (left_rate, left_pos), (right_rate, right_pos) = ex.step()
        assert left_pos == wrap64(mean.p + half.p) >> 16
        assert right_pos == wrap64(mean.p - half.p) >> 16
        assert left_rate == wrap64(mean.r + half.r) >> 16
        assert right_rate == wrap64(mean.r - half.r) >> 16
    assert ex.step() == ((0, left_pos), (0, right_pos))  # after the end: rate 0, held


def test_the_array_replay_equals_the_tick_by_tick_executor():
    table = channel_table()
    ex = TableExecutor(table)
    stepped = [ex.step() for _ in range(20)]
    run = replay(table)
    for w, side in enumerate(("left", "right")):
        assert run[side]["rate_q16"] == [s[w][0] for s in stepped]
        assert run[side]["position_q16"] == [s[w][1] for s in stepped]


# Wheel travel replayed tick by tick from the bytes, in counts.
def stepped_positions(data: bytes, ticks: int) -> np.ndarray:
    ex = TableExecutor(decode_table(data))
    return np.array([[w[1] for w in ex.step()] for _ in range(ticks)], dtype=np.float64) / 65536


# Weaving at a constant 0.2 m/s: the wheels 0.2 ± 0.08 sin(2π t / 15) m/s.
def weave(duration_s: float):
    return synthetic.profile_from_speeds(
        lambda t: 0.2 - 0.08 * np.sin(2 * np.pi * t / 15),
        lambda t: 0.2 + 0.08 * np.sin(2 * np.pi * t / 15),
        duration_s,
        wheel_radius_m=RADIUS,
        counts_per_rev=CPR,
    )


def test_a_constant_speed_weave_compiles_to_channels_much_smaller_within_the_guarantees():
    prof = weave(60.0)
    chosen = compile_profile(prof, CompileOptions())
    wheels = compile_profile(prof, CompileOptions(channels=False))
    assert chosen.table.header.channels and not wheels.table.header.channels
    assert chosen.size_bytes <= 0.7 * wheels.size_bytes
    travel = planned_travel([prof], 0.01)
    ticks, targets = travel.ticks, travel.targets
    pos = stepped_positions(chosen.data, ticks)
    for w, side in enumerate(("left", "right")):
        err = np.abs(pos[:, w] - targets[side][1:])
        assert err.max() <= 1.0  # the travel window, at every tick
        ends = np.cumsum([s.ticks for s in chosen.table.right]) - 1
        assert err[ends].max() <= 1.0  # the half-difference's segment ends
        assert err.max() == pytest.approx(chosen.travel_error_counts[side], abs=1e-9)
    assert chosen.max_rate_error_mmps <= 1.0


def test_a_wider_travel_window_keeps_one_count_at_the_segment_ends():
    res = compile_profile(weave(30.0), CompileOptions(channels=True, travel_window_counts=5.0))
    assert max(res.travel_error_counts.values()) <= 5.0
    assert max(res.segment_end_travel_error_counts.values()) <= 1.0


def test_a_figure_eight_whose_speed_varies_keeps_the_wheels():
    # Gerono's figure-eight at a uniform parameter: the mean speed varies 3:1 along the lap, so
    # the mean channel is no cruise and the probe finds the wheels' table smaller
    prof = synthetic.figure_eight(60.0, wheel_radius_m=RADIUS, counts_per_rev=CPR)
    chosen = compile_profile(prof, CompileOptions())
    channels = compile_profile(prof, CompileOptions(channels=True))
    assert not chosen.table.header.channels and chosen.size_bytes < channels.size_bytes


def test_a_robot_turning_about_one_wheel_keeps_the_wheels():
    # the left wheel stands still: its stream is one segment, while each channel would carry
    # the right wheel's whole speed law
    prof = synthetic.profile_from_speeds(
        lambda t: np.zeros_like(t),
        lambda t: 0.1 + 0.05 * np.sin(t),
        30.0,
        wheel_radius_m=RADIUS,
        counts_per_rev=CPR,
    )
    assert not compile_profile(prof, CompileOptions()).table.header.channels


def test_version_2_cannot_hold_channels():
    from uktool.trajectory.format import encode_table_v2

    with pytest.raises(ValueError, match="channel"):
        encode_table_v2(channel_table())


def test_a_travel_window_below_one_count_is_shared_too():
    res = compile_profile(weave(20.0), CompileOptions(channels=True, travel_window_counts=0.1))
    assert res.table.header.channels and max(res.travel_error_counts.values()) <= 0.1
