"""The simavr virtual robot running the real firmware (firmware/build/uno/*.elf) when it is built:
the handshake over the bridged UART and the control tick seen on the scope pin."""

from __future__ import annotations

import time

import pytest
import serial

from uktool.sim import avr
from uktool.wire import codec
from uktool.wire import generated as g

pytestmark = pytest.mark.avr
F_CPU = 16_000_000


@pytest.fixture(scope="module")
def elf():
    """The real firmware ELF, or skip with the reason."""
    why = avr.tools_missing()
    if why:
        pytest.skip(why)
    path = avr.default_firmware()
    if path is None:
        pytest.skip("real firmware not built (make -C firmware uno)")
    avr.build()
    return path


def first_frame(port: serial.SerialBase, timeout_s: float = 5.0):
    """The first reply the device sends, decoded (async frames such as EVENT BOOT skipped)."""
    deframer = codec.Deframer()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for frame in deframer.feed(port.read(port.in_waiting or 1)):
            if frame.type < 0x80:
                return codec.decode_payload(frame)
    raise AssertionError("no reply from the device")


def test_real_firmware_answers_hello_and_ticks_at_100_hz(elf, tmp_path):
    with avr.AvrRobot(elf, eeprom_path=tmp_path / "ee.bin") as robot:
        port = serial.serial_for_url(robot.url, timeout=0.2)
        port.write(codec.encode(g.Hello(g.PROTOCOL_VERSION, g.SCHEMA_HASH), 1))
        info = first_frame(port)
        port.close()
        time.sleep(0.3)
    assert isinstance(info, g.Info)
    assert (info.protocol_version, info.schema_hash) == (g.PROTOCOL_VERSION, g.SCHEMA_HASH)
    assert info.control_period_us == 10_000
    stats = robot.stats()
    assert stats["tick"]["count"] == pytest.approx(stats["sim_time_s"] * 100, abs=2)
    assert 0 < stats["tick"]["min_cycles"] <= stats["tick"]["max_cycles"]
