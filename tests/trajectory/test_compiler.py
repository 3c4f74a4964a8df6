"""The compiler: sizes, tolerances against independent integrals of the plan, and refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uktool.errors import InputError
from uktool.planning.motion import Violation
from uktool.trajectory import synthetic
from uktool.trajectory.compiler import CompileOptions, compile_profile
from uktool.trajectory.executor import replay
from uktool.trajectory.format import decode_table
from uktool.trajectory.travel import planned_travel

CPR, RADIUS = 1440, 0.033
COUNTS_PER_M = CPR / (2 * math.pi * RADIUS)


# Replayed travel in counts per wheel after every tick.
def replayed_positions(table) -> dict[str, np.ndarray]:
    run = replay(table)
    return {side: np.asarray(run[side]["position_q16"]) / 65536 for side in ("left", "right")}


def test_the_paper_circle_fits_in_64_bytes_with_no_drift():
    prof = synthetic.constant(0.075, 0.125, 26.0, wheel_radius_m=0.0325, counts_per_rev=1440)
    res = compile_profile(prof, CompileOptions())
    assert res.size_bytes <= 64
    pos = replayed_positions(res.table)
    for side, speed in (("left", 0.075), ("right", 0.125)):
        # analytic travel: speed * t in counts, at the end of each tick
        t_end = np.arange(1, 2601) * 0.01
        exact = speed * t_end * 1440 / (2 * math.pi * 0.0325)
        assert np.max(np.abs(pos[side] - exact)) <= 1.0
    assert res.max_rate_error_mmps <= 1.0


@pytest.mark.parametrize("tolerance_mps", [0.0005, 0.001, 0.004])
def test_sinusoid_rates_stay_within_tolerance_and_travel_within_one_count(tolerance_mps):
    w = 2 * math.pi / 7.0
    prof = synthetic.profile_from_speeds(
        lambda t: 0.2 + 0.1 * np.sin(w * t),
        lambda t: -0.05 + 0.15 * np.cos(w * t),
        20.0,
        wheel_radius_m=RADIUS,
        counts_per_rev=CPR,
    )
    res = compile_profile(prof, CompileOptions(tolerance_mps=tolerance_mps))
    run = replay(res.table)
    t0, t1 = np.arange(2000) * 0.01, np.arange(1, 2001) * 0.01
    travel = {  # closed-form integrals of the speed laws, in counts
        "left": (0.2 * t1 - 0.1 / w * (np.cos(w * t1) - 1)) * COUNTS_PER_M,
        "right": (-0.05 * t1 + 0.15 / w * np.sin(w * t1)) * COUNTS_PER_M,
    }
    for side in ("left", "right"):
        pos = np.asarray(run[side]["position_q16"]) / 65536
        rate = np.asarray(run[side]["rate_q16"]) / 65536
        exact_prev = np.concatenate(([0.0], travel[side][:-1]))
        mean_speed_counts = travel[side] - exact_prev  # exact travel during each tick
        assert np.max(np.abs(pos - travel[side])) <= 1.0 + 1e-3
        tol_counts = tolerance_mps * COUNTS_PER_M * 0.01
        assert np.max(np.abs(rate - mean_speed_counts)) <= tol_counts * (1 + 1e-3)
        assert len(t0) == len(rate)
    assert res.max_rate_error_mmps <= tolerance_mps * 1000


def test_a_tighter_tolerance_costs_bytes():
    # a coarse encoder: the rate tolerance, not the one-count travel bound, sets the size
    prof = synthetic.figure_eight(20.0, lap_s=20.0, wheel_radius_m=RADIUS, counts_per_rev=48)
    sizes = [
        compile_profile(prof, CompileOptions(tolerance_mps=t)).size_bytes
        for t in (0.0005, 0.002, 0.008)
    ]
    assert sizes[0] > sizes[1] > sizes[2]


def test_with_a_fine_encoder_the_travel_bound_sets_the_size_and_a_window_relaxes_it():
    prof = synthetic.figure_eight(30.0, wheel_radius_m=RADIUS, counts_per_rev=CPR)
    strict = compile_profile(prof, CompileOptions())
    loose = compile_profile(prof, CompileOptions(tolerance_mps=0.004))
    windowed = compile_profile(prof, CompileOptions(travel_window_counts=4.0))
    assert loose.size_bytes <= strict.size_bytes * 1.1  # a looser rate bound buys little here
    assert windowed.size_bytes < strict.size_bytes * 0.95
    assert max(strict.travel_error_counts.values()) <= 1.0
    assert 1.0 < max(windowed.travel_error_counts.values()) <= 4.0
    assert max(windowed.segment_end_travel_error_counts.values()) <= 1.0


def test_a_60s_figure_eight_fits_one_kilobyte():
    prof = synthetic.figure_eight(60.0, wheel_radius_m=RADIUS, counts_per_rev=CPR)
    res = compile_profile(prof, CompileOptions())
    assert res.size_bytes <= 1024
    assert max(res.travel_error_counts.values()) <= 1.0 and res.max_rate_error_mmps <= 1.0
    assert decode_table(res.data).header.total_ticks == 6000


@pytest.mark.parametrize("period_us,cpr", [(20_000, 3000), (1000, 20), (1000, 3000), (5000, 64)])
def test_other_tick_rates_and_encoders(period_us, cpr):
    prof = synthetic.profile_from_speeds(
        lambda t: 0.3 * np.sin(t),
        lambda t: 0.1 + 0 * t,
        6.0,
        wheel_radius_m=RADIUS,
        counts_per_rev=cpr,
    )
    res = compile_profile(prof, CompileOptions(period_us=period_us))
    travel = planned_travel([prof], period_us * 1e-6)
    ticks, targets = travel.ticks, travel.targets
    pos = replayed_positions(res.table)
    for side in ("left", "right"):
        assert np.max(np.abs(pos[side] - targets[side][1:])) <= 1.0
    assert res.max_rate_error_mmps <= 1.0 and res.table.header.total_ticks == ticks


def test_an_infeasible_profile_is_refused_naming_wheel_time_and_value():
    prof = synthetic.constant(0.1, 0.6, 5.0)
    prof = type(prof)(
        **{**prof.__dict__, "violations": (Violation("right", "speed", 2.5, 0.6, 0.5),)}
    )
    with pytest.raises(InputError) as err:
        compile_profile(prof, CompileOptions(source="m.yaml"))
    msg = str(err.value)
    assert msg.startswith("m.yaml: right.speed:") and "right wheel" in msg
    assert "t = 2.500 s" in msg and "0.6 m/s" in msg and "0.5 m/s" in msg


def test_rates_beyond_the_format_are_refused():
    prof = synthetic.constant(0.1, 40.0, 1.0, wheel_radius_m=0.01, counts_per_rev=3000)
    with pytest.raises(InputError, match="over the format's limit of 16384"):
        compile_profile(prof, CompileOptions(period_us=20_000))


def test_over_capacity_suggests_a_tolerance_that_fits():
    prof = synthetic.figure_eight(30.0, wheel_radius_m=RADIUS, counts_per_rev=48)
    size = compile_profile(prof, CompileOptions()).size_bytes
    cap = (size + compile_profile(prof, CompileOptions(tolerance_mps=0.004)).size_bytes) // 2
    with pytest.raises(InputError) as err:
        compile_profile(prof, CompileOptions(capacity_bytes=cap, source="f8.yaml"))
    msg = str(err.value)
    assert f"capacity of {cap} bytes" in msg
    # the fit stops once its table is certain not to fit: it names a lower bound of the size;
    # else the size of the table it built under the capacity's limits (the beam's gain is not
    # known before the greedy ends, so its pick of payload scales may differ from a free compile)
    if "at least" in msg:
        assert cap < int(msg.split("at least ")[1].split()[0]) <= size
    else:
        assert cap < int(msg.split()[2])
    hint = float(msg.split("--tolerance-mm-s ")[1].split()[0])
    assert hint > 1.0
    assert compile_profile(prof, CompileOptions(tolerance_mps=hint / 1000)).size_bytes <= cap


def test_when_no_tolerance_helps_the_hint_names_a_travel_window_that_fits():
    prof = synthetic.figure_eight(30.0, wheel_radius_m=RADIUS, counts_per_rev=CPR)
    strict = compile_profile(prof, CompileOptions()).size_bytes
    wide = compile_profile(prof, CompileOptions(travel_window_counts=5.0)).size_bytes
    with pytest.raises(InputError) as err:
        compile_profile(prof, CompileOptions(capacity_bytes=(strict + wide) // 2))
    msg = str(err.value)
    assert "--travel-window" in msg
    window = float(msg.split("--travel-window ")[1].split()[0])
    tol = float(msg.split("--tolerance-mm-s ")[1].split()[0]) if "--tolerance" in msg else 1.0
    named = int(msg.split("would fit (")[1].split()[0])
    fitted = compile_profile(
        prof, CompileOptions(tolerance_mps=tol / 1000, travel_window_counts=window)
    )
    assert fitted.size_bytes == named <= (strict + wide) // 2


def test_an_impossible_capacity_says_so():
    prof = synthetic.figure_eight(10.0, wheel_radius_m=RADIUS, counts_per_rev=CPR)
    with pytest.raises(InputError, match="with a travel window up to 10 counts fits: shorten"):
        compile_profile(prof, CompileOptions(capacity_bytes=60))


def test_a_profile_shorter_than_a_tick_is_refused():
    prof = synthetic.constant(0.1, 0.1, 0.005)
    with pytest.raises(InputError, match="less than one control tick"):
        compile_profile(prof, CompileOptions(source="short.yaml"))


def test_standing_still_is_one_keep_segment_per_wheel():
    res = compile_profile(synthetic.constant(0.0, 0.0, 5.0), CompileOptions())
    # a 22-byte header, two 12-bit KEEPs of 500 ticks (k_ticks 9) in 3 bytes, the CRC
    assert res.size_bytes == 29 and len(res.table.left) == len(res.table.right) == 1
    assert max(res.travel_error_counts.values()) == 0.0
