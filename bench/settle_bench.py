"""Issue 19, item 1 figures: cruises that settle, the examples' sizes, the capacity search, and
the seconds of figure-eight an Uno holds.

    trapezoid circle and line, 180 s and 3,600 s        requirement: <= 100 B each
    examples/figure-eight.yaml, examples/waypoints.yaml  before (the greedy, format 2): 514 B, 200 B
    --capacity 450 on examples/figure-eight.yaml         the settings the search names, and its time
    figure-eight at 0.2 m/s on an Uno (846 B)            requirement: >= 150 s

Run: .venv/bin/python bench/settle_bench.py   (prints figures; no pass/fail; ~2 minutes)
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from uktool.errors import InputError
from uktool.mission.load import load_mission
from uktool.planning.planner import plan
from uktool.trajectory import synthetic
from uktool.trajectory.compiler import UNO_TABLE_BYTES, CompileOptions, compile_profile

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BEFORE_BYTES = {"figure-eight": 514, "waypoints": 200}  # main before this change (measured)


# Surface speed of a trapezoid: 1 s ramps to `top_mps`, at rest again at `duration_s`.
def trapezoid(duration_s: float, top_mps: float):
    def law(t: np.ndarray) -> np.ndarray:
        return np.clip(np.minimum(t, duration_s - t), 0.0, 1.0) * top_mps

    return law


# Compile and time one profile; a one-line figure.
def figure(name: str, profile, options: CompileOptions | None = None) -> str:
    start = time.perf_counter()
    try:
        result = compile_profile(profile, options or CompileOptions())
    except InputError as exc:
        return f"{name:<40} refused in {time.perf_counter() - start:5.2f} s: {exc}"
    seconds = time.perf_counter() - start
    segments = len(result.table.left) + len(result.table.right)
    travel = max(result.travel_error_counts.values())
    return (
        f"{name:<40} {result.size_bytes:5d} B {segments:4d} seg  travel err {travel:5.3f} counts"
        f"  compile {seconds:6.2f} s"
    )


# Trapezoid circles (inner wheel at 0.6 of the outer's 0.2 m/s) and lines of 180 s and 3,600 s,
# sampled at 100 Hz, each with its label (bench/format_bench.py measures the same).
def cruise_profiles():
    for duration_s in (180.0, 3600.0):
        for name, inner in (("circle", 0.6), ("line", 1.0)):
            prof = synthetic.profile_from_speeds(
                trapezoid(duration_s, 0.2 * inner),
                trapezoid(duration_s, 0.2),
                duration_s,
                sample_hz=100,
            )
            yield f"{name} {duration_s:.0f} s", prof


# The cruises' figures.
def cruises() -> None:
    print("trapezoid cruises at 1 mm/s, 100 Hz (requirement <= 100 B; before: 482 B at 180 s):")
    for label, prof in cruise_profiles():
        print("  " + figure(label, prof))


# The examples at their missions' tolerance, before and after.
def examples() -> None:
    print("examples (targets <= 380 B and <= 150 B; bench/format_bench.py compares v2 and v3):")
    for name, before in BEFORE_BYTES.items():
        prof = plan(load_mission(EXAMPLES / f"{name}.yaml"))
        print(f"  {figure(name, prof)}  (before {before} B)")


# `--capacity 450` on the figure-eight: what the search names and how long it takes.
def capacity_search() -> None:
    prof = plan(load_mission(EXAMPLES / "figure-eight.yaml"))
    start = time.perf_counter()
    try:
        compile_profile(prof, CompileOptions(capacity_bytes=450))
        said = "fits"
    except InputError as exc:
        said = str(exc).split("; ", 1)[1]
    print(f"capacity 450, figure-eight: {time.perf_counter() - start:.2f} s: {said}")


# The longest figure-eight at a constant 0.2 m/s whose table fits an Uno (10 s steps).
def uno_seconds() -> None:
    m = load_mission(EXAMPLES / "figure-eight.yaml")
    speed = replace(m.speed, law="constant", speed_mps=0.2)
    fits = 0.0
    for duration_s in np.arange(30.0, 301.0, 10.0):
        mission = replace(m, speed=speed, duration_s=float(duration_s), laps=None)
        try:
            options = CompileOptions(capacity_bytes=UNO_TABLE_BYTES)
            size = compile_profile(plan(mission), options).size_bytes
        except InputError:
            break
        fits = float(duration_s)
        last = size
    print(f"figure-eight at 0.2 m/s on an Uno ({UNO_TABLE_BYTES} B): {fits:.0f} s ({last} B)")


def main() -> None:
    cruises()
    examples()
    capacity_search()
    uno_seconds()


if __name__ == "__main__":
    main()
