"""The compiler settles (issue 19, item 1): a cruise or a hold costs a constant number of bytes
whatever its length, within the one-count travel bound the executor replay checks; the capacity
search tries tolerance and travel window together; compile warns over an Uno's capacity."""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.examples import EXAMPLES
from uktool.cli import main
from uktool.errors import InputError
from uktool.trajectory import synthetic
from uktool.trajectory.compiler import (
    HINT_BUDGET_S,
    UNO_TABLE_BYTES,
    CompileOptions,
    compile_profile,
)
from uktool.trajectory.executor import replay


# Surface speed of a trapezoid: ramps of 1 s to 0.2 m/s and down to rest at `duration_s`.
def trapezoid(duration_s: float, scale: float = 1.0):
    def law(t: np.ndarray) -> np.ndarray:
        return np.clip(np.minimum(t, duration_s - t), 0.0, 1.0) * 0.2 * scale

    return law


# A trapezoid circle (the inner wheel at 0.6 of the outer's speed), sampled at 100 Hz.
def circle(duration_s: float):
    return synthetic.profile_from_speeds(
        trapezoid(duration_s, 0.6), trapezoid(duration_s), duration_s, sample_hz=100
    )


def test_a_cruise_costs_the_same_bytes_at_60_and_300_seconds():
    short = compile_profile(circle(60.0), CompileOptions())
    long = compile_profile(circle(300.0), CompileOptions())
    assert short.size_bytes <= 100 and long.size_bytes <= 100  # was 2.3 B per cruise second
    assert long.size_bytes - short.size_bytes <= 6  # only the hold's tick count grows (varint)
    assert max(long.segment_end_travel_error_counts.values()) <= 1.0
    assert max(long.travel_error_counts.values()) <= 1.0


def test_the_replayed_hold_follows_the_plan_within_one_count():
    prof = circle(120.0)
    result = compile_profile(prof, CompileOptions())
    out = replay(result.table)
    ticks = result.table.header.total_ticks
    for side in ("left", "right"):
        speed = np.asarray(prof.wheel(side).speed_mps)
        counts_per_m = 1440 / (2 * np.pi * 0.033)
        planned = np.cumsum((speed[1:] + speed[:-1]) / 2 * 0.01) * counts_per_m
        replayed = np.asarray(out[side]["position_q16"], dtype=np.float64) / 65536
        assert len(replayed) == ticks
        assert np.max(np.abs(replayed - planned[:ticks])) <= 1.0


def test_standing_still_after_a_move_is_a_constant_cost():
    def law(duration_s):
        return lambda t: np.where(t < 2.0, 0.1 * np.sin(np.pi * t / 2.0) ** 2, 0.0) + 0 * t

    sizes = [
        compile_profile(
            synthetic.profile_from_speeds(law(d), law(d), d, sample_hz=100), CompileOptions()
        ).size_bytes
        for d in (30.0, 300.0)
    ]
    assert sizes[1] - sizes[0] <= 4, sizes


def test_compile_is_deterministic():
    prof = synthetic.figure_eight(10.0, wheel_radius_m=0.0325, counts_per_rev=1440)
    assert (
        compile_profile(prof, CompileOptions()).data == compile_profile(prof, CompileOptions()).data
    )


def test_the_capacity_search_names_settings_that_fit_within_its_budget():
    prof = synthetic.figure_eight(20.0, wheel_radius_m=0.0325, counts_per_rev=1440)
    strict = compile_profile(prof, CompileOptions()).size_bytes
    wide = compile_profile(prof, CompileOptions(travel_window_counts=10.0)).size_bytes
    cap = (strict + wide) // 2
    start = time.monotonic()
    with pytest.raises(InputError) as err:
        compile_profile(prof, CompileOptions(capacity_bytes=cap))
    assert time.monotonic() - start < HINT_BUDGET_S + 10  # one try may overrun; a loaded machine
    msg = str(err.value)
    window = float(msg.split("--travel-window ")[1].split()[0])
    tol = float(msg.split("--tolerance-mm-s ")[1].split()[0]) if "--tolerance" in msg else 1.0
    fitted = compile_profile(
        prof, CompileOptions(tolerance_mps=tol / 1000, travel_window_counts=window)
    )
    assert fitted.size_bytes <= cap and f"({fitted.size_bytes} bytes)" in msg


def test_a_1khz_mission_sampled_at_100hz_is_told_about_sample_rate():
    prof = synthetic.figure_eight(20.0, wheel_radius_m=0.0325, counts_per_rev=1440, sample_hz=100)
    with pytest.raises(InputError, match="set the mission's sample_rate to 1000"):
        compile_profile(prof, CompileOptions(period_us=1000, capacity_bytes=60))


def test_compile_warns_over_an_uno_and_writes_the_table(capsys, tmp_path):
    mission = tmp_path / "long.yaml"
    text = (EXAMPLES / "figure-eight.yaml").read_text(encoding="utf-8")
    mission.write_text(
        text.replace("duration: 60.0", "duration: 180.0").replace("laps: 2", "laps: 6"),
        encoding="utf-8",
    )
    out = tmp_path / "long.ukt"
    main(["compile", str(mission), "-o", str(out), "--streams", "wheels"])  # ~1 kB: over
    err = capsys.readouterr().err
    assert out.stat().st_size > UNO_TABLE_BYTES
    assert f"over an Uno's {UNO_TABLE_BYTES}" in err and f"--capacity {UNO_TABLE_BYTES}" in err
