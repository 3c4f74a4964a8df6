"""Calibration's device side on both targets: parameters come back after an error or Ctrl-C,
hand turning with nobody at the wheel is refused, and a run shows the PWM the table planned."""

from __future__ import annotations

import numpy as np
import pytest

from uktool.calibrate.experiment import direction_experiment
from uktool.calibrate.procedure import CalibrationError, Options, calibrate
from uktool.calibrate.session import CALIBRATION_PARAMS, CalibrationSession
from uktool.device.session import Device
from uktool.wire import generated as g


class ScriptedUi:
    """A person who answers as told; `interrupt_at` raises Ctrl-C at that question."""

    def __init__(self, interrupt_at: str | None = None):
        self.interrupt_at = interrupt_at
        self.lines: list[str] = []

    def say(self, text: str) -> None:
        self.lines.append(text)

    def turned_forward(self, wheel: str) -> bool:
        if self.interrupt_at == wheel:
            raise KeyboardInterrupt
        return True

    def wait_turns(self, wheel: str, turns: int) -> None:
        return None  # nobody turns the wheel

    def show_counts(self, left: int, right: int) -> None:
        return None


def test_a_run_applies_the_planned_pwm_and_parameters_come_back(robot_factory, tmp_path):
    with robot_factory() as robot, Device.open(robot.url) as dev:
        dev.param_set("kp", 3 * 65536)
        before = dev.params()
        with CalibrationSession(dev, tmp_path / "b.json") as session:
            session.set_params(CALIBRATION_PARAMS)
            exp = direction_experiment(400)
            rec = session.run(exp)
            assert rec.outcome == "completed"
            k = rec.tick <= exp.ticks
            assert np.array_equal(rec.pwm[0][k], exp.left[rec.tick[k] - 1])
            assert np.array_equal(rec.pwm[1][k], exp.right[rec.tick[k] - 1])
            assert rec.counts[0][-1] > 100 and abs(rec.counts[1][28]) == 0  # right still idle
        assert dev.params() == before
        assert (tmp_path / "b.json").is_file()


def test_ctrl_c_stops_and_restores(robot_factory):
    with robot_factory() as robot, Device.open(robot.url) as dev:
        before = dev.params()
        with pytest.raises(KeyboardInterrupt), CalibrationSession(dev) as session:
            calibrate(session, ScriptedUi(interrupt_at="right"))
        assert dev.params() == before
        assert dev.status().state in (g.State.READY, g.State.IDLE)


def test_hand_turning_nobody_does_is_refused(robot_factory):
    with robot_factory() as robot, Device.open(robot.url) as dev:
        before = dev.params()
        with (
            pytest.raises(
                CalibrationError,
                match="the left encoder counted 0 while the wheel was to be turned 2 times",
            ),
            CalibrationSession(dev) as session,
        ):
            calibrate(session, ScriptedUi(), Options(turns=2))
        assert dev.params() == before


def test_the_terminal_questions_decide_the_polarity(tmp_path, monkeypatch, capsys):
    # The prompts are host logic only, so one target is enough: the person says the left wheel
    # turned backward while its count went up, so both its motor and its encoder are reversed.
    import io
    import json

    from uktool.cli import main

    monkeypatch.setattr("sys.stdin", io.StringIO("n\ny\n"))
    url = f"emu://prompt?realtime=0&state={tmp_path / 'emu.json'}"
    main(
        [
            "calibrate",
            "--port",
            url,
            "--json",
            "--hold-ticks",
            "15",
            "--backup",
            str(tmp_path / "b.json"),
        ]
    )  # returns normally on success
    out, err = capsys.readouterr()
    assert "Did the LEFT wheel turn forward" in err and "Did the RIGHT wheel" in err
    doc = json.loads(out)
    assert doc["controller"]["polarity"] == 0b0101
    assert doc["calibration"]["polarity_found"] == 0


@pytest.mark.parametrize("sub", [[], ["odometry", "MISSION"]], ids=["blocks", "odometry"])
def test_an_out_file_that_cannot_be_written_is_refused_before_the_robot_moves(
    sub, tmp_path, capsys
):
    from tests.examples import EXAMPLES
    from tests.inprocess import invoke

    url = f"emu://outdir?realtime=0&state={tmp_path / 'emu.json'}"
    out = tmp_path / "no-such-dir" / "robot.yaml"
    args = [str(EXAMPLES / "circle.yaml") if a == "MISSION" else a for a in sub]
    code, stdout, err = invoke(capsys, "calibrate", *args, "-y", "--port", url, "--out", str(out))
    assert (code, stdout) == (2, "")
    assert err == (f"uktool: --out {out}: {out.parent} is not a directory (nothing was measured)\n")
    assert not (tmp_path / "emu.json").exists()  # the robot was not even powered up
