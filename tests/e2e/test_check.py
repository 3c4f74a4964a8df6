"""`uktool check` on both emulated robots with wiring faults injected into the plant.

The person's eyes are the oracle: tests/calibrate/wiring_oracle.py computes from the injected
faults which wheel turns and which way for each output's pulse, and that is what the test answers
with --saw. The check must name every fault, propose exactly the polarity the parameter's
definition says fixes it (and after --fix --yes check clean with the answers the fixed robot
would get), report a clean robot clean, and find the wheels' start PWM where the plant's dead band
and friction put it.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.calibrate.wiring_oracle import FINDING, FIX_BITS, right_polarity, saw_text
from tests.conftest import ROOT, start_robot
from uktool.calibrate.wiring_check import CAP_PWM, STEP_PWM, check_state, ramp_values
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.sim.faulty import faulty_url
from uktool.sim.plant import PlantParams
from uktool.wire import generated as g
from uktool.wire.generated import PWM_FULL_SCALE

# Every fault once on each target, grouped where the diagnoses do not hide each other.
GROUPS = [
    ("motors_swapped", "left_encoder_inverted"),
    ("encoders_swapped", "right_motor_inverted"),
    ("left_motor_inverted", "right_encoder_inverted"),
    ("left_encoder_no_a", "right_encoder_no_b"),
    ("left_encoder_no_b", "right_encoder_no_a"),
    ("no_motor_power",),
]


# Run `uktool check ARGS...`: (exit status, the JSON result, stderr).
def check(url: str, *args: str) -> tuple[int, dict, str]:
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", "check", "--port", url, "--json", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        cwd=ROOT,
    )
    assert proc.stdout.strip(), proc.stderr
    return proc.returncode, json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr


def test_every_fault_is_in_a_group():
    assert sorted(f for g in GROUPS for f in g) == sorted(FINDING)


@pytest.mark.parametrize("faults", GROUPS, ids="+".join)
def test_check_names_each_fault_and_fixes_polarity(robot_factory, tmp_path, faults):
    fixable = all(f in FIX_BITS for f in faults)
    want = right_polarity(faults)
    args = ["--saw", saw_text(faults, 0), "--backup", str(tmp_path / "backup.json")]
    if fixable:
        args += ["--fix", "--yes", "--saw", saw_text(faults, want)]
    with robot_factory(wiring=",".join(faults)) as robot:
        code, doc, err = check(robot.url, *args)
    assert {f["fault"] for f in doc["findings"]} == {FINDING[f] for f in faults}, doc
    assert all(f["wire_fix"] for f in doc["findings"])
    if fixable:
        assert doc["polarity_after"] == want and doc["fixed"], doc
        assert doc["recheck"]["wiring_ok"] and doc["ok"] and code == 0, (doc, err)
        backup = json.loads((tmp_path / "backup.json").read_text())
        assert backup["params"]["polarity"]["raw"] == 0
    else:
        assert code == 4 and not doc["ok"] and doc["polarity_after"] is None, (code, err)
        assert not (tmp_path / "backup.json").exists()


@pytest.mark.parametrize("deadband", [0.05, 0.3])
def test_clean_robot_and_its_start_pwm(robot_factory, deadband):
    with robot_factory(deadband=deadband) as robot:
        code, doc, err = check(robot.url, "--saw", saw_text((), 0))
    assert code == 0 and doc["ok"] and doc["findings"] == [], (doc, err)
    # The wheel starts once the drive beats the dead band and the friction: |u| > d + f / K.
    plant = PlantParams()
    start = (deadband + plant.friction_radps / plant.gain_radps_per_duty) * PWM_FULL_SCALE
    ramp = ramp_values(CAP_PWM)
    first = next(i for i, v in enumerate(ramp) if v > start)
    for pair in doc["start_pwm"].values():
        for pwm in pair:
            # the ramp's first step past the threshold, or the next while a count builds up
            assert pwm in ramp[first : first + 2], (pwm, start)


def test_a_large_dead_band_is_named(robot_factory):
    with robot_factory(deadband=0.55) as robot:
        code, doc, _ = check(robot.url, "--saw", saw_text((), 0))
    assert code == 4
    assert {f["fault"] for f in doc["findings"]} == {"left_deadband_large", "right_deadband_large"}


@pytest.mark.parametrize(
    "saw",
    ["left=up,right=none", "left=left-forward", "left=left-forward,right=right-forward,x=none"],
)
def test_bad_answers_are_one_line_and_send_nothing(tmp_path, saw):
    record = tmp_path / "sent.bin"
    url = faulty_url(f"emu://bad?realtime=0&state={tmp_path / 's.json'}", record=str(record))
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", "check", "--port", url, "--saw", saw],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "--saw" in proc.stderr
    assert not record.exists() or record.read_bytes() == b""


def test_fix_with_answers_needs_the_answers_after_the_fix():
    args = ["check", "--port", "emu://x?state=none", "--fix", "--saw", saw_text((), 0)]
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", *args],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2 and "second --saw" in proc.stderr


def test_a_moving_or_faulted_device_is_refused_and_not_moved():
    with Device.open("emu://busy?realtime=0&state=none") as dev:
        dev.drive(g.DriveMode.PWM, 0, 0, 2000)
        with pytest.raises(DeviceError, match="DRIVING: nothing moved; end it with `uktool stop`"):
            check_state(dev)
        dev.stop()
        dev.estop()
        with pytest.raises(DeviceError, match=r"FAULT \(ESTOP\).*`uktool estop --clear`"):
            check_state(dev)
        assert dev.status().state == g.State.FAULT


def test_interactive_answers_reasked_until_they_parse_and_the_fix_confirmed(tmp_path):
    faults = ("motors_swapped",)
    typed = [
        "",  # wheels off the ground: Enter
        "sideways",  # not an answer: asked again
        "right-forward",
        "left-forward",
        "y",  # write the fix
        "left-forward",  # the check after the fix
        "right-forward",
    ]
    with start_robot("python", tmp_path, wiring=",".join(faults)) as robot:
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "uktool",
                "check",
                "--port",
                robot.url,
                "--fix",
                "--backup",
                str(tmp_path / "b.json"),
            ],
            input="\n".join(typed) + "\n",
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("which wheel turned") == 5 and "expected one of" in proc.stderr
    assert f"polarity 0 -> {right_polarity(faults)} written" in proc.stdout
    assert proc.stdout.rstrip().endswith("%)") and "wiring OK" in proc.stdout


def test_the_ramp_stays_below_stall_pwm(tmp_path):
    with start_robot("python", tmp_path, wiring="no_motor_power") as robot:
        with Device.open(robot.url) as dev:
            dev.param_set("stall_pwm", 300)
        code, doc, err = check(robot.url, "--saw", saw_text(("no_motor_power",), 0))
    assert code == 4 and doc["cap_pwm"] == 300 - STEP_PWM, err
    assert [f["fault"] for f in doc["findings"]] == ["no_counts"]  # and no STALL fault
