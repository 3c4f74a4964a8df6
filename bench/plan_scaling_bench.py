"""Planning that scales (issue 19, item 3): plan time and peak memory of long and large missions.

    figure-eight 3,000 s   examples/figure-eight.yaml at 0.2 m/s for 3,000 s: plan alone, then
                           plan + compile with today's compiler (requirement: <= 15 s, <= 200 MB)
    1,000 waypoints        a closed 1,000-point loop (radius 3 m) planned (requirement: <= 5 s)
    20-point spline        a closed 20-point loop for 1,200 s (it failed at t = 796 s before)

Each figure runs in its own process so that its peak resident memory (ru_maxrss) is its own.
Figures on this shared 2-core machine (load 1-10; before = main at 6a3f2ae, same conditions):
figure-eight plan 53 s, 227-231 MB (before 59 s, 839 MB); plan + compile 75 s, 247 MB;
1,000 waypoints 2.9-5.2 s (before 33 s); 20-point spline 1,200 s planned in 58 s (before 378 s).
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
    from uktool.planning.planner import plan
    from uktool.trajectory.compiler import CompileOptions, compile_profile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}.yaml"
        path.write_text(yaml.safe_dump(mission_data(name)), encoding="utf-8")
        mission = load_mission(path)
        start = time.perf_counter()
        profile = plan(mission)
        planned = time.perf_counter() - start
        line = f"{name}: {profile.duration_s:.0f} s mission, {len(profile.t)} samples"
        line += f", plan {planned:.1f} s"
        if name in ("figure-eight-compile", "figure-eight-300"):
            result = compile_profile(profile, CompileOptions(source=path.name))
            total = time.perf_counter() - start
            line += f", compile {total - planned:.1f} s, plan + compile {total:.1f} s"
            line += f" ({len(result.data)} B table)"
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    workers_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    line += f", peak {peak_mb:.0f} MB"
    if workers_mb:
        line += f" (largest worker {workers_mb:.0f} MB)"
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
