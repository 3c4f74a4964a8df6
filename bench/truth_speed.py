"""Simulated seconds per wall second of both emulators, on the ideal plant and on MuJoCo.

    .venv/bin/python bench/truth_speed.py [--mission M.yaml] [--target python|avr|both]

Uploads and runs the mission on each target twice: on the ideal plant (a `physics: ideal` world
with the mission's robot) and on the nominal MuJoCo world, writing truth both times, and prints
the run's simulated length, the wall time of the run alone (upload excluded) and their ratio.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# Upload `mission` and time `uktool run` on `url`: (simulated s of the run, wall s of the run).
def timed_run(url: str, mission: Path, log: Path) -> tuple[float, float]:
    from uktool.device.run import run_header, run_table
    from uktool.device.session import Device
    from uktool.device.upload import apply_params, prepare_table

    prepared = prepare_table(mission)
    with Device.open(url) as dev:
        apply_params(dev, prepared.device_params)
        up = dev.upload(prepared.data)
        t0 = time.perf_counter()
        outcome = run_table(dev, run_header(dev, up.crc32, prepared, str(mission)), None)
        wall = time.perf_counter() - t0
    return outcome.rows * 0.01, wall


# A world file for `physics` on `mission`'s robot.
def world(tmp: Path, physics: str, mission: Path) -> Path:
    path = tmp / f"{physics}.yaml"
    path.write_text(f"physics: {physics}\nmission: {mission.resolve()}\n")
    return path


# The Python emulator's figures: [(physics, simulated s, wall s)].
def python_figures(tmp: Path, mission: Path) -> list[tuple[str, float, float]]:
    out = []
    for physics in ("ideal", "mujoco"):
        w = world(tmp, physics, mission)
        url = f"emu://b{physics}?realtime=0&state={tmp}/{physics}.json&world={w}&truth={tmp}/t.csv"
        out.append((physics, *timed_run(url, mission, tmp / "run.csv")))
    return out


# The simavr robot's figures: [(physics, simulated s, wall s)].
def avr_figures(tmp: Path, mission: Path) -> list[tuple[str, float, float]]:
    from uktool.sim import avr

    avr.build()
    elf = avr.default_firmware()
    if elf is None:
        raise SystemExit("truth_speed: no firmware ELF (make -C firmware uno)")
    out = []
    for physics in ("ideal", "mujoco"):
        robot = avr.AvrRobot(
            elf,
            eeprom_path=tmp / f"{physics}.eeprom",
            world=world(tmp, physics, mission),
            world_truth_path=tmp / f"truth-{physics}.csv",
        )
        with robot:
            out.append((physics, *timed_run(robot.url, mission, tmp / "run.csv")))
    return out


# Parse the command line.
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", type=Path, default=ROOT / "examples" / "circle.yaml")
    parser.add_argument("--target", choices=("python", "avr", "both"), default="both")
    return parser.parse_args(argv)


# Print the figures of the chosen targets.
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        rows: list[tuple[str, str, float, float]] = []
        if args.target in ("python", "both"):
            rows += [("python", *r) for r in python_figures(tmp, args.mission)]
        if args.target in ("avr", "both"):
            rows += [("avr", *r) for r in avr_figures(tmp, args.mission)]
    print(f"mission: {args.mission}")
    for target, physics, sim_s, wall_s in rows:
        print(
            f"{target:7s} {physics:7s} {sim_s:7.2f} s simulated in {wall_s:6.2f} s wall: "
            f"{sim_s / wall_s:6.1f}x real time"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
