"""The simavr virtual robot on a world's MuJoCo model (uk_sim --mjcf), proven with its test
firmware: the encoder edges follow the MuJoCo wheel angles, the model is checked when it is
loaded (one-line messages naming the file, the field and the value), and --world-truth writes the
truth CSV's header even when no run happens (the test firmware never lights the status LED)."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest
import serial

from uktool.sim import avr
from uktool.sim.body import nominal_of
from uktool.sim.plant import PlantParams
from uktool.world.mjcf import mjcf_xml
from uktool.world.model import World
from uktool.world.truth import COLUMNS

pytestmark = pytest.mark.avr


@pytest.fixture(scope="module", autouse=True)
def built():
    """Build the harness and the test firmware once; skip without MuJoCo in the harness."""
    why = avr.tools_missing()
    if why:
        pytest.skip(why)
    avr.build()
    why = avr.mujoco_missing()
    if why:
        pytest.skip(why)


def nominal_mjcf(**changes: object) -> str:
    """The MJCF of the nominal world of the default plant, with some fields changed."""
    from dataclasses import replace

    return mjcf_xml(replace(World.nominal(nominal_of(PlantParams())), **changes))


def ask(port: serial.SerialBase, line: str) -> str:
    """Send one command line to the test firmware and return the reply line."""
    port.write(line.encode() + b"\n")
    reply = port.readline().decode().strip()
    assert reply, f"no reply to {line!r}"
    return reply


def test_encoder_edges_follow_the_mujoco_wheels_both_ways(tmp_path):
    mjcf = tmp_path / "world.xml"
    mjcf.write_text(nominal_mjcf())
    truth, world_truth = tmp_path / "truth.csv", tmp_path / "world-truth.csv"
    replies = []
    with avr.AvrRobot(
        avr.TEST_FIRMWARE,
        truth_path=truth,
        world_truth_path=world_truth,
        extra_args=("--mjcf", str(mjcf)),
    ) as r:
        port = serial.serial_for_url(r.url, timeout=5)
        for duties in ("500 -300", "-700 650"):
            assert ask(port, f"pwm {duties}") == "ok"
            time.sleep(0.3)
            assert ask(port, "pwm 0 0") == "ok"
            time.sleep(0.5)  # the back-EMF damping stops the wheels in < 0.3 s simulated
            replies.append(tuple(int(v) for v in ask(port, "cnt").split()))
        port.close()
        assert r.stop() == 0
    last = r.truth().last()
    plant = (int(last["counts_left"]), int(last["counts_right"]))
    pins = (int(last["pin_counts_left"]), int(last["pin_counts_right"]))
    first, second = replies
    assert first[0] > 300 and first[1] < -150, replies  # forward left, backward right
    assert second[0] < first[0] - 300 and second[1] > first[1] + 300, replies
    assert pins == plant  # at rest the pins show the plant's count
    assert abs(second[0] - plant[0]) <= 1 and abs(second[1] - plant[1]) <= 1, (replies, plant)
    stats = r.stats()
    assert stats["plant"] == "mujoco" and stats["physics"]["resets"] == 0
    # one physics step per 1 ms of simulated time, but none while the robot is held at rest
    physics = stats["physics"]["steps"] + stats["physics"]["held_steps"]
    assert abs(physics - 1000 * stats["sim_time_s"]) <= 2
    assert world_truth.read_text() == ",".join(COLUMNS) + "\n"


# A broken MJCF, what is wrong with it, and the words the one-line message must contain.
BAD_MODELS = {
    "not xml": ("<mujoco", ["cannot load the MJCF"]),
    "no cpr": (
        nominal_mjcf().replace('<numeric name="uk_counts_per_rev"', '<numeric name="uk_cpr"'),
        ["uk_counts_per_rev", "no numeric"],
    ),
    "polarity": (
        nominal_mjcf().replace(
            'name="uk_encoder_polarity" data="1 1"', 'name="uk_encoder_polarity" data="1 2"'
        ),
        ["uk_encoder_polarity (right)", "expected 1 or -1, got 2"],
    ),
    "deadband size": (
        nominal_mjcf().replace(
            'name="uk_deadband" data="0.05 0.05"', 'name="uk_deadband" data="0.05"'
        ),
        ["uk_deadband", "expected 2 values, got 1"],
    ),
    "no motor": (
        nominal_mjcf().replace('name="motor_left"', 'name="motor_l"'),
        ["motor_left", "no actuator"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_MODELS))
def test_a_bad_model_is_refused_with_one_line(tmp_path, case):
    text, words = BAD_MODELS[case]
    path = tmp_path / "bad.xml"
    path.write_text(text)
    proc = run_harness("--mjcf", str(path))
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("uk_sim: ")]
    assert len(lines) == 1 and str(path) in lines[0], proc.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_a_blocked_wheel_needs_the_ideal_plant(tmp_path):
    path = tmp_path / "world.xml"
    path.write_text(nominal_mjcf())
    proc = run_harness("--mjcf", str(path), "--block-left-at", "1")
    assert proc.returncode == 2
    assert "uk_sim: option --block-left-at: needs the ideal plant, not --mjcf" in proc.stderr


# Start uk_sim on the test firmware with these options; it must exit by itself.
def run_harness(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [str(avr.HARNESS), str(avr.TEST_FIRMWARE), "--duration", "0.01", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=30, check=False)


def test_world_truth_path_passed_without_a_world(tmp_path: Path):
    robot = avr.AvrRobot(avr.TEST_FIRMWARE, world_truth_path=tmp_path / "t.csv")
    args = robot.command()
    assert args[args.index("--world-truth") + 1] == str(tmp_path / "t.csv")
    assert "--mjcf" not in args
