"""Odometry calibration measured in truth, on both targets: a robot whose true geometry is off
drives its UMBmark runs on the MuJoCo world, `uktool calibrate odometry` reads their ends from
the truth file and writes the effective geometry, and the paper's circle flown with it is within
the requirement (true lap <= 0.3 %, true path <= 10 mm) where its lap was >= 3 % off before.

Cheaper than bench/odometry_calibration.py (every case, and the figure-eight): one run per
direction (the world is noise-free), and on simavr squares of 0.5 m and a 0.5 m straight.
Measured here (Python emulator): right +2 %: lap -4.93 % before, -0.17 % after, path 1.2 mm;
track -2.5 % and right +1 % with the motors 20 % apart: -5.02 % before, -0.21 % after, 8.3 mm."""

from __future__ import annotations

import pytest

from uktool.trial import odometry as trial
from uktool.trial.flights import avr_unavailable

CASES = {c.name: c for c in trial.CASES}
LAP_PCT, PATH_M = 0.3, 0.010  # the requirement, after calibration


@pytest.mark.parametrize("case", ["right+2%", "track-2.5%,right+1%,gains+-20%"])
def test_calibration_from_truth_brings_the_true_circle_within_the_requirement(
    target, case, tmp_path
):
    if target == "avr" and (why := avr_unavailable()):
        pytest.skip(f"avr target: {why}")
    c = CASES[case]
    m = trial.write_missions(tmp_path)
    side = 1.0 if target == "python" else 0.5
    if target == "python":  # the same world on simavr: tests/world's blind-spot test's kind
        before = trial.fly(target, c, m.circle, m, tmp_path, "before")
        print(f"figure: {target} {case}: circle lap {before['lap_time_error_pct']:+.3f} % before")
        assert abs(before["lap_time_error_pct"]) >= 3.0
    fit = trial.calibrate(target, c, m, tmp_path, side, 1, side)
    after = trial.fly(target, c, m.circle, m, tmp_path, "after")
    r = fit["after"]["wheel_radius"]
    print(
        f"figure: {target} {case}: circle lap {after['lap_time_error_pct']:+.3f} % after (path "
        f"{1e3 * after['path_error_max_m']:.2f} mm); radii {1e3 * r['left']:.3f}/"
        f"{1e3 * r['right']:.3f} mm, track {1e3 * fit['after']['track_width']:.2f} mm"
    )
    assert abs(after["lap_time_error_pct"]) <= LAP_PCT
    assert after["path_error_max_m"] <= PATH_M
    # the effective right/left ratio is the true one, but for the squares' tracking: motors 20 %
    # apart make one wheel lag the other in each move (seen 5.6e-4 on simavr)
    assert r["right"] / r["left"] == pytest.approx(c.right / c.left, rel=1e-3)
