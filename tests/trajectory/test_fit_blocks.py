"""The fit reads each candidate's ticks in blocks (fit._MAX_BLOCK at most) and tables the tick
powers of a segment's first fit._POLY_TABLE ticks only: a segment longer than a block or the
table is found as it was when the look-ahead spanned it whole, whatever their sizes."""

from __future__ import annotations

import numpy as np
import pytest

from uktool.trajectory import fit
from uktool.trajectory.compiler import CompileOptions, compile_profile
from uktool.trajectory.synthetic import profile_from_speeds


# 3 s ramps to 0.2 m/s and back around a 90 s cruise, the inner wheel a little slower and
# wavering: segments of thousands of ticks beside short ones.
def cruise_profile():
    def ramp(t):
        return 0.2 * np.clip(np.minimum(t, 96.0 - t) / 3.0, 0.0, 1.0)

    return profile_from_speeds(
        ramp, lambda t: ramp(t) * (0.9 + 0.02 * np.sin(t / 7.0)), 96.0, sample_hz=100.0
    )


@pytest.mark.parametrize("block", [256, 1_000])
def test_a_small_block_fits_the_same_table(block, monkeypatch):
    profile = cruise_profile()
    options = CompileOptions(source="cruise")
    whole = compile_profile(profile, options)
    longest = max(s.ticks for s in whole.table.left + whole.table.right)
    assert longest > 4 * block  # the longest segment spans several blocks
    monkeypatch.setattr(fit, "_MAX_BLOCK", block)
    monkeypatch.setattr(fit, "_POLY_TABLE", 2 * block)
    blocked = compile_profile(profile, options)
    assert blocked.data == whole.data
    assert blocked.travel_error_counts == whole.travel_error_counts
    assert blocked.max_rate_error_mmps == whole.max_rate_error_mmps
