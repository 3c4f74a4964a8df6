"""Every example's table in version 3 against version 2 (issue 19, item 2): the figures of
bench/format_bench.py as bounds, the requirements, and the compiler's travel guarantee."""

from __future__ import annotations

import pytest

from tests.examples import EXAMPLES
from uktool.mission.load import load_mission
from uktool.planning.planner import plan
from uktool.trajectory.compiler import CompileOptions, compile_profile
from uktool.trajectory.format import decode_device_table, encode_table_v2

# bench/format_bench.py: version 3 bytes measured; version 2 bytes of main before version 3
MEASURED_V3 = {
    "circle": 41,
    "diff-circle": 58,
    "ellipse": 81,
    "figure-eight": 221,
    "waypoints": 114,
}
MAIN_V2 = {"circle": 54, "diff-circle": 79, "ellipse": 150, "figure-eight": 471, "waypoints": 199}
REQUIRED = {"figure-eight": 380, "waypoints": 150}  # issue 19


@pytest.mark.parametrize("name", sorted(MEASURED_V3))
def test_an_example_is_a_fifth_smaller_than_in_version_2(name):
    m = load_mission(EXAMPLES / f"{name}.yaml")
    result = compile_profile(plan(m), CompileOptions(tolerance_mps=m.table.tolerance_mps))
    size = result.size_bytes
    assert size <= MEASURED_V3[name] and size <= REQUIRED.get(name, size)
    assert size <= 0.8 * MAIN_V2[name]
    # the wheels' segments in version 2 take at least a quarter more than in version 3
    wheels = compile_profile(
        plan(m), CompileOptions(tolerance_mps=m.table.tolerance_mps, channels=False)
    )
    assert len(encode_table_v2(wheels.table)) >= 1.25 * wheels.size_bytes >= 1.25 * size
    assert decode_device_table(result.data) == result.table
    assert max(result.segment_end_travel_error_counts.values()) <= 1.0
