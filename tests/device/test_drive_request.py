"""Device.drive refuses what the device would refuse, before a byte is sent."""

from __future__ import annotations

import re

import pytest

from uktool.device.pins import pin_lines
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.wire import generated as g


class _Stream:
    """A port that records writes and never answers."""

    def __init__(self) -> None:
        self.written = b""

    def write(self, data: bytes) -> int:
        self.written += data
        return len(data)

    def read(self, n: int = 1) -> bytes:
        return b""

    def close(self) -> None:
        pass


@pytest.mark.parametrize(
    ("mode", "left", "right", "hold_ms", "needle"),
    [
        (g.DriveMode.PWM, g.PWM_FULL_SCALE + 1, 0, 100, "PWM left must be in [-1024, 1024]"),
        (g.DriveMode.PWM, 0, -g.PWM_FULL_SCALE - 1, 100, "PWM right"),
        (g.DriveMode.RATE, g.DRIVE_RATE_MAX_Q16 + 1, 0, 100, "RATE left"),
        (g.DriveMode.RATE, 0, 0, 0, "hold_ms must be in [1, 2000], got 0"),
        (g.DriveMode.RATE, 0, 0, g.DRIVE_HOLD_MS_MAX + 1, "hold_ms"),
        (7, 0, 0, 100, "mode must be RATE (0) or PWM (1), got 7"),
    ],
)
def test_bad_drive_is_refused_and_nothing_sent(mode, left, right, hold_ms, needle):
    stream = _Stream()
    dev = Device(stream, "test://port")
    with pytest.raises(DeviceError, match=re.escape(needle)):
        dev.drive(mode, left, right, hold_ms)
    assert stream.written == b""


def test_drive_limits_are_the_wire_contract():
    assert g.DRIVE_RATE_MAX_Q16 == 64 << g.RATE_FRAC_BITS
    assert g.LEGALITY["DRIVE"][g.State.DRIVING] == "ok"
    assert g.LEGALITY["DRIVE"][g.State.FAULT] == "FAULT_ACTIVE"
    assert g.PARAM_VALUES["driver"] == {"l298n": 0, "tb6612fng": 1, "pwm_dir": 2}


def test_mega_pins_follow_board_config():
    lines = pin_lines(g.Board.MEGA2560, 0)
    assert lines[0] == "left  ENA D11, IN1 D8, IN2 D7"
    assert lines[1] == "right ENB D12, IN3 D9, IN4 D10"
    assert pin_lines(g.Board.NATIVE, 0) == ["no pin map for board 5"]
