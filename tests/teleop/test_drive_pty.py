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
from uktool.teleop.loop import HOLD_MS, REFRESH_S, SCREEN_S
from uktool.wire import generated as g

RAMP_S = g.STOP_RAMP_TICKS * 0.01
SLACK_S = 0.25
STOPPED_WITHIN_S = REPEAT_HOLD_S + REFRESH_S + RAMP_S + SCREEN_S + SLACK_S
RATE_TOLERANCE = 0.03  # measured within 3 % of the set rate once settled (PI, no load change)

TARGETS = [pytest.param("python"), pytest.param("avr", marks=pytest.mark.avr)]


@pytest.fixture(params=TARGETS)
def robot_url(request, tmp_path):
    """A served robot of each target."""
    with served_robot(request.param, tmp_path) as url:
        yield url


@pytest.fixture
def drive(robot_url):
    """A started `uktool drive` on the robot; closed (killed if need be) afterwards."""
    prog = PtyDrive("--port", robot_url)
    prog.pump(3.0)
    assert "arrows or WASD" in prog.text, prog.text
    yield prog
    prog.close()


# The time of the first sample at or after `t_s` whose state is not DRIVING.
def first_stopped(prog: PtyDrive, t_s: float) -> float:
    stopped = [s.t_s for s in prog.since(t_s) if s.state != "DRIVING"]
    assert stopped, prog.text[-1500:]
    return stopped[0]


@pytest.mark.timeout(180)
def test_held_key_reaches_the_set_rate_release_and_space_stop(drive, robot_url):
    released = drive.hold(b"w", 2.5)
    settled = [s for s in drive.samples if released - 1.0 <= s.t_s <= released]
    assert settled and all(s.state == "DRIVING" for s in settled), drive.text[-1500:]
    for s in settled:
        for side in (0, 1):
            assert s.set_cpt[side] == pytest.approx(0.705, abs=0.001)  # 0.1 m/s, r 32.5 mm
            assert s.meas_cpt[side] == pytest.approx(s.set_cpt[side], rel=RATE_TOLERANCE), s
    drive.pump(2.0)
    assert first_stopped(drive, released) - released <= STOPPED_WITHIN_S
    assert all(abs(m) < 0.01 for m in drive.samples[-1].meas_cpt), drive.samples[-1]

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


@pytest.mark.timeout(180)
@pytest.mark.parametrize(
    "how, code",
    [
        (b"\x03", 0),  # Ctrl-C
        (signal.SIGTERM, 128 + signal.SIGTERM),
        (signal.SIGHUP, 128 + signal.SIGHUP),  # the terminal closes
    ],
)
def test_every_way_out_while_driving_stops_the_robot_first(drive, robot_url, how, code):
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
        assert "SIGTERM received: the robot was stopped" in drive.text


@pytest.mark.timeout(180)
def test_a_killed_program_leaves_the_device_to_stop_itself(drive, robot_url):
    drive.hold(b"w", 1.5)
    import os

    killed = time.monotonic()
    os.kill(drive.pid, signal.SIGKILL)
    assert drive.wait() == 128 + signal.SIGKILL
    time.sleep(max(0.0, killed + HOLD_MS / 1000 + RAMP_S + 0.3 - time.monotonic()))
    st = device_status(robot_url)
    assert st["state"] == "IDLE" and st["faults"] == "none", st
