"""Issue 19, item 1 figure: how long `compile --capacity` takes to answer.

The capacity search ("an honest capacity search ... a few seconds at most") runs when a table
does not fit: it tries tolerance and travel window together and names the least loosening that
fits, or says that none does. Each case below is one `compile_profile` call with a capacity,
timed from the planned profile (planning is not part of it), with what it answered:

    examples/figure-eight.yaml, --capacity 450       the issue's case (15-30 s, "nothing fits")
    figure-eight at 0.2 m/s for 220 s, 846 B          fits an Uno at the asked settings
    figure-eight at 0.2 m/s for 240 s, 846 B          over: the search names settings that fit
    figure-eight at 0.2 m/s for 300 s, 846 B          over: the search tries every setting
    figure-eight at 0.2 m/s for 600 s, 846 B          over whatever the settings: it says so
    examples/waypoints.yaml, --capacity 60            over whatever the settings: it says so

Requirement: each answer within 5 s (a few seconds) on this 2-core machine.

Run: .venv/bin/python bench/capacity_bench.py   (~1 minute)
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from uktool.errors import InputError
from uktool.mission.load import load_mission
from uktool.planning.planner import plan
from uktool.trajectory.compiler import UNO_TABLE_BYTES, CompileOptions, compile_profile

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
LIMIT_S = 5.0


# The planned profile of an example, or of the figure-eight at a constant 0.2 m/s for `seconds`.
def profile_of(name: str, seconds: float | None = None):
    m = load_mission(EXAMPLES / f"{name}.yaml")
    if seconds is not None:
        speed = replace(m.speed, law="constant", speed_mps=0.2)
        m = replace(m, speed=speed, duration_s=seconds, laps=None)
    return plan(m)


# One timed compile against a capacity: the seconds it took and what it answered.
def answer(profile, capacity: int) -> tuple[float, str]:
    start = time.perf_counter()
    try:
        result = compile_profile(profile, CompileOptions(capacity_bytes=capacity))
        said = f"fits: {result.size_bytes} B"
    except InputError as refused:
        said = str(refused).split("; ", 1)[-1]
    return time.perf_counter() - start, said


def main() -> None:
    cases = [
        ("examples/figure-eight.yaml", profile_of("figure-eight"), 450),
        ("figure-eight 0.2 m/s 220 s", profile_of("figure-eight", 220.0), UNO_TABLE_BYTES),
        ("figure-eight 0.2 m/s 240 s", profile_of("figure-eight", 240.0), UNO_TABLE_BYTES),
        ("figure-eight 0.2 m/s 300 s", profile_of("figure-eight", 300.0), UNO_TABLE_BYTES),
        ("figure-eight 0.2 m/s 600 s", profile_of("figure-eight", 600.0), UNO_TABLE_BYTES),
        ("examples/waypoints.yaml", profile_of("waypoints"), 60),
    ]
    worst = 0.0
    for label, profile, capacity in cases:
        seconds, said = answer(profile, capacity)
        worst = max(worst, seconds)
        print(f"{label:<28} --capacity {capacity:4d}: {seconds:5.1f} s  {said[:110]}")
    verdict = "yes" if worst <= LIMIT_S else "NO"
    print(f"slowest answer {worst:.1f} s (requirement <= {LIMIT_S:g} s: {verdict})")


if __name__ == "__main__":
    main()
