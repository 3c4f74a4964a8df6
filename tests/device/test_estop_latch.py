"""The ESTOP latch (issue 18, item 5), on both emulators: an ESTOP survives a power cycle (a new
`emu://` process; on simavr the harness killed outright and started again on its EEPROM file),
RUN and upload are refused with the fix named, CLEAR_FAULT does not release it and
`uktool estop --clear` does; ESTOP while RUNNING, RECEIVING and DRIVING latches; a damaged latch
reads as latched. And the link-timeout warning of `upload` and `run`: on a pty-backed serial port,
once, and not on emu://."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import avr_unavailable
from tests.device.test_config import uktool
from uktool.device.estop import (
    LATCH_MESSAGE,
    EstopLatched,
    is_serial_port,
    link_timeout_warning,
    preflight,
)
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.trajectory.standstill import constant_rate_table
from uktool.wire import generated as g

ROOT = Path(__file__).resolve().parents[2]
LATCH_ADDR = 110  # firmware/src/core/store.h EE_LATCH_ADDR: state byte, mark byte
LATCH_SET, LATCH_CLEAR, LATCH_MARK = 0x00, 0xA5, 0x5A
TABLE = constant_rate_table(3000)  # 30 s at 6 counts/tick: still running when the ESTOP comes


class Bot:
    """One emulated robot of `target` whose power can be cycled: the Python twin boots again from
    its state file on every open (and in every new process); the simavr harness is killed
    (SIGKILL: only what its EEPROM file holds survives) and started again on that file."""

    def __init__(self, target: str, work: Path, eeprom: bytes | None = None):
        self.target, self.work, self.harness = target, work, None
        self.eeprom_path = work / "eeprom.bin"
        if eeprom is not None:
            self.eeprom_path.write_bytes(eeprom)
        self.url = f"emu://latch?realtime=0&state={work / 'emu.json'}"
        if target == "avr":
            reason = avr_unavailable()
            if reason:
                pytest.skip(f"avr target: {reason}")
            self._start()

    # Start the harness on the EEPROM file.
    def _start(self) -> None:
        from uktool.sim.avr import AvrRobot, build, default_firmware

        build()
        self.harness = AvrRobot(default_firmware(), eeprom_path=self.eeprom_path)
        self.url = self.harness.start()

    # Pull the power: once the EEPROM file holds the latch byte `expect` (simavr), kill the
    # harness and start it again.
    def power_cycle(self, expect: int) -> None:
        if self.harness is None:
            return
        deadline = time.monotonic() + 5.0
        while self._latch_byte() != expect and time.monotonic() < deadline:
            time.sleep(0.02)
        assert self._latch_byte() == expect, "the harness did not save the EEPROM file"
        self.harness._proc.kill()  # the power pulled: no clean save at exit
        self.harness._proc.wait()
        self.harness.stop()
        self._start()

    def _latch_byte(self) -> int | None:
        data = self.eeprom_path.read_bytes() if self.eeprom_path.exists() else b""
        return data[LATCH_ADDR] if len(data) > LATCH_ADDR else None

    def close(self) -> None:
        if self.harness is not None:
            self.harness.stop()


@pytest.fixture
def bot(target, tmp_path):
    b = Bot(target, tmp_path)
    yield b
    b.close()


# `uktool ARGS` in a new process (the twin boots from its state file there, as the next command
# of a person would): (exit status, stdout, stderr).
def uktool_process(*args: str) -> tuple[int, str, str]:
    pythonpath = os.pathsep.join(p for p in (str(ROOT / "host"), os.environ.get("PYTHONPATH")) if p)
    proc = subprocess.run(
        [sys.executable, "-m", "uktool", *args],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": pythonpath},
    )
    return proc.returncode, proc.stdout, proc.stderr


# ESTOP a run in progress; the device reports FAULT with the ESTOP bit and its motors off.
def estop_a_run(dev: Device) -> None:
    dev.upload(TABLE)
    dev.run()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        rows = [m for m in dev.take_messages(0.05) if isinstance(m, g.Telemetry)]
        if any(r.state == g.State.RUNNING and r.left_pwm for r in rows):
            break
    st = dev.estop()
    assert st.state == g.State.FAULT and st.fault_bits & g.Fault.ESTOP


def test_estop_survives_a_power_cycle_until_estop_clear(bot):
    with Device.open(bot.url) as dev:
        estop_a_run(dev)
    bot.power_cycle(LATCH_SET)
    rc, out, _err = uktool_process("status", "--json", "--port", bot.url)
    status = json.loads(out)
    assert rc == 0 and status["state"] == "FAULT" and status["faults"] == "ESTOP"
    assert status["estop_latched"] is True and status["hint"] == LATCH_MESSAGE
    rc, _out, err = uktool("run", "--port", bot.url, "--countdown", "0")
    assert rc == 3 and err.strip().splitlines() == [
        f"uktool: {bot.url}: RUN refused (FAULT_ACTIVE): {LATCH_MESSAGE}"
    ]
    with Device.open(bot.url) as dev:
        with pytest.raises(EstopLatched, match=r"CLEAR_FAULT refused .*estop --clear"):
            dev.clear_fault()
        with pytest.raises(EstopLatched, match="UPLOAD_BEGIN refused"):
            dev.upload(constant_rate_table(40))
        st = dev.status()
        assert st.state == g.State.FAULT and st.fault_bits == g.Fault.ESTOP
    rc, out, _err = uktool("estop", "--clear", "--port", bot.url)
    assert rc == 0 and out.strip() == f"{bot.url}: state READY, faults none"
    bot.power_cycle(LATCH_CLEAR)
    with Device.open(bot.url) as dev:
        st = dev.status()
        assert st.state == g.State.READY and st.fault_bits == 0
        assert st.table_crc32 == dev.upload(TABLE).crc32  # the table stayed through it all


def test_estop_while_receiving_and_while_driving_latches(bot):
    with Device.open(bot.url) as dev:
        dev.upload(TABLE)
        dev.request(g.UploadBegin(200, 0))
        assert dev.status().state == g.State.RECEIVING
        dev.estop()
    bot.power_cycle(LATCH_SET)
    with Device.open(bot.url) as dev:
        st = dev.status()
        assert (st.state, st.fault_bits) == (g.State.FAULT, g.Fault.ESTOP)
        assert st.table_len == len(TABLE)  # the staged upload dropped, the stored table kept
        assert dev.estop_clear().state == g.State.READY
        dev.drive(g.DriveMode.PWM, 400, 400, 2000)
        assert dev.status().state == g.State.DRIVING
        dev.estop()
    bot.power_cycle(LATCH_SET)
    with Device.open(bot.url) as dev:
        with pytest.raises(EstopLatched, match="DRIVE refused"):
            dev.drive(g.DriveMode.PWM, 100, 100, 100)
        assert dev.estop_clear().state == g.State.READY


@pytest.mark.parametrize(
    ("damage", "latched"),
    [("blank", False), ("clear", False), ("state byte", True), ("mark byte", True)],
)
def test_a_damaged_latch_reads_as_latched(target, tmp_path, damage, latched):
    state = {"blank": 0xFF, "clear": LATCH_CLEAR, "state byte": 0x37, "mark byte": LATCH_CLEAR}
    mark = {"blank": 0xFF, "mark byte": 0xF0}.get(damage, LATCH_MARK)
    image = bytearray(b"\xff" * 1024)
    image[LATCH_ADDR : LATCH_ADDR + 2] = bytes((state[damage], mark))
    doc = {"format": "uktool-emulator-state", "version": 1, "table_hex": None, "params": {}}
    if damage != "blank":  # the twin's field: absent, false, or anything else (latched)
        doc["estop_latched"] = {"clear": False, "state byte": "yes", "mark byte": None}[damage]
    (tmp_path / "emu.json").write_text(json.dumps(doc))
    b = Bot(target, tmp_path, eeprom=bytes(image))
    try:
        with Device.open(b.url) as dev:
            st = dev.status()
        assert (st.state == g.State.FAULT and st.fault_bits == g.Fault.ESTOP) == latched
        assert st.state == (g.State.FAULT if latched else g.State.IDLE)
    finally:
        b.close()


def test_link_timeout_warning_rules():
    assert (
        is_serial_port("/dev/ttyACM0") and is_serial_port("COM3") and is_serial_port("/dev/pts/4")
    )
    for url in ("emu://", "emu://a?state=none", "socket://127.0.0.1:5000", "faulty://?inner=x"):
        assert not is_serial_port(url)
        assert link_timeout_warning(url, 0) is None
    assert link_timeout_warning("/dev/ttyACM0", 500) is None
    text = link_timeout_warning("/dev/ttyACM0", 0)
    assert text is not None and "\n" not in text
    assert "keeps driving if the cable is pulled" in text
    assert "`uktool config set link_timeout_ms 500`" in text


def test_upload_and_run_warn_once_on_a_pty_and_not_on_emu(tmp_path):
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    from uktool.sim.avr import AvrRobot, build, default_firmware

    build()
    with AvrRobot(default_firmware(), eeprom_path=tmp_path / "ee.bin", pty=True) as robot:
        assert is_serial_port(robot.url)
        with Device.open(robot.url, boot_wait_s=0) as dev:
            dev.upload(constant_rate_table(20))
            err = io.StringIO()
            preflight(dev, "RUN", err)
            assert err.getvalue().count("link_timeout_ms is 0") == 1
        rc, _out, err_text = uktool("run", "--port", robot.url, "--countdown", "0")
        assert rc == 0, err_text
        warnings = [ln for ln in err_text.splitlines() if "link_timeout_ms is 0" in ln]
        assert warnings == [link_timeout_warning(robot.url, 0)]
        with Device.open(robot.url, boot_wait_s=0) as dev:
            dev.param_set("link_timeout_ms", 500)
            err = io.StringIO()
            preflight(dev, "RUN", err)
            assert err.getvalue() == ""
            dev.estop()
            with pytest.raises(DeviceError, match=r"RUN refused .*estop --clear"):
                preflight(dev, "RUN", err)
    with Device.open(f"emu://warn?realtime=0&state={tmp_path / 'emu.json'}") as dev:
        err = io.StringIO()
        preflight(dev, "UPLOAD", err)
        assert err.getvalue() == ""  # no cable to pull
