"""Trajectory-table figures: sizes against the requirements, compression ratio, accuracy, speed.

Run: .venv/bin/python bench/compile_bench.py   (prints figures; no pass/fail)
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from uktool.mission.load import load_mission
from uktool.planning.planner import plan
from uktool.trajectory import synthetic
from uktool.trajectory.compiler import CompileOptions, compile_profile

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RAW_BYTES_PER_TICK = 8  # two 32-bit rates per 100 Hz tick
UNO_SLOT_BYTES = 450  # the low end of one EEPROM slot's capacity on an ATmega328P


# Compile a profile and time it (median of `repeat` runs).
def timed(profile, options: CompileOptions, repeat: int = 3):
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = compile_profile(profile, options)
        times.append(time.perf_counter() - t0)
    return result, statistics.median(times)


# One line of figures for a compiled table.
def line(name: str, result, seconds: float) -> str:
    travel = max(result.travel_error_counts.values())
    ends = max(result.segment_end_travel_error_counts.values())
    segments = len(result.table.left) + len(result.table.right)
    return (
        f"{name:<34} {result.size_bytes:5d} B {segments:4d} seg  rate err "
        f"{result.max_rate_error_mmps:6.4f} mm/s  travel err {travel:5.3f}"
        f" counts (ends {ends:5.3f})  {seconds * 1000:6.0f} ms"
    )


# Print every figure the requirements name.
def main() -> None:
    plans = {p.stem: plan(load_mission(p)) for p in sorted(EXAMPLES.glob("*.yaml"))}
    print("every example at its mission's tolerance (1 mm/s), 100 Hz:")
    for name, prof in plans.items():
        result, seconds = timed(prof, CompileOptions(), repeat=1)
        print("  " + line(name, result, seconds))

    circle, _ = timed(plans["circle"], CompileOptions(), repeat=1)
    print(f"\ncircle.yaml: {circle.size_bytes} bytes (requirement <= 64)")

    eight = plans["figure-eight"]
    result, seconds = timed(eight, CompileOptions())
    raw = round(eight.duration_s * 100) * RAW_BYTES_PER_TICK
    print(
        f"figure-eight.yaml, {eight.duration_s:.0f} s at 1 mm/s: {result.size_bytes} bytes "
        f"(requirement <= 1024), raw 100 Hz table {raw} bytes: "
        f"ratio {raw / result.size_bytes:.0f}x, compile {seconds * 1000:.0f} ms (median of 3)"
    )
    fits = "fits" if result.size_bytes <= UNO_SLOT_BYTES else "does not fit"
    print(
        f"  {fits} one Uno EEPROM slot (~{UNO_SLOT_BYTES}-480 bytes) with travel <= 1 count "
        f"at every tick"
    )
    for window in (2.0, 3.0, 5.0):
        r, s = timed(eight, CompileOptions(travel_window_counts=window), repeat=1)
        print(f"  --travel-window {window:g}: " + line("", r, s).strip())
    for tol in (0.5, 2.0, 4.0):
        r, s = timed(eight, CompileOptions(tolerance_mps=tol / 1000), repeat=1)
        print(f"  --tolerance-mm-s {tol:g}: " + line("", r, s).strip())

    flat = synthetic.figure_eight(60.0, lap_s=30.0, size_m=1.0)
    r, s = timed(flat, CompileOptions())
    print("\nsynthetic 60 s Gerono figure-eight by flatness (v ± ω·l/2, 1 m, 2 laps):")
    print("  " + line("1 mm/s", r, s))


if __name__ == "__main__":
    main()
