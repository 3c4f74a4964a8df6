"""`uktool drive` typed at through a pseudo-terminal, on both emulated robots (the Python device
and the firmware on simavr, each served in real time by `uktool emulate`): a held key drives the
wheels at the set rate, releasing or space stops them, and every way out leaves the robot stopped
(q, Ctrl-C, SIGTERM, the terminal closing; a killed program through the device's DRIVE hold).

Timing bounds: the dead-man lapses REPEAT_HOLD_S after the last repeat, the next refresh sends
STOP (REFRESH_S), the ramp ends within STOP_RAMP_TICKS ticks, and the status block is redrawn
every SCREEN_S: the state must leave DRIVING within their sum plus 0.25 s of scheduling slack."""

from __future__ import annotations

import signal
import termios
import time

import pytest

from tests.teleop.ptydrive import PtyDrive, device_status, served_robot
from uktool.teleop.control import REPEAT_HOLD_S
from uktool.teleop.loop import REFRESH_S, SCREEN_S
from uktool.wire import generated as g

RAMP_S = g.STOP_RAMP_TICKS * 0.01
SLACK_S = 0.25
STOPPED_WITHIN_S = REPEAT_HOLD_S + REFRESH_S + RAMP_S + SCREEN_S + SLACK_S
# The measured rate is a count difference per tick: one reading is within a count of the true
# rate (plus 2 % controller ripple), and their mean over the last second within 3 % of the set
# rate (ten readings of 7 or 8 counts around 7.05: 1 % standard deviation).
RATE_TOLERANCE = 0.03

TARGETS = [pytest.param("python"), pytest.param("avr", marks=pytest.mark.avr)]


@pytest.fixture(params=TARGETS)
def robot_url(request, tmp_path):
    """A served robot of each target."""
    with served_robot(request.param, tmp_path) as url:
        yield url


@pytest.fixture
def start(robot_url):
    """Start `uktool drive --port URL ARGS` on a pty, once it shows its help line; every one
    started is closed (killed if need be) afterwards."""
    started: list[PtyDrive] = []

    def start_drive(*args: str) -> PtyDrive:
        prog = PtyDrive("--port", robot_url, *args)
        started.append(prog)
        prog.pump(3.0)
        assert "arrows or WASD" in prog.text, prog.text
        return prog

    yield start_drive
    for prog in started:
        prog.close()


# The time of the first sample at or after `t_s` whose state is not DRIVING.
def first_stopped(prog: PtyDrive, t_s: float) -> float:
    stopped = [s.t_s for s in prog.since(t_s) if s.state != "DRIVING"]
    assert stopped, prog.text[-1500:]
    return stopped[0]


@pytest.mark.timeout(180)
def test_held_key_reaches_the_set_rate_release_and_space_stop(start, robot_url):
    drive = start()
    released = drive.hold(b"w", 2.5)
    if drive.max_gap_s > REPEAT_HOLD_S / 2:  # this process was starved for a while: again
        drive.pump(1.5)
        released = drive.hold(b"w", 2.5)
    assert drive.max_gap_s <= REPEAT_HOLD_S / 2, "the test could not type in time (load)"
    settled = [s for s in drive.samples if released - 1.0 <= s.t_s <= released]
    assert settled and all(s.state == "DRIVING" for s in settled), drive.text[-1500:]
    for side in (0, 1):
        for s in settled:
            assert s.set_cpt[side] == pytest.approx(7.052, abs=0.001)  # 0.1 m/s on r 32.5 mm
            assert abs(s.meas_cpt[side] - s.set_cpt[side]) <= 1 + 0.02 * s.set_cpt[side], s
        mean = sum(s.meas_cpt[side] for s in settled) / len(settled)
        assert mean == pytest.approx(7.052, rel=RATE_TOLERANCE), [s.meas_cpt for s in settled]
    drive.pump(2.0)
    assert first_stopped(drive, released) - released <= STOPPED_WITHIN_S
    # The last TELEMETRY comes on the tick the STOP ramp ends, when the motors go off: the wheels
    # may still turn by one count a tick then (they coast the last fraction with the motors off).
    last = drive.samples[-1]
    assert last.state in ("IDLE", "READY") and last.set_cpt == (0.0, 0.0), last
    assert all(abs(m) <= 1.0 for m in last.meas_cpt), last

    drive.hold(b"\x1b[A", 1.5)  # the up arrow drives too
    spaced = time.monotonic()
    drive.send(b" ")
    drive.pump(1.5)
    assert first_stopped(drive, spaced) - spaced <= REFRESH_S + RAMP_S + SCREEN_S + SLACK_S
    drive.send(b"q")
    assert drive.wait() == 0
    assert "stopped, state IDLE" in drive.text
    assert drive.lflags() & termios.ICANON and drive.lflags() & termios.ECHO  # restored
    assert device_status(robot_url)["state"] == "IDLE"


# With a 2 s hold the device would still be DRIVING when asked right after the exit (about 1 s):
# finding it IDLE shows the program stopped it.
@pytest.mark.timeout(180)
@pytest.mark.parametrize(
    "how, code",
    [
        (b"\x03", 0),  # Ctrl-C
        (signal.SIGTERM, 128 + signal.SIGTERM),
        (signal.SIGHUP, 128 + signal.SIGHUP),  # the terminal closes
    ],
)
def test_every_way_out_while_driving_stops_the_robot_first(start, robot_url, how, code):
    drive = start("--hold-ms", "2000")
    drive.hold(b"w", 1.5)  # leave while the key is still held
    assert drive.samples[-1].state == "DRIVING"
    if isinstance(how, bytes):
        drive.send(how)
    elif how == signal.SIGHUP:
        import os

        os.close(drive.fd)  # the kernel hangs up the session: SIGHUP
        drive.fd = os.open("/dev/null", os.O_RDONLY)
    else:
        import os

        os.kill(drive.pid, how)
    assert drive.wait() == code
    st = device_status(robot_url)  # asked right after the exit: before any device failsafe
    assert st["state"] == "IDLE" and st["faults"] == "none", st
    if how == signal.SIGTERM:
        assert "SIGTERM received: the robot was stopped (state IDLE)" in drive.text


# Killed with a 2 s hold: still DRIVING when first asked, stopped by the device once the hold ran
# out (no DRIVE since the kill), with no fault latched.
@pytest.mark.timeout(180)
def test_a_killed_program_leaves_the_device_to_stop_itself(start, robot_url):
    import os

    drive = start("--hold-ms", "2000")

    drive.hold(b"w", 1.5)
    killed = time.monotonic()
    os.kill(drive.pid, signal.SIGKILL)
    assert drive.wait() == 128 + signal.SIGKILL
    assert device_status(robot_url)["state"] == "DRIVING"  # nothing stopped it yet
    # (simavr keeps to the wall clock but may fall behind it under load: ask until it is IDLE)
    time.sleep(max(0.0, killed + 2.0 + RAMP_S - time.monotonic()))
    for _ in range(10):
        st = device_status(robot_url)
        if st["state"] != "DRIVING":
            break
    assert st["state"] == "IDLE" and st["faults"] == "none", st


# Ctrl-Z stops the robot before the program suspends; resumed, it drives again. (Under pty.fork
# the program leads an orphaned process group, where the kernel does not stop it for SIGTSTP: it
# carries on at once, as after `fg`.)
@pytest.mark.timeout(180)
def test_ctrl_z_stops_the_robot_then_driving_resumes(start, robot_url):
    drive = start()
    drive.hold(b"w", 1.5)
    suspended = time.monotonic()
    drive.send(b"\x1a")
    drive.pump(1.0)
    assert "suspended with the robot stopped; `fg` to drive again" in drive.text
    assert all(s.state != "DRIVING" for s in drive.since(suspended + 0.05)), drive.text[-800:]
    again = time.monotonic()
    drive.hold(b"w", 1.5)
    assert [s for s in drive.since(again) if s.state == "DRIVING"]
    drive.send(b"q")
    assert drive.wait() == 0 and device_status(robot_url)["state"] == "IDLE"


# Not on a terminal, or with a bad robot file: a one-line error before the port is opened (the
# port named here cannot be opened, so an attempt would say so instead).
@pytest.mark.parametrize(
    "robot, message",
    [
        (None, "uktool: uktool drive reads keys from a terminal, and stdin is not one"),
        ("robot:\n  track_width: 0\n", "uktool: robot.yaml: robot.track_width: must be a posit"),
    ],
)
def test_refusals_send_nothing(tmp_path, robot, message):
    import subprocess
    import sys

    args = [sys.executable, "-m", "uktool", "drive", "--port", "socket://127.0.0.1:1"]
    if robot is not None:
        (tmp_path / "robot.yaml").write_text(robot)
        args += ["--robot", str(tmp_path / "robot.yaml")]
        prog = PtyDrive(*args[4:])  # on a terminal: the file is what is refused
        code, text = prog.wait(), prog.text
        prog.close()
    else:
        out = subprocess.run(args, stdin=subprocess.DEVNULL, capture_output=True, text=True)
        code, text = out.returncode, out.stderr
    assert code == 2 and text.strip().startswith(message) and len(text.strip().splitlines()) == 1
