"""`uktool calibrate odometry` through the command line with a person's typed answers (scripted
stdin), and its refusals: a typo is asked again, metres typed as millimetres and a measurements
file with a run missing are refused with one line, exit 2, and the robot file is left as it was.

The robot is the Python emulator's ideal plant (it drives the runs); the typed ends are those a
robot with the right wheel 2 % large reaches (the exact kinematics of the runs), to 0.1 mm."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from uktool.calibrate import odometry as od
from uktool.calibrate import umbmark as um
from uktool.calibrate.umbmark import Geometry
from uktool.trial.odometry import write_missions

SIDE, STRAIGHT = 0.5, 0.5
NOMINAL = Geometry(0.0325, 0.0325, 0.2)
TRUE = Geometry(0.0325, 0.0325 * 1.02, 0.2)


# Run uktool with `stdin`; (exit status, stdout, stderr).
def uktool_with_input(stdin: str, *args: str) -> tuple[int, str, str]:
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", *args],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    return proc.returncode, proc.stdout, proc.stderr


# What a person types for a run's end: x and y in mm to 0.1 mm.
def typed_end(name: str) -> str:
    kind = od.kind_of(name)
    if kind == "straight":
        end = um.simulate_straight(STRAIGHT, NOMINAL, TRUE)
    else:
        end = um.simulate_square(SIDE, kind, NOMINAL, TRUE)
    return f"{1000 * end.x_m:.1f} {1000 * end.y_m:.1f}"


@pytest.fixture
def setup(tmp_path):
    m = write_missions(tmp_path)
    state = tmp_path / "emu.json"
    port = f"emu://odo?realtime=0&state={state}"
    args = ["calibrate", "odometry", str(m.circle), "--port", port, "--out", str(m.robot)]
    args += ["--side", str(SIDE), "--straight", str(STRAIGHT), "--runs", "1"]
    return m, state, args


def test_typed_ends_give_the_effective_geometry(setup):
    m, _state, args = setup
    names = od.Plan(SIDE, 1, STRAIGHT, NOMINAL).names()
    # Enter when the robot is placed; a typo first for the first run (asked again)
    answers = ["", "12,5 mm", typed_end(names[0])] + [
        line for n in names[1:] for line in ("", typed_end(n))
    ]
    code, out, err = uktool_with_input("\n".join(answers) + "\n", *args)
    assert code == 0, err
    assert "not a number: 'mm'" in err  # the typo's message, then the question again
    robot = yaml.safe_load(m.robot.read_text())["robot"]
    ratio = robot["wheel_radius"]["right"] / robot["wheel_radius"]["left"]
    # 0.1 mm rounding of ends some 100 mm off moves the ratio by about 1e-4
    assert ratio == pytest.approx(1.02, abs=5e-4)
    assert robot["track_width"] == pytest.approx(0.2, rel=2e-3)
    assert robot["counts_per_rev"] == 1440  # what the file held is kept
    assert "effective geometry written to" in out
    assert "UMBmark: alpha" in out and "before" in out and "after (predicted)" in out


def test_metres_typed_as_millimetres_write_nothing(setup):
    m, _state, args = setup
    before = m.robot.read_bytes()
    names = od.Plan(SIDE, 1, STRAIGHT, NOMINAL).names()
    in_metres = []
    for n in names:
        x, y = (float(v) / 1000 for v in typed_end(n).split())
        in_metres += ["", f"{x:.4f} {y:.4f}"]
    code, _out, err = uktool_with_input("\n".join(in_metres) + "\n", *args)
    assert code == 2
    # the prompts end in no newline (stdin is no terminal): the error is the last line's end
    message = "uktool: input: unit: every square ended within 0.0718 mm of the start: were the "
    assert err.rstrip().endswith(message + "positions typed in metres? give millimetres")
    assert m.robot.read_bytes() == before


def test_a_measurements_file_missing_a_run_is_refused_before_any_device_io(setup, tmp_path):
    m, state, args = setup
    before = m.robot.read_bytes()
    ends = tmp_path / "ends.yaml"
    ends.write_text("unit: mm\ncw: [[-50, -60]]\nccw: []\nstraight: [500, 3]\n")
    code, _out, err = uktool_with_input("", *args, "--measured", str(ends))
    assert code == 2
    assert err.strip() == f"uktool: {ends}: ccw: must list 1 runs' [x, y], got 0"
    assert m.robot.read_bytes() == before and not state.exists()
