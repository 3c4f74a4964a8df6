"""AvrRobot on a world file: the uk_sim options it asks for (no simavr needed). `physics: mujoco`
writes the world's MJCF beside the stats file and passes --mjcf; `physics: ideal` gives the ideal
plant the world's geometry and motors; a truth path becomes --world-truth."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from tests.conftest import ROOT
from uktool.errors import InputError
from uktool.sim.avr import AvrRobot
from uktool.sim.body import ideal_params, nominal_of
from uktool.sim.plant import PlantParams
from uktool.world.model import load_world
from uktool.world.physics import world_xml

CIRCLE = ROOT / "examples" / "circle.yaml"


# A world file in tmp_path with these lines.
def world_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "world.yaml"
    path.write_text(text)
    return path


# The value after `option` in a command line.
def value(args: list[str], option: str) -> str:
    return args[args.index(option) + 1]


def test_a_mujoco_world_writes_its_mjcf_and_passes_it(tmp_path):
    world = world_file(tmp_path, f"physics: mujoco\nmission: {CIRCLE}\nmotor_gain: 1.1\n")
    robot = AvrRobot(Path("fw.elf"), world=world, world_truth_path=tmp_path / "truth.csv")
    args = robot.command()
    mjcf = Path(value(args, "--mjcf"))
    assert mjcf.parent == robot.stats_path.parent
    assert mjcf.read_text() == world_xml(load_world(world, nominal_of(PlantParams())))
    assert value(args, "--world-truth") == str(tmp_path / "truth.csv")


def test_an_ideal_world_gives_the_ideal_plant_its_geometry(tmp_path):
    world = world_file(
        tmp_path, f"physics: ideal\nmission: {CIRCLE}\nmotor_gain: {{left: 1.2, right: 0.8}}\n"
    )
    plant = PlantParams(gain_radps_per_duty=20.0)
    args = AvrRobot(Path("fw.elf"), plant=plant, world=world).command()
    want = ideal_params(plant, load_world(world, nominal_of(plant))).harness_args()
    assert args[2 : 2 + len(want)] == want
    assert value(args, "--wheel-radius") == "0.0325"  # the mission's robot, not the plant's 0.033
    assert float(value(args, "--mismatch-left")) == pytest.approx(0.2)
    assert "--mjcf" not in args and "--world-truth" not in args


def test_a_blocked_wheel_needs_the_ideal_plant(tmp_path):
    world = world_file(tmp_path, "physics: mujoco\n")
    plant = replace(PlantParams(), block_at_s=(1.0, None))
    with pytest.raises(InputError, match="block needs the ideal plant"):
        AvrRobot(Path("fw.elf"), plant=plant, world=world).command()
