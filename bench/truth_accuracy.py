"""The truth world's accuracy figures, in full, on both emulated robots.

    .venv/bin/python bench/truth_accuracy.py [--target python|avr|both]

For each target: the circle and the two-lap figure-eight flown on their nominal MuJoCo world and
on the ideal plant (true paths apart, laps apart: required ≤ 1.5 mm and ≤ 0.05 %), the circle with
the motors ±20 % apart (true lap ≤ 0.5 %, true path ≤ 12 mm), the circle with the right wheel 2 %
large (true lap ≥ 3 % off while odometry says < 0.5 %), and the same world flown twice (identical
truth files). The tests fly shorter versions of these; this prints the requirement's figures.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CIRCLE = ROOT / "examples" / "circle.yaml"
EIGHT = ROOT / "examples" / "figure-eight.yaml"
WORLDS = ROOT / "examples" / "worlds"


# Nominal MuJoCo world against the ideal plant on `mission`: one printed line.
def nominal_vs_ideal(target: str, mission: Path, tmp: Path) -> str:
    from uktool.trial.flights import fly_world, gate_time_s, path_difference_m, world_file

    mj = fly_world(target, world_file(tmp, "m", "mujoco", mission), mission, tmp, "m")
    ideal = fly_world(target, world_file(tmp, "i", "ideal", mission), mission, tmp, "i")
    lap_s = ideal.truth[-1].t_s / 2 if mission == EIGHT else ideal.truth[-1].t_s
    lap_mj, lap_ideal = (gate_time_s(f.truth, 0.6 * lap_s) for f in (mj, ideal))
    lap = "no lap"
    if lap_mj is not None and lap_ideal is not None:
        pct = 100 * (lap_mj - lap_ideal) / lap_ideal
        lap = f"lap {lap_mj:.4f} vs {lap_ideal:.4f} s ({pct:+.4f} %)"
    a, b = mj.truth[-1], ideal.truth[-1]
    return (
        f"{target:6} {mission.stem:13} nominal MuJoCo vs ideal: path "
        f"{1e3 * path_difference_m(mj.truth, ideal.truth):.3f} mm apart, {lap}, final poses "
        f"{1e3 * math.hypot(a.x_m - b.x_m, a.y_m - b.y_m):.3f} mm apart"
    )


# The circle on a world of examples/worlds: the report's true and odometry figures, one line.
def on_world(target: str, name: str, tmp: Path) -> str:
    from uktool.trial.flights import fly_world, report_numbers

    flight = fly_world(target, WORLDS / f"{name}.yaml", CIRCLE, tmp, name)
    numbers = report_numbers(flight, CIRCLE)
    truth, lap = numbers["truth"], numbers["laps"][0]
    return (
        f"{target:6} circle on {name:16}: true lap {truth['lap_time_error_pct']:+.3f} %, true "
        f"path max {1e3 * truth['path_error_max_m']:.2f} mm; odometry lap "
        f"{lap['lap_time_error_pct']:+.3f} %"
    )


# The nominal circle flown until two flights match (simavr: the host's timing can move the tick
# the run starts in, and that is another run): whether the truth files are identical.
def repeat(target: str, tmp: Path) -> str:
    from uktool.trial.flights import fly_world

    world = WORLDS / "nominal-circle.yaml"
    first = fly_world(target, world, CIRCLE, tmp, "r0")
    for n in range(1, 5):
        other = fly_world(target, world, CIRCLE, tmp, f"r{n}")
        if other.truth_path.read_bytes() == first.truth_path.read_bytes():
            return (
                f"{target:6} circle flown {n + 1} times on one world: flights 0 and {n} identical"
            )
    return f"{target:6} circle flown 5 times on one world: no flight's truth equals the first's"


# Parse the command line.
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", choices=("python", "avr", "both"), default="both")
    return parser.parse_args(argv)


# Print every figure for the chosen targets.
def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(ROOT / "host"))
    args = parse_args(argv)
    targets = ("python", "avr") if args.target == "both" else (args.target,)
    for target in targets:
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d)
            for mission in (CIRCLE, EIGHT):
                print(nominal_vs_ideal(target, mission, tmp), flush=True)
            for name in ("gains-20", "right-wheel-2pct"):
                print(on_world(target, name, tmp), flush=True)
            print(repeat(target, tmp), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
