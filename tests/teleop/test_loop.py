"""The teleop loop against a scripted keyboard and a recording device, on a simulated clock:
what goes to the device and when (DRIVE refreshed at 20 Hz while a key is held, one STOP when
the dead-man lapses, the closing stop however the loop ends)."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from uktool.teleop.control import REPEAT_HOLD_S, Geometry
from uktool.teleop.loop import HOLD_MS, POLL_S, REFRESH_S, Session
from uktool.teleop.terminal import Leave
from uktool.wire import generated as g

GEOM = Geometry(0.0325, 0.0325, 0.2, 1440, 0.01, "test")


class Clock:
    """Simulated time, advanced by the device's polls."""

    def __init__(self) -> None:
        self.now = 0.0

    # The current simulated time, s.
    def __call__(self) -> float:
        return self.now


class FakeDevice:
    """Records DRIVE and STOP with the time they were sent; STOP ends in IDLE."""

    def __init__(self, clock: Clock):
        self.clock = clock
        self.sent: list[tuple[float, str, tuple]] = []
        self.port = "fake"

    # Record a DRIVE.
    def drive(self, mode, left, right, hold_ms) -> None:
        self.sent.append((self.clock(), "DRIVE", (int(mode), left, right, hold_ms)))

    # Record a STOP; the device is then IDLE.
    def stop(self, wait: bool = True) -> g.Status:
        self.sent.append((self.clock(), "STOP", (wait,)))
        return g.Status(*([0] * len(dataclasses.fields(g.Status))))

    # Nothing arrives; the poll's time passes.
    def take_messages(self, poll_s: float) -> list:
        self.clock.now += poll_s
        return []


class FakeScreen:
    """Keys typed at given times; what was drawn."""

    def __init__(
        self, clock: Clock, keys: list[tuple[float, bytes]], leave_at: float | None = None
    ):
        self.clock, self.keys, self.leave_at = clock, sorted(keys), leave_at
        self.text = ""
        self.shielded = False

    # The keys typed by now (a SIGTERM at `leave_at`).
    def read(self, timeout_s: float) -> bytes:
        if self.leave_at is not None and self.clock() >= self.leave_at:
            self.leave_at = None
            raise Leave(15)
        out = b""
        while self.keys and self.keys[0][0] <= self.clock():
            out += self.keys.pop(0)[1]
        return out

    # Keep what was drawn.
    def write(self, text: str) -> None:
        self.text += text

    # Ctrl-Z: nothing to suspend here.
    def suspend(self) -> None:
        pass

    # Note that the closing stop began.
    def shield(self) -> None:
        self.shielded = True


# A key held from `start` for `seconds`: a press, 0.4 s later 30 Hz repeats.
def held(key: bytes, start: float, seconds: float) -> list[tuple[float, bytes]]:
    times = [start] + [start + 0.4 + k / 30 for k in range(int((seconds - 0.4) * 30) + 1)]
    return [(t, key) for t in times if t <= start + seconds]


# A session on the fake device and screen: (session, device, screen, clock).
def run(keys, leave_at=None):
    clock = Clock()
    dev = FakeDevice(clock)
    screen = FakeScreen(clock, keys, leave_at)
    session = Session(dev, GEOM, 0.3, screen)  # type: ignore[arg-type]
    return session, dev, screen, clock


# W held 1.4 s, then q at 2.5 s.
def test_drive_is_refreshed_while_held_and_stopped_once_when_released():
    keys = [*held(b"w", 0.0, 1.4), (2.5, b"q")]
    session, dev, _, _ = run(keys)
    session.run(session.dev.clock)
    drives = [t for t, name, _ in dev.sent if name == "DRIVE"]
    stops = [(t, args) for t, name, args in dev.sent if name == "STOP"]
    last_key = keys[-2][0]
    assert drives[0] == 0.0 and drives[-1] <= last_key + REPEAT_HOLD_S
    gaps = [b - a for a, b in itertools.pairwise(drives)]
    assert max(gaps) <= REFRESH_S + POLL_S + 1e-9  # 20 Hz, within one poll
    assert stops[0][0] - (last_key + REPEAT_HOLD_S) <= REFRESH_S + POLL_S  # the dead-man's STOP
    assert stops[0][1] == (False,) and stops[-1] == (pytest.approx(2.5, abs=0.02), (True,))
    assert len(stops) == 2  # one for the release, the closing one at q
    q16 = 7.052 * 65536  # 0.1 m/s (level 3 of 0.3 m/s) on a 32.5 mm wheel
    for _, name, args in dev.sent:
        if name == "DRIVE":
            assert args[0] == g.DriveMode.RATE and args[3] == HOLD_MS
            assert args[1] == args[2] == pytest.approx(q16, rel=1e-4)


# SIGTERM while D (turn right) is held.
def test_a_signal_mid_drive_still_ends_with_the_closing_stop():
    session, dev, screen, _ = run(held(b"d", 0.0, 2.0), leave_at=1.0)
    with pytest.raises(Leave):
        session.run(session.dev.clock)
    assert dev.sent[-1][1:] == ("STOP", (True,)) and screen.shielded
    spin = [args for _, name, args in dev.sent if name == "DRIVE"]
    assert spin and all(a[1] == -a[2] and a[1] > 0 for a in spin)  # right turn: left forward
