"""A table that cannot fit the capacity is refused as soon as that is certain (issue 13, item 7):
the greedy fit never takes a segment back, so once the segments fitted so far need more bytes
than the capacity leaves, no table at that tolerance fits; the fit stops there, and so does
every try of the tolerance search behind the hint."""

from __future__ import annotations

import re
import time

import pytest

from uktool.errors import InputError
from uktool.trajectory import synthetic
from uktool.trajectory.compiler import CompileOptions, compile_profile

UNO_BYTES = 846  # compiler.UNO_TABLE_BYTES


def test_a_long_mission_is_refused_early_with_a_lower_bound():
    # an Uno holds about 5 minutes of it: the fit must stop well before the end of 20
    prof = synthetic.figure_eight(1200.0, wheel_radius_m=0.0325, counts_per_rev=1440)
    start = time.perf_counter()
    with pytest.raises(InputError) as err:
        compile_profile(prof, CompileOptions(capacity_bytes=UNO_BYTES, source="long.yaml"))
    seconds = time.perf_counter() - start
    msg = str(err.value)
    found = re.search(r"at least (\d+) bytes \(found ([\d.]+) s into the ([\d.]+) s run", msg)
    assert found, msg
    assert int(found.group(1)) > UNO_BYTES
    assert float(found.group(2)) < 0.5 * float(found.group(3))  # stopped early in the run
    assert f"capacity of {UNO_BYTES} bytes" in msg
    assert seconds < 60, seconds  # generous (a busy machine); the full compile takes minutes


def test_a_table_that_fits_is_the_same_with_or_without_the_capacity():
    prof = synthetic.figure_eight(20.0, wheel_radius_m=0.0325, counts_per_rev=1440)
    free = compile_profile(prof, CompileOptions())
    capped = compile_profile(prof, CompileOptions(capacity_bytes=free.size_bytes))
    assert capped.data == free.data
