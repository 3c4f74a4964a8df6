"""Planning that scales (issue 19, item 3): plan time and peak memory of long and large missions.

    figure-eight 3,000 s   examples/figure-eight.yaml at 0.2 m/s for 3,000 s: plan alone, then
                           plan + compile (requirement: <= 15 s, <= 200 MB on 2 cores)
    figure-eight 300 s     the same for 300 s, plan + compile
    1,000 waypoints        a closed 1,000-point loop (radius 3 m) planned (requirement: <= 5 s)
    20-point spline        a closed 20-point loop for 1,200 s (it failed at t = 796 s before)

Each figure runs in its own process so that its peak resident memory (ru_maxrss) is its own;
"cpu" is the process's and its workers' CPU time (user + system), "largest worker" the largest
resident size of a forked worker (most of it pages shared with the process that forked it).
Figures on this shared 2-core machine, wall times under a load of 4-9 from other work (so the two
cores were never free and the workers could not run at once), before = main at 2fc23d5 run right
after, same conditions:

    case                        before (main)                  after
    figure-eight 3,000 s plan   120.8 s, cpu 45.0 s, 233 MB    20.8 s, cpu 12.5 s, 143 MB
      plan + compile            141.7 s, cpu 68.4 s, 249 MB    120.4 s, cpu 37.7 s, 189 MB
      (compile alone)           61.8 s                         84.0 s
    figure-eight 300 s plan     10.3 s                         6.4 s
      plan + compile            25.7 s, cpu 12.6 s, 92 MB      31.4 s, cpu 8.8 s, 60 MB
    1,000 waypoints             5.3 s, cpu 3.8 s, 76 MB        8.9 s, cpu 2.4 s, 60 MB
    20-point spline 1,200 s     39.6 s, cpu 21.2 s, 131 MB     40.4 s, cpu 9.5 s, 88 MB

An earlier pair of runs (load 4-5, no cpu figures), before / after: 3,000 s plan 111.5 / 30.5 s,
plan + compile 142.9 / 98.8 s (compile 47.8 / 58.0 s), 300 s plan + compile 17.6 / 15.9 s (plan
7.9 / 2.0 s), 1,000 waypoints 5.3 / 3.6 s, spline 32.8 / 22.7 s. Under such a load the wall times
follow the other work more than the code: the cpu figures are the comparison.
At a load near 1 (main, 19:12): figure-eight plan 61.0 s, plan + compile 74.2 s (plan 49.9 s,
compile 24.3 s), 1,000 waypoints 3.3 s, spline 21.5 s. The compile's CPU time is mostly the
greedy fits of four payload scales (~16 s at 3,000 s, in 2 workers) and the two beam searches
(~7 s, which give up after their 3,000 expansions on a 300 s or longer mission: 4.6 s of the
300 s mission's 8.8 s).
Quiet machine (load < 1), after the compiler's long-run probe (scales chosen on the first
12,000 ticks, each wheel fitted in its own worker): figure-eight 3,000 s plan 6.5 s, compile
3.4 s, plan + compile 9.9 s, cpu 17.0 s, peak 178 MB (requirement met); 1,000 waypoints 1.5 s.
With the plan streamed into the compiler (what `uktool compile` does since: planner.PlanStream,
trajectory.travel.planned_travel; the fit reads its candidates in blocks of at most 16,384
ticks), quiet machine: figure-eight 3,000 s plan + compile 9.6 s, cpu 14.8 s, peak 59 MB
(largest worker 77 MB); 1,000 waypoints 1.4 s.
Run: .venv/bin/python bench/plan_scaling_bench.py [--only NAME]   (prints figures; no pass/fail)
"""

from __future__ import annotations

import argparse
import copy
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
CASES = (
    "figure-eight-plan",
    "figure-eight-compile",
    "figure-eight-300",
    "waypoints-1000",
    "spline-20",
)


# The mission data of one case.
def mission_data(name: str) -> dict:
    if name.startswith("figure-eight"):
        data = yaml.safe_load((ROOT / "examples/figure-eight.yaml").read_text(encoding="utf-8"))
        data.pop("laps")
        data["duration"] = 300.0 if name == "figure-eight-300" else 3000.0
        data["speed"]["speed"] = 0.2
        return data
    base = yaml.safe_load((ROOT / "examples/diff-circle.yaml").read_text(encoding="utf-8"))
    data = copy.deepcopy(base)
    if name == "waypoints-1000":
        pts = [
            [3 * math.cos(2 * math.pi * i / 1000), 3 * math.sin(2 * math.pi * i / 1000)]
            for i in range(1000)
        ]
        data["laps"] = 1
    else:  # a wavy 20-point loop, about 6.5 m round
        pts = [
            [
                (1 + 0.15 * math.cos(3 * a)) * math.cos(a),
                (1 + 0.15 * math.cos(3 * a)) * math.sin(a),
            ]
            for a in (2 * math.pi * i / 20 for i in range(20))
        ]
        data.pop("laps")
        data["duration"] = 1200.0
    data["path"] = {"kind": "waypoints", "closed": True, "points": pts}
    return data


# Run one case in this process and print its figures.
def run_one(name: str) -> None:
    from uktool.mission.load import load_mission
    from uktool.planning.planner import PlanStream, plan
    from uktool.trajectory.compiler import CompileOptions, compile_travel
    from uktool.trajectory.travel import planned_travel

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}.yaml"
        path.write_text(yaml.safe_dump(mission_data(name)), encoding="utf-8")
        mission = load_mission(path)
        start = time.perf_counter()
        if name in ("figure-eight-compile", "figure-eight-300"):  # as `uktool compile` does
            options = CompileOptions(source=path.name)
            stream = PlanStream(mission)
            travel = planned_travel(stream, options.period_us * 1e-6)
            planned = time.perf_counter() - start
            result = compile_travel(travel, options)
            total = time.perf_counter() - start
            line = f"{name}: {travel.duration_s:.0f} s mission, {stream.samples} samples streamed"
            line += f", plan {planned:.1f} s, compile {total - planned:.1f} s"
            line += f", plan + compile {total:.1f} s ({len(result.data)} B table)"
        else:
            profile = plan(mission)
            planned = time.perf_counter() - start
            line = f"{name}: {profile.duration_s:.0f} s mission, {len(profile.t)} samples"
            line += f", plan {planned:.1f} s"
    me, workers = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    cpu = me.ru_utime + me.ru_stime + workers.ru_utime + workers.ru_stime
    line += f", cpu {cpu:.1f} s, peak {me.ru_maxrss / 1024:.0f} MB"
    if workers.ru_maxrss:  # a forked worker's resident size counts the pages it shares
        line += f" (largest worker {workers.ru_maxrss / 1024:.0f} MB)"
    print(line, flush=True)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--only", choices=CASES)
    parser.add_argument("--child", choices=CASES, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        run_one(args.child)
        return
    for name in [args.only] if args.only else CASES:
        subprocess.run([sys.executable, __file__, "--child", name], check=False)


if __name__ == "__main__":
    main()
