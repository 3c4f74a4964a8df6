"""World files: what they may say, and the one-line error for what they may not."""

from __future__ import annotations

import subprocess
import sys

import pytest

from uktool.errors import InputError
from uktool.world.mjcf import motors
from uktool.world.model import Nominal, load_world

NOMINAL = Nominal(0.0325, 0.2, 1440, 23.08, 0.05, 0.05, 0.3)


# A world file with `text` in `tmp_path`.
def world(tmp_path, text: str):
    path = tmp_path / "w.yaml"
    path.write_text(text)
    return path


def test_a_world_overrides_only_what_it_names(tmp_path):
    w = load_world(
        world(
            tmp_path,
            "physics: mujoco\nwheel_radius: {left: 0.0325, right: 0.03315}\n"
            "motor_gain: 1.2\ntrack_width: 0.21\nencoder_polarity: {left: 1, right: -1}\n",
        ),
        NOMINAL,
    )
    assert w.wheel_radius_m == (0.0325, 0.03315) and w.track_width_m == 0.21
    assert w.motor_gain == (1.2, 1.2) and w.encoder_polarity == (1, -1)
    assert w.time_constant_s == (0.05, 0.05) and w.counts_per_rev == 1440


def test_the_motor_constants_give_the_nominal_lag_and_speed(tmp_path):
    w = load_world(
        world(tmp_path, "physics: mujoco\nmotor_gain: {left: 1.2, right: 0.8}\n"), NOMINAL
    )
    left, right = motors(w)
    inertia = w.wheel_inertia_kgm2 + 0.5 * w.mass_kg * 0.0325**2
    assert inertia / left.damping_nms == pytest.approx(0.05)  # tau = J / B
    assert left.gear_nm_per_duty / left.damping_nms == pytest.approx(1.2 * 23.08)  # K = G / B
    assert right.gear_nm_per_duty / right.damping_nms == pytest.approx(0.8 * 23.08)
    assert left.frictionloss_nm / left.damping_nms == pytest.approx(0.3)


def test_random_patches_follow_the_seed(tmp_path):
    patches = "random_patches: {{count: 3, size: 0.1, friction: 0.1, area: 1}}"
    text = "physics: mujoco\nseed: {}\n" + patches + "\n"
    a = load_world(world(tmp_path, text.format(5)), NOMINAL).patches
    b = load_world(world(tmp_path, text.format(5)), NOMINAL).patches
    c = load_world(world(tmp_path, text.format(6)), NOMINAL).patches
    assert a == b and a != c and len(a) == 3


@pytest.mark.parametrize(
    ("text", "field", "problem"),
    [
        ("physics: mujoko\n", "physics", "must be mujoco or ideal, got 'mujoko'"),
        ("physics: mujoco\nwheel_radus: 0.03\n", "wheel_radus", "unknown key"),
        ("physics: mujoco\nwheel_radius: {left: 0.03, right: -1}\n", "wheel_radius.right", "-1"),
        ("physics: mujoco\nmotor_gain: fast\n", "motor_gain.left", "must be a number"),
        ("physics: mujoco\nencoder_polarity: 2\n", "encoder_polarity.left", "must be 1 or -1"),
        ("physics: ideal\nwheel_radius: {left: 0.03, right: 0.031}\n", "wheel_radius", "one value"),
        ("physics: mujoco\ntimestep: 0.002\n", "contact_timeconst", "twice the timestep"),
        ("physics: mujoco\npatches: [{x: [1, 0], y: [0, 1], friction: 0.1}]\n", "patches[0]", "x0"),
        ("[1, 2]\n", "file", "mapping"),
    ],
)
def test_a_bad_world_names_the_file_the_field_and_the_value(tmp_path, text, field, problem):
    path = world(tmp_path, text)
    with pytest.raises(InputError) as exc:
        load_world(path, NOMINAL)
    assert exc.value.field == field and problem in exc.value.problem


def test_a_bad_world_stops_the_emulator_with_one_line(tmp_path):
    path = world(tmp_path, "physics: mujoco\nwheel_radius: {left: 0.03, right: -1}\n")
    url = f"emu://bad?realtime=0&state={tmp_path}/s.json&world={path}"
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", "status", "--port", url],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"uktool: {path}: wheel_radius.right: must be in [0.005, 0.5], got -1"
    ]
