"""Missions flown on a world in tests: uktool.trial.flights, with the simavr robot skipped where
it cannot run (a missing toolchain or a harness built without MuJoCo)."""

from __future__ import annotations

from pathlib import Path

import pytest

from uktool.trial import flights
from uktool.trial.flights import (  # noqa: F401  (re-exported for the tests)
    fly,
    gate_time_s,
    path_difference_m,
    world_file,
)
from uktool.world.truth import TruthRow

ROOT = Path(__file__).resolve().parents[2]


# Fly `mission` on a robot of `target` on `world` (flights.fly_world; skipped when simavr cannot):
# the truth rows of its run and the run log; the truth CSV is workdir/truth-NAME.csv.
def fly_world(
    target: str, world: Path, mission: Path, workdir: Path, name: str
) -> tuple[list[TruthRow], Path]:
    if target == "avr":
        why = flights.avr_unavailable()
        if why:
            pytest.skip(f"avr target: {why}")
    flight = flights.fly_world(target, world, mission, workdir, name)
    return flight.truth, flight.log


# Fly `mission` on a Python robot on `world` (fly_world).
def fly_python(world: Path, mission: Path, workdir: Path, name: str) -> tuple[list[TruthRow], Path]:
    return fly_world("python", world, mission, workdir, name)
