"""`uktool calibrate` on both emulated robots, against the plant's own configured values.

The plant has a per-wheel gain mismatch (left +15 %, right -10 %) and a dead band, friction and
time constant unlike the defaults; the left encoder is reported reversed (polarity bit 0 set on
the device), as a miswired robot would be. Calibration must find the reversal, recover each
wheel's gain, dead band and time constant within 10 % (the requirement) and the friction within
30 %, keep exactly the profile's values with --push (and restore every parameter on an error),
and its profile, included by the circle mission, must make the mismatched robot track the
paper's lap within 0.5 % and each wheel's travel within 1 %.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tests.conftest import ROOT, start_robot
from tests.e2e.test_circle_run import fly

GAIN, TAU, DEADBAND, FRICTION = 18.0, 0.07, 0.07, 0.4  # rad/s per duty, s, duty, rad/s
MISMATCH = (0.15, -0.10)  # left, right


# The plant of these tests (emu:// option names, which both targets take).
def plant_options(target: str, **extra) -> dict:
    return {
        "gain": GAIN,
        "tau": TAU,
        "deadband": DEADBAND,
        "friction": FRICTION,
        "mismatch_left": MISMATCH[0],
        "mismatch_right": MISMATCH[1],
        **extra,
    }


# Run `uktool ARGS...`; returns the completed process (stdout, stderr, returncode).
def uktool(*args: str, ok: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    if ok:
        assert proc.returncode == 0, f"uktool {' '.join(args)} failed:\n{proc.stderr}"
    return proc


# Every parameter of the device, raw, via `uktool config list --json`.
def device_params(url: str) -> dict[str, int]:
    out = json.loads(uktool("config", "list", "--port", url, "--json").stdout)
    return {name: entry["raw"] for name, entry in out.items()}


@pytest.mark.timeout(300)
def test_calibration_recovers_the_plant_and_its_gains_track_the_circle(target, tmp_path):
    with start_robot(target, tmp_path, **plant_options(target)) as robot:
        uktool("config", "set", "polarity", "1", "--port", robot.url)  # left encoder reversed
        before = device_params(robot.url)
        profile_path = tmp_path / "robot.yaml"
        doc = json.loads(
            uktool(
                "calibrate",
                "--port",
                robot.url,
                "--yes",
                "--json",
                "--push",
                "--hold-ticks",
                "20",
                "--out",
                str(profile_path),
                "--backup",
                str(tmp_path / "backup.json"),
            ).stdout
        )
        pushed = device_params(robot.url)
        ident = doc["calibration"]
        assert ident["polarity_found"] == 1 and doc["controller"]["polarity"] == 0
        for i, side in enumerate(("left", "right")):
            got = ident[side]
            assert got["gain_radps_per_duty"] == pytest.approx(
                GAIN * (1 + MISMATCH[i]), rel=0.10
            ), side
            assert got["deadband_duty"] == pytest.approx(DEADBAND, rel=0.10), side
            assert got["time_constant_s"] == pytest.approx(TAU, rel=0.10), side
            assert got["friction_radps"] == pytest.approx(FRICTION, rel=0.30), side
        assert yaml.safe_load(profile_path.read_text()) == doc
        # --push keeps the profile's values; everything else is back as it was.
        for name, value in doc["controller"].items():
            q16 = name in ("kp", "ki", "kx", "ff_left", "ff_right")
            assert pushed[name] == pytest.approx(round(value * 65536) if q16 else value, abs=4), (
                name
            )  # the profile rounds to 1e-4
        assert {n: v for n, v in pushed.items() if n not in doc["controller"]} == {
            n: v for n, v in before.items() if n not in doc["controller"]
        }

        uktool("config", "restore", str(tmp_path / "backup.json"), "--port", robot.url)
        assert device_params(robot.url) == before  # the backup written before calibrating
        circle = yaml.safe_load((ROOT / "examples" / "circle.yaml").read_text())
        mission = tmp_path / "circle-calibrated.yaml"
        mission.write_text(yaml.safe_dump({"include": profile_path.name, **circle}))
        report = fly(robot.url, mission, tmp_path)  # upload sets the profile's values again
        assert device_params(robot.url) == pushed
    assert abs(report["lap_time_error_pct"]) <= 0.5
    for side in ("left", "right"):
        assert abs(report["travel_error_pct"][side]) <= 1.0, side


def test_a_blocked_wheel_stops_calibration_and_parameters_are_restored(target, tmp_path):
    with start_robot(target, tmp_path, **plant_options(target, block="left")) as robot:
        before = device_params(robot.url)
        proc = uktool(
            "calibrate", "--port", robot.url, "-y", "--backup", str(tmp_path / "b.json"), ok=False
        )
        assert proc.returncode == 1, proc.stderr
        assert "the left encoder counted 0" in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr  # one line, no traceback
        assert device_params(robot.url) == before
    backup = json.loads(Path(tmp_path / "b.json").read_text())
    assert {n: e["raw"] for n, e in backup["params"].items()} == before
