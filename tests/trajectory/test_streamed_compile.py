"""The compiler on a streamed plan (issue 19): a plan read as chunks gives the travel, the tables,
the self-check's figures and the refusals of the whole plan, bit for bit; the blockwise replay
is the whole-array one."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np
import pytest

from tests.examples import EXAMPLES, mission_with
from uktool.errors import CheckFailed, InputError
from uktool.mission.load import load_mission
from uktool.mission.model import Mission, Robot
from uktool.planning.motion import Profile, WheelProfile, residual_excess
from uktool.planning.planner import find_violations, plan
from uktool.trajectory.compiler import (
    CompileOptions,
    Scale,
    compile_profile,
    compile_travel,
    over_uno_warning,
    self_check,
    shrink_advice,
)
from uktool.trajectory.executor import (
    stream_arrays,
    stream_blocks,
    table_wheel_arrays,
    wheel_arrays,
    wheel_blocks,
    wheels_of,
)
from uktool.trajectory.format import CURVE, KEEP, SLOPE, SLOPE_CURVE, Segment, Table, TableHeader
from uktool.trajectory.travel import PlannedTravel, planned_travel


# The reference the streamed travel must equal: the planned travel in counts at every tick
# boundary (p[0] = 0) from the whole profile at once, one array per wheel.
def plan_targets(profile: Profile, period_s: float) -> tuple[int, dict[str, np.ndarray]]:
    ticks = max(1, round(profile.duration_s / period_s))
    t_ticks = profile.t[0] + np.arange(ticks + 1) * period_s
    counts_per_rad = profile.counts_per_rev / (2 * math.pi)
    targets = {}
    for side in ("left", "right"):
        rate = np.asarray(profile.wheel(side).rate_radps, dtype=np.float64)
        travel = np.concatenate(([0.0], np.cumsum(np.diff(profile.t) * (rate[1:] + rate[:-1]) / 2)))
        targets[side] = np.interp(t_ticks, profile.t, travel) * counts_per_rad
    return ticks, targets


SIDES = ("left", "right")
UNEVEN = (1, 7, 4999)  # chunk sizes, then the rest in one chunk (995 of the figure-eight)
LATE = (1, 7, 300, 500, 400)  # chunk sizes for the refusals: chunks 5 and 6 start at 808, 1208


# A line driven with a trapezoid speed law: ramp, cruise, ramp down to rest (10.75 s).
def line_mission() -> Mission:
    return mission_with(
        "diff-circle",
        path={"kind": "line", "start": [0.0, 0.0], "heading": 0.3, "length": 1.5},
        laps=1,
    )


MISSIONS = {
    "circle": lambda: load_mission(EXAMPLES / "circle.yaml"),  # the paper model: residuals
    "figure-eight": lambda: mission_with(
        "figure-eight", duration=60.0, laps=None, speed__speed=0.2
    ),
    "waypoints": lambda: load_mission(EXAMPLES / "waypoints.yaml"),
    "line": line_mission,
}
_plans: dict[str, tuple[Mission, Profile]] = {}


# A mission and its plan (planned once per test process).
def planned(name: str) -> tuple[Mission, Profile]:
    if name not in _plans:
        mission = MISSIONS[name]()
        _plans[name] = (mission, plan(mission))
    return _plans[name]


# Samples start..stop of every per-sample array of a wheel.
def wheel_slice(wheel: WheelProfile, part: slice) -> WheelProfile:
    torque = None if wheel.torque_nm is None else wheel.torque_nm[part]
    return WheelProfile(
        wheel.speed_mps[part], wheel.rate_radps[part], wheel.accel_mps2[part], torque
    )


# The profile's samples in consecutive chunks of `sizes` (then the rest), each a Profile with the
# whole one's metadata and its own violations (find_violations on its samples, as the planner
# gives them per chunk; none when `limits` is False).
def chunks_of(
    profile: Profile, sizes: tuple[int, ...], robot: Robot | None, limits: bool = True
) -> Iterator[Profile]:
    count, start = len(profile.t), 0
    bounds = []
    for size in sizes:
        if start >= count:
            break
        bounds.append((start, min(start + size, count)))
        start += size
    if start < count:
        bounds.append((start, count))
    for lo, hi in bounds:
        part = slice(lo, hi)
        t = profile.t[part]
        wheels = {side: wheel_slice(profile.wheel(side), part) for side in SIDES}
        found = find_violations(t, wheels, robot) if limits and robot is not None else ()
        yield dataclasses.replace(
            profile,
            t=t,
            q=profile.q[part],
            qd=profile.qd[part],
            left=wheels["left"],
            right=wheels["right"],
            residual_pos=profile.residual_pos[part],
            residual_vel=profile.residual_vel[part],
            kinetic_energy_j=profile.kinetic_energy_j[part],
            wheel_paths_m={side: p[part] for side, p in profile.wheel_paths_m.items()},
            violations=found,
        )


# The profile with one wheel's speeds replaced (rates from them) and its violations recomputed.
def with_speed(profile: Profile, side: str, speed: np.ndarray, robot: Robot) -> Profile:
    old = profile.wheel(side)
    wheel = WheelProfile(speed, speed / profile.radius_m(side), old.accel_mps2, old.torque_nm)
    wheels = {s: wheel if s == side else profile.wheel(s) for s in SIDES}
    return dataclasses.replace(
        profile, **{side: wheel}, violations=find_violations(profile.t, wheels, robot)
    )


# The refusal compile_profile gives the whole profile and compile_travel the chunks: (type, text).
def refusals(profile: Profile, robot: Robot | None, limits: bool = True) -> tuple[tuple, tuple]:
    options = CompileOptions(source="m.yaml")
    found = []
    for compile_it in (
        lambda: compile_profile(profile, options),
        lambda: compile_travel(
            planned_travel(chunks_of(profile, LATE, robot, limits), 0.01), options
        ),
    ):
        with pytest.raises((InputError, CheckFailed)) as refused:
            compile_it()
        found.append((type(refused.value), str(refused.value)))
    return found[0], found[1]


@pytest.mark.parametrize("name", sorted(MISSIONS))
@pytest.mark.parametrize("period_us", [1_000, 3_000, 7_000, 10_000, 20_000])
def test_the_streamed_travel_is_the_whole_profiles_bit_for_bit(name, period_us):
    mission, profile = planned(name)
    period_s = period_us * 1e-6
    ticks, targets = plan_targets(profile, period_s)
    travel = planned_travel(chunks_of(profile, UNEVEN, mission.robot), period_s)
    assert travel.ticks == ticks
    for side in SIDES:
        assert travel.targets[side].shape == targets[side].shape
        assert np.array_equal(travel.targets[side], targets[side])
        assert travel.targets[side].tobytes() == targets[side].tobytes()  # -0.0 and all
    assert travel.duration_s == profile.duration_s and travel.samples == len(profile.t)
    assert travel.violations == profile.violations
    assert list(travel.residual_excess) == residual_excess(profile)
    assert travel.sample_interval_s == float(profile.t[1] - profile.t[0])


@pytest.mark.parametrize("name", sorted(MISSIONS))
def test_chunks_of_every_size_give_the_same_travel(name):
    mission, profile = planned(name)
    whole = planned_travel([profile], 0.01)
    for sizes in ((1,) * 5 + (2,), (5000,), (len(profile.t) - 1,), (333, 1, 1, 17)):
        travel = planned_travel(chunks_of(profile, sizes, mission.robot), 0.01)
        for side in SIDES:
            assert travel.targets[side].tobytes() == whole.targets[side].tobytes()
        assert (travel.fastest, travel.non_finite_t_s) == (whole.fastest, whole.non_finite_t_s)


# The figures today's self-check computed, from the whole run's arrays at once.
def whole_run_figures(table: Table, targets: dict[str, np.ndarray], scale: Scale) -> tuple:
    h = table.header
    ended_by = ("right", "right") if h.channels else SIDES
    worst, every, ends, final = 0.0, {}, {}, {}
    for side, (pos_q32, r, _, _), by in zip(
        SIDES, table_wheel_arrays(table), ended_by, strict=True
    ):
        p = targets[side]
        rate = (r >> 16).astype(np.int32).astype(np.float64) / 65536
        pos = (pos_q32 >> 16).astype(np.float64) / 65536
        worst = max(worst, float(np.max(np.abs(rate - np.diff(p)))))
        err = np.abs(pos - p[1:])
        last = np.cumsum([seg.ticks for seg in table.wheel(by)]) - 1
        every[side], ends[side], final[side] = (
            float(np.max(err)),
            float(np.max(err[last])),
            float(err[-1]),
        )
    return worst / scale.mps_to_counts_per_tick(1.0) * 1000, every, ends, final


# The figures of a CompileResult.
def figures(result) -> tuple:
    return (
        result.max_rate_error_mmps,
        result.travel_error_counts,
        result.segment_end_travel_error_counts,
        result.final_travel_error_counts,
    )


@pytest.mark.parametrize(
    "name, channels",
    [
        ("circle", None),
        ("figure-eight", None),
        ("figure-eight", True),
        ("figure-eight", False),
        ("waypoints", None),
        ("line", None),
        ("line", True),
    ],
)
def test_the_streamed_compile_gives_the_whole_profiles_table_and_figures(name, channels):
    mission, profile = planned(name)
    options = CompileOptions(
        tolerance_mps=mission.table.tolerance_mps, channels=channels, source=f"{name}.yaml"
    )
    whole = compile_profile(profile, options)
    travel = planned_travel(chunks_of(profile, UNEVEN, mission.robot), options.period_us * 1e-6)
    streamed = compile_travel(travel, options)
    assert streamed.data == whole.data and streamed.table == whole.table
    assert figures(streamed) == figures(whole)
    if channels is not None:
        assert whole.table.header.channels == channels
    # the figures are today's: the whole run replayed at once
    scale = Scale(profile.counts_per_rev, max(profile.radius_m(s) for s in SIDES), 0.01)
    assert figures(whole) == whole_run_figures(whole.table, travel.targets, scale)
    whole_travel = planned_travel([profile], 0.01)
    assert over_uno_warning(streamed, travel, 10_000) == over_uno_warning(
        whole, whole_travel, 10_000
    )


# Over a capacity no setting reaches: the capacity search tries all of them (well within its
# time budget, so the hint does not depend on the machine's speed).
@pytest.mark.parametrize("name", ["figure-eight", "line"])
def test_a_capacity_refusal_and_its_hint_are_the_same_streamed(name):
    mission, profile = planned(name)
    options = CompileOptions(capacity_bytes=40, source="m.yaml")
    travel = planned_travel(chunks_of(profile, UNEVEN, mission.robot), 0.01)
    messages = []
    for compile_it in (
        lambda: compile_profile(profile, options),
        lambda: compile_travel(travel, options),
    ):
        with pytest.raises(InputError, match="over the capacity of 40 bytes; no tolerance") as no:
            compile_it()
        messages.append(str(no.value))
    assert messages[0] == messages[1]


def test_the_shrink_advice_reads_the_sample_interval_across_a_one_sample_first_chunk():
    mission, profile = planned("circle")  # sampled at 100 Hz: a 1 kHz control rate is faster
    travel = planned_travel(chunks_of(profile, (1, 1, 50), mission.robot), 0.001)
    assert travel.sample_interval_s == pytest.approx(0.01, rel=1e-12)
    advice = shrink_advice(travel, 1000)
    assert "sampled at 100 Hz, below the 1000 Hz" in advice and "sample_rate to 1000" in advice


# Segments long enough that a block ends inside them, with R and P wrapping modulo 2^64.
LONG = (
    Segment(SLOPE, 1700, slope=123_456),
    Segment(SLOPE_CURVE, 2500, slope=-9_000_000, curve=2**30),
    Segment(KEEP, 1234),
    Segment(CURVE, 800, curve=-(2**31)),
    Segment(SLOPE, 1, slope=5),
    Segment(KEEP, 765),
)
HALF = (Segment(SLOPE, 3000, slope=-77_000), Segment(CURVE, 4000, curve=3_000), Segment(KEEP, 0))


@pytest.mark.parametrize("block", [1, 3, 1000, 65_536])
def test_the_blockwise_replay_is_wheel_arrays_bit_for_bit(block):
    whole = wheel_arrays(LONG, 20, 24)
    assert int(np.max(np.abs(whole[0].astype(np.float64)))) > 2**63 / 4  # P does wrap
    parts = list(wheel_blocks(LONG, 20, 24, block=block))
    assert [len(p[0]) for p in parts[:-1]] == [block] * (len(parts) - 1)
    for k in range(4):
        assert np.array_equal(np.concatenate([p[k] for p in parts]), whole[k])
    short = list(wheel_blocks(LONG, 20, 24, ticks=5000, block=block))  # the first 5000 ticks
    for k in range(4):
        assert np.array_equal(
            np.concatenate([p[k] for p in short]), wheel_arrays(LONG, 20, 24, 5000)[k]
        )
    with pytest.raises(IndexError, match="the segments hold 7000 ticks, the table 7001"):
        wheel_blocks(HALF, 20, 24, ticks=7001)


@pytest.mark.parametrize("block", [1, 3, 65_536])
@pytest.mark.parametrize("channels", [False, True])
def test_the_blockwise_streams_and_wheels_are_the_whole_tables(block, channels):
    header = TableHeader(10_000, 1440, 33_000, 200_000, 7000, 20, 24, 0, channels)
    table = Table(header, LONG, HALF)
    starts, firsts, seconds, wheels = [], [], [], []
    for start, first, second in stream_blocks(table, block):
        starts.append(start)
        firsts.append(first)
        seconds.append(second)
        wheels.append(wheels_of(channels, first, second))
    assert starts == list(range(0, 7000, block))
    whole_streams, whole_wheels = stream_arrays(table), table_wheel_arrays(table)
    for k in range(4):
        for parts, whole in ((firsts, whole_streams[0]), (seconds, whole_streams[1])):
            assert np.array_equal(np.concatenate([p[k] for p in parts]), whole[k])
        for w in range(2):
            joined = np.concatenate([p[w][k] for p in wheels])
            assert np.array_equal(joined, whole_wheels[w][k])


@pytest.mark.parametrize("channels", [False, True])
def test_the_self_check_figures_do_not_depend_on_the_block(channels):
    _, profile = planned("figure-eight")
    result = compile_profile(profile, CompileOptions(channels=channels))
    ticks, targets = plan_targets(profile, 0.01)
    scale = Scale(profile.counts_per_rev, max(profile.radius_m(s) for s in SIDES), 0.01)
    tol_rate = scale.mps_to_counts_per_tick(0.001)
    for block in (1, 7, 1000, 65_536):
        again = self_check(
            result.table, result.data, targets, tol_rate, scale, CompileOptions(), block
        )
        assert figures(again) == figures(result)
    # the table against a plan 2 counts off from tick 300 on: refused with the same figures
    moved = {side: np.where(np.arange(ticks + 1) >= 300, p + 2.0, p) for side, p in targets.items()}
    messages = set()
    for block in (1, 7, 65_536):
        with pytest.raises(InputError, match="self-check failed") as refused:
            self_check(result.table, result.data, moved, tol_rate, scale, CompileOptions(), block)
        messages.add(str(refused.value))
    assert len(messages) == 1


def test_a_table_leaving_the_range_late_is_refused_as_the_whole_run_was():
    # the rate reaches 2^46 (Q32) on tick 65,536 of a 100,000-tick ramp, the last of the fourth
    # block of 16,384; with channels a channel's own range is named first
    ramp = (Segment(SLOPE, 100_000, slope=2**30),)  # D = 2^30 << 0: R = k * 2^30
    for channels, field in ((False, "left"), (True, "table")):
        header = TableHeader(10_000, 1440, 33_000, 200_000, 100_000, 0, 0, 0, channels)
        table = Table(header, ramp, ramp)
        targets = {side: np.zeros(100_001) for side in SIDES}
        scale = Scale(1440, 0.033, 0.01)
        with pytest.raises(InputError, match="leaves the executor's range") as refused:
            self_check(table, b"", targets, 1.0, scale, CompileOptions(source="r.ukt"))
        assert refused.value.field == field


# Over the 0.4 m/s limit first in the fifth chunk and worst in the sixth, or the other way round.
@pytest.mark.parametrize("first, later", [(0.45, -0.61), (-0.61, 0.45)])
def test_a_speed_limit_broken_in_late_chunks_is_refused_as_the_whole_profile_is(first, later):
    mission, profile = planned("figure-eight")
    speed = profile.left.speed_mps.copy()
    speed[900], speed[1_500] = first, later
    bumped = with_speed(profile, "left", speed, mission.robot)
    whole, streamed = refusals(bumped, mission.robot)
    assert whole == streamed
    assert "left wheel speed -0.61 m/s at t = 9.000 s" in whole[1]


def test_a_nan_speed_in_a_late_chunk_is_refused_as_the_whole_profile_is():
    mission, profile = planned("figure-eight")
    speed = profile.right.speed_mps.copy()
    speed[1_400] = math.nan
    whole, streamed = refusals(with_speed(profile, "right", speed, mission.robot), mission.robot)
    assert whole == streamed and "right.speed: not a number at t = 14.000 s" in whole[1]
    # a NaN in a chunk that breaks no limit still makes the worst value NaN (np.argmax takes it)
    speed[950] = 0.55
    whole, streamed = refusals(with_speed(profile, "right", speed, mission.robot), mission.robot)
    assert whole == streamed and "right wheel speed nan m/s at t = 9.500 s" in whole[1]


def test_a_speed_over_the_formats_rate_in_a_late_chunk_is_refused_as_the_whole_profile_is():
    mission, profile = planned("line")
    speed = profile.right.speed_mps.copy()
    speed[800] = -300.0  # 21,000 counts per tick
    fast = dataclasses.replace(with_speed(profile, "right", speed, mission.robot), violations=())
    whole, streamed = refusals(fast, mission.robot, limits=False)
    assert whole == streamed and "-300 m/s at t = 8.000 s is" in whole[1]


@pytest.mark.parametrize(
    "row, column, value, message",
    [
        (2_000, 0, 1e-3, "constraint position residual 0.001 exceeds"),
        (2_300, 1, math.nan, "constraint position residual nan exceeds"),
        (2_100, None, math.inf, "constraint velocity residual inf exceeds"),
    ],
)
def test_a_residual_excess_in_a_late_chunk_is_refused_as_the_whole_profile_is(
    row, column, value, message
):
    mission, profile = planned("circle")
    pos, vel = profile.residual_pos.copy(), profile.residual_vel.copy()
    if column is None:
        vel[row, 0] = value
    else:
        pos[row, column] = value
    broken = dataclasses.replace(profile, residual_pos=pos, residual_vel=vel)
    whole, streamed = refusals(broken, mission.robot)
    assert whole == streamed and whole[0] is CheckFailed and message in whole[1]


# Residual arrays with the corner cases of motion.residual_excess: a column of NaN only (left
# out), a NaN in the first row, a start off the constraints (φ' then not judged), no columns.
def residual_cases() -> list[tuple[np.ndarray, np.ndarray]]:
    n = 40
    rng = np.random.default_rng(7)
    small = rng.uniform(-1e-8, 1e-8, (n, 3))
    all_nan = small.copy()
    all_nan[:, 1] = math.nan
    first_nan = small.copy()
    first_nan[0, 2] = math.nan
    late_nan = all_nan.copy()
    late_nan[33, 0] = math.nan
    off = small.copy()
    off[0, 0] = 5e-6
    grows = small.copy()
    grows[25, 2] = 3e-6
    return [
        (small, small),
        (all_nan, small),
        (first_nan, small),
        (late_nan, small),
        (off, grows),
        (grows, small),
        (small, grows),
        (np.zeros((n, 0)), np.zeros((n, 0))),
        (np.full((n, 2), math.nan), small),
    ]


@pytest.mark.parametrize("case", range(len(residual_cases())))
def test_the_running_residual_check_is_residual_excess_on_the_whole(case):
    pos, vel = residual_cases()[case]
    n = len(pos)
    t = np.arange(n) * 0.01
    wheel = WheelProfile(np.full(n, 0.1), np.full(n, 3.0), np.zeros(n))
    profile = Profile(
        model="synthetic",
        t=t,
        coords=(),
        q=np.zeros((n, 0)),
        qd=np.zeros((n, 0)),
        left=wheel,
        right=wheel,
        residual_names=("a", "b", "c")[: pos.shape[1]],
        residual_pos=pos,
        residual_vel=vel,
        kinetic_energy_j=np.zeros(n),
        wheel_radius_m=0.033,
        track_width_m=0.2,
        counts_per_rev=1440,
        lap_time_s=None,
    )
    expected = repr(residual_excess(profile))
    for sizes in ((1, 7), (20,), (1,) * 39):
        travel = planned_travel(chunks_of(profile, sizes, None), 0.01)
        assert repr(list(travel.residual_excess)) == expected


def test_a_stream_that_does_not_continue_or_is_empty_is_refused():
    mission, profile = planned("line")
    first, second = list(chunks_of(profile, (100,), mission.robot))[:2]
    with pytest.raises(ValueError, match=r"chunk 1 starts at t = 0\.0 s, not after"):
        planned_travel([first, first], 0.01)
    with pytest.raises(ValueError, match="counts_per_rev differs"):
        planned_travel([first, dataclasses.replace(second, counts_per_rev=1000)], 0.01)
    with pytest.raises(ValueError, match="no samples"):
        planned_travel([], 0.01)
    travel = planned_travel([first, second], 0.01)
    assert isinstance(travel, PlannedTravel) and travel.samples == len(profile.t)
    with pytest.raises(ValueError, match="the options' period"):
        compile_travel(travel, CompileOptions(period_us=20_000))


def test_a_one_sample_plan_is_refused_as_the_whole_profile_is():
    mission, profile = planned("line")
    one = next(chunks_of(profile, (1,), mission.robot))
    ticks, targets = plan_targets(one, 0.01)
    travel = planned_travel([one], 0.01)
    assert travel.ticks == ticks and all(
        np.array_equal(travel.targets[s], targets[s]) for s in SIDES
    )
    with pytest.raises(InputError, match="lasts 0 s, less than one control tick") as refused:
        compile_travel(travel, CompileOptions(source="m.yaml"))
    with pytest.raises(InputError) as whole:
        compile_profile(one, CompileOptions(source="m.yaml"))
    assert str(refused.value) == str(whole.value)


def test_the_segments_ends_may_fall_on_any_block():
    # a curve of 1 tick at the very start and the end: the first and last ticks end segments
    segs = (
        Segment(CURVE, 1, curve=5),
        Segment(SLOPE, 9998, slope=3),
        Segment(SLOPE_CURVE, 1, 0, 1),
    )
    header = TableHeader(10_000, 1440, 33_000, 200_000, 10_000, 10, 10, 0, False)
    table = Table(header, segs, segs)
    p = wheel_arrays(segs, 10, 10)[0]
    target = np.concatenate(([0.0], (p >> 16).astype(np.float64) / 65536 + 0.25))
    target[1 + 9_999] += 0.5  # the last tick, a segment end, 0.75 off
    targets = {"left": target, "right": target}
    scale = Scale(1440, 0.033, 0.01)
    figures_of = {
        block: figures(self_check(table, b"", targets, 1.0, scale, CompileOptions(), block))
        for block in (1, 2, 9_999, 10_000, 16_384)
    }
    assert len(set(map(repr, figures_of.values()))) == 1
    assert figures_of[1] == whole_run_figures(table, targets, scale)
    assert figures_of[1][2]["left"] == pytest.approx(0.75, abs=2**-16)
