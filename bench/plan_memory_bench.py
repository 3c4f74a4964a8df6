"""Memory of planning and compiling against the mission's length (issue 19, item 3).

    .venv/bin/python bench/plan_memory_bench.py [--durations 300 1000 3000 3600] [--only STAGE]

examples/figure-eight.yaml at 0.2 m/s for each duration, each figure in its own process (so that
its peak resident memory, ru_maxrss, is its own):

    plan     what `uktool plan MISSION -o CSV` does: the summary and the CSV as the plan is
             computed (planner.plan_summary)
    compile  what `uktool compile MISSION` does: the plan streamed into the compiler

It prints each run's peak (and its largest forked worker's: the cruise's second half, the
compiler's fits) and the growth per 1,000 s of mission between the shortest and the longest run.
The whole Profile (`planner.plan`), what both held before, is printed for comparison.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("plan", "compile", "whole")


# The mission data: the figure-eight example at 0.2 m/s for `duration` seconds.
def mission_data(duration: float) -> dict:
    data = yaml.safe_load((ROOT / "examples/figure-eight.yaml").read_text(encoding="utf-8"))
    data.pop("laps")
    data["duration"] = duration
    data["speed"]["speed"] = 0.2
    return data


# Run one stage on one duration in this process; print "stage duration seconds peak worker".
def run_one(stage: str, duration: float) -> None:
    from uktool.mission.load import load_mission
    from uktool.planning import planner

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mission.yaml"
        path.write_text(yaml.safe_dump(mission_data(duration)), encoding="utf-8")
        mission = load_mission(path)
        start = time.perf_counter()
        detail = ""
        if stage == "plan":
            csv = Path(tmp) / "profile.csv"
            planner.plan_summary(mission, csv)
            detail = f"{csv.stat().st_size / 1e6:.0f} MB CSV"
        elif stage == "whole":
            profile = planner.plan(mission)
            detail = f"{len(profile.t)} samples held"
        else:
            from uktool.trajectory.compiler import CompileOptions, compile_travel
            from uktool.trajectory.travel import planned_travel

            options = CompileOptions(source=path.name)
            travel = planned_travel(planner.PlanStream(mission), options.period_us * 1e-6)
            result = compile_travel(travel, options)
            detail = f"{result.size_bytes} B table"
        took = time.perf_counter() - start
    me = resource.getrusage(resource.RUSAGE_SELF)
    workers = resource.getrusage(resource.RUSAGE_CHILDREN)
    peaks = f"{me.ru_maxrss / 1024:.0f} {workers.ru_maxrss / 1024:.0f}"
    print(f"{stage} {duration:g} {took:.1f} {peaks} {detail}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[300, 1000, 3000, 3600])
    parser.add_argument("--only", choices=STAGES)
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        run_one(args.child[0], float(args.child[1]))
        return
    for stage in [args.only] if args.only else list(STAGES):
        peaks = []
        for duration in args.durations:
            out = subprocess.run(
                [sys.executable, __file__, "--child", stage, str(duration)],
                check=True,
                capture_output=True,
                text=True,
            ).stdout.split()
            took, peak, worker = float(out[2]), float(out[3]), float(out[4])
            peaks.append((duration, peak))
            print(
                f"{stage:8s} {duration:6.0f} s mission: {took:5.1f} s, peak {peak:4.0f} MB "
                f"(largest worker {worker:4.0f} MB), {' '.join(out[5:])}",
                flush=True,
            )
        (d0, p0), (d1, p1) = peaks[0], peaks[-1]
        if d1 > d0:
            print(
                f"{stage:8s} growth: {(p1 - p0) / (d1 - d0) * 1000:.1f} MB per 1,000 s of mission"
            )


if __name__ == "__main__":
    main()
