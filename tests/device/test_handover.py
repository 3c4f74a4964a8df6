"""`uktool stop` and `uktool estop` from a second terminal while a `uktool run` holds the port:
the port is exclusive, so the run is asked to act (SIGINT: its Ctrl-C; SIGUSR1: ESTOP), and the
second command confirms on the device once the port is free."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from tests.examples import EXAMPLES
from tests.inprocess import invoke
from uktool.device.runlog import read_runlog
from uktool.device.session import Device
from uktool.wire import generated as g

MISSION = str(EXAMPLES / "circle.yaml")
LAP_TICKS = 2600  # the circle's 26 s at 100 Hz


# `uktool run` on `url` in another process, logging to `log`; returns once it has logged `rows`.
def start_run(url: str, log: Path, rows: int = 40) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "uktool", "run", "--port", url, "--log", str(log)]
    run = subprocess.Popen(
        [*cmd, "--countdown", "0", "--mission", MISSION],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and run.poll() is None:
        if (
            log.exists()
            and sum(1 for ln in log.read_text().splitlines() if ln[:1].isdigit()) >= rows
        ):
            return run
        time.sleep(0.05)
    run.kill()
    raise AssertionError(f"the run logged too little: {run.communicate()}")


# `uktool COMMAND` in this process while a `uktool run` in another holds the robot's port:
# (its exit status, stdout, stderr), the run's process and stderr, the run log, the final STATUS.
def held_run(robot_factory, tmp_path, capsys, command: str):
    with robot_factory(realtime=1) as robot:
        assert invoke(capsys, "upload", MISSION, "--port", robot.url)[0] == 0
        run = start_run(robot.url, tmp_path / "run.csv")
        said = invoke(capsys, command, "--port", robot.url)
        _, run_err = run.communicate(timeout=20)
        with Device.open(robot.url) as dev:
            st = dev.status()
    return said, run, run_err, read_runlog(tmp_path / "run.csv"), st


def test_estop_from_a_second_terminal_cuts_a_run_in_progress(robot_factory, tmp_path, capsys):
    said, run, run_err, log, st = held_run(robot_factory, tmp_path, capsys, "estop")
    code, out, err = said
    assert code == 0, err
    assert f"PID {run.pid} `uktool run --port" in err and "it sent ESTOP and exited" in err
    assert "state FAULT, faults ESTOP" in out
    assert run.returncode == 130, run_err
    assert "ESTOP asked for by `uktool estop`: sent ESTOP, motors off" in run_err
    assert log.header.outcome == "ESTOP asked for by `uktool estop`"
    assert 40 <= len(log.columns["tick"]) < LAP_TICKS  # cut mid-lap
    assert st.state == g.State.FAULT and st.fault_bits & g.Fault.ESTOP  # latched


def test_stop_from_a_second_terminal_ramps_a_run_down_and_logs_it(robot_factory, tmp_path, capsys):
    said, run, run_err, log, st = held_run(robot_factory, tmp_path, capsys, "stop")
    code, out, err = said
    assert code == 0, err
    assert f"PID {run.pid} `uktool run --port" in err and "sent it Ctrl-C" in err
    assert out.endswith("stopped, state READY\n"), out
    assert run.returncode == 130, run_err
    assert log.header.outcome == "stopped by the user"
    states, ticks = log.columns["state"], log.columns["tick"]
    assert len(ticks) < LAP_TICKS and states[-1] == g.State.READY
    assert log.columns["left_pwm"][-1] == 0 == log.columns["right_pwm"][-1]
    assert g.State.STOPPING in states  # the ramp is in the log
    assert st.state == g.State.READY


def test_a_port_held_by_another_program_is_not_taken_over(tmp_path, capsys):
    from uktool.device.handover import uktool_holder
    from uktool.errors import PortBusyError
    from uktool.holders import Holder

    def held(command: str) -> PortBusyError:
        return PortBusyError("busy", Holder(1, command))

    assert uktool_holder(held("uktool run --port x")) == Holder(1, "uktool run --port x")
    assert uktool_holder(held("screen /dev/ttyACM0 115200")) is None  # a serial monitor
    assert uktool_holder(PortBusyError("busy", None)) is None
