"""Issue 19, item 2 figures: table format version 3 against version 2 on every example, and the
size requirements.

    every examples/*.yaml at its mission's tolerance     v2 bytes (main before version 3), v3
                                                         bytes of the wheels and of the table
                                                         the compiler chose (wheels or channels),
                                                         the change
    trapezoid circle and line, 180 s and 3,600 s        requirement: <= 100 B each
    examples/figure-eight.yaml                          requirement: <= 380 B
    examples/waypoints.yaml                             requirement: <= 150 B
    figure-eight at 0.2 m/s on an Uno (846 B)            requirement: >= 150 s
    travel error                                        <= 1 count at every segment end (the
                                                        compiler's self-check)

Run: .venv/bin/python bench/format_bench.py   (prints figures; no pass/fail; ~2-3 minutes)
     .venv/bin/python bench/format_bench.py --quick   (the examples only)
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

from uktool.errors import InputError
from uktool.mission.load import load_mission
from uktool.planning.planner import plan
from uktool.trajectory.compiler import UNO_TABLE_BYTES, CompileOptions, compile_profile
from uktool.trajectory.format import decode_table

sys.path.insert(0, str(Path(__file__).resolve().parent))
from settle_bench import cruise_profiles

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# main at 2fc23d5 (version 2, its compiler optimising bytes), measured with this bench's settings
V2_MAIN_BYTES = {
    "circle": 54,
    "diff-circle": 79,
    "ellipse": 150,
    "figure-eight": 471,
    "waypoints": 199,
    "circle 180 s": 75,
    "line 180 s": 76,
    "circle 3600 s": 78,
    "line 3600 s": 80,
}
LIMITS = {"figure-eight": 380, "waypoints": 150}
CRUISE_LIMIT = 100
UNO_SECONDS_REQUIRED = 150.0


# Compile one profile: a line of v2 against v3 figures, the wheels' table beside the one the
# compiler chose (wheels or channels), and the limit when there is one.
def compare(name: str, profile, options: CompileOptions, limit: int | None = None) -> str:
    start = time.perf_counter()
    result = compile_profile(profile, options)
    seconds = time.perf_counter() - start
    wheels = compile_profile(profile, replace(options, channels=False))
    v3 = result.size_bytes
    main_v2 = V2_MAIN_BYTES.get(name)
    layout = decode_table(result.data).layout
    assert layout is not None and layout.codes is not None
    ends = max(result.segment_end_travel_error_counts.values())
    change = f"{100 * (v3 - main_v2) / main_v2:+6.1f} %" if main_v2 else "       "
    verdict = "" if limit is None else f"  (<= {limit}: {'yes' if v3 <= limit else 'NO'})"
    mode = "channels" if result.table.header.channels else "wheels"
    return (
        f"{name:<15} v2 {main_v2 if main_v2 else '-':>5} B  v3 wheels {wheels.size_bytes:5d} B"
        f"  v3 {v3:5d} B {mode:<8} {change}  header {layout.header_bytes} B  "
        f"{len(result.table.left) + len(result.table.right):3d} seg  end travel err {ends:5.3f}"
        f"  {seconds:5.1f} s{verdict}"
    )


def examples() -> None:
    print("examples at their missions' tolerance, 100 Hz (v2: main before version 3):")
    for path in sorted(EXAMPLES.glob("*.yaml")):
        m = load_mission(path)
        options = CompileOptions(tolerance_mps=m.table.tolerance_mps, source=path.name)
        print("  " + compare(path.stem, plan(m), options, LIMITS.get(path.stem)))


# The trapezoid circles and lines of bench/settle_bench.py, v2 against v3.
def cruises() -> None:
    print(f"trapezoid cruises at 1 mm/s, 100 Hz (requirement <= {CRUISE_LIMIT} B):")
    for label, prof in cruise_profiles():
        print("  " + compare(label, prof, CompileOptions(), CRUISE_LIMIT))


# The size of a `duration_s` figure-eight at a constant 0.2 m/s against an Uno, or None.
def uno_size(duration_s: float) -> int | None:
    m = load_mission(EXAMPLES / "figure-eight.yaml")
    speed = replace(m.speed, law="constant", speed_mps=0.2)
    mission = replace(m, speed=speed, duration_s=duration_s, laps=None)
    try:
        return compile_profile(
            plan(mission), CompileOptions(capacity_bytes=UNO_TABLE_BYTES)
        ).size_bytes
    except InputError:
        return None


# The longest figure-eight at 0.2 m/s whose table fits an Uno, to 5 s (size grows with duration).
def uno_seconds() -> None:
    start = time.perf_counter()
    low, high = 60.0, 600.0
    best = uno_size(low)
    assert best is not None, "60 s must fit"
    while high - low > 5.0:
        mid = round((low + high) / 2 / 5) * 5
        size = uno_size(mid)
        if size is None:
            high = mid
        else:
            low, best = mid, size
    print(
        f"figure-eight at 0.2 m/s on an Uno ({UNO_TABLE_BYTES} B): {low:.0f} s fit ({best} B), "
        f"{high:.0f} s do not (requirement >= {UNO_SECONDS_REQUIRED:.0f} s; "
        f"{time.perf_counter() - start:.0f} s to find)"
    )


def main() -> None:
    examples()
    if "--quick" in sys.argv:
        return
    cruises()
    uno_seconds()


if __name__ == "__main__":
    main()
