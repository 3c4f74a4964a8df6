"""A device that restarts mid-upload or mid-run (its RESET pin, a brown-out, the watchdog): the
host says so in one line naming what was lost, and the next command works again.

Reset triggers: emu:// `Serial.reset_device()`; simavr `AvrRobot.reset()` (SIGUSR1 → avr_reset)."""

from __future__ import annotations

import pytest

from tests.protocol.test_targets import constant_table
from tests.reliability.conftest import Rig, motors_off_since
from uktool.device.session import Device, DeviceReset
from uktool.trajectory.standstill import table_of_size
from uktool.wire import generated as g
from uktool.wire.codec import Deframer


# Reset the robot behind an open Device.
def reset(rig: Rig, dev: Device) -> None:
    if rig.target == "python":
        dev.stream.reset_device()
    else:
        rig.harness.reset()


def test_reset_mid_upload_is_reported_and_the_next_command_recovers(rig_factory):
    old, new = table_of_size(100), table_of_size(400)
    with rig_factory() as rig, Device.open(rig.url) as dev:
        kept = dev.upload(old, force=True)
        fired = []

        def on_progress(done: int, total: int) -> None:
            if done >= 116 and not fired:  # two chunks stored, the rest on its way
                fired.append(done)
                reset(rig, dev)

        with pytest.raises(DeviceReset) as exc:
            dev.upload(new, progress=on_progress)
        msg = str(exc.value)
        assert "\n" not in msg and "restarted during the upload" in msg
        assert f"keeps its previous table (100 bytes, CRC 0x{kept.crc32:08X})" in msg, msg
        st = dev.status()  # the next command: a new session, the old table still there
        assert (st.state, st.table_len, st.table_crc32) == (g.State.READY, 100, kept.crc32)
        again = dev.upload(new)
        assert not again.skipped and dev.status().table_len == len(new)


def test_reset_mid_run_is_reported_motors_off_and_the_next_run_works(rig_factory):
    with rig_factory() as rig, Device.open(rig.url) as dev:
        dev.request(g.ParamDefaults())
        dev.upload(constant_table(3000))
        crc = dev.run()
        seen = 0
        with pytest.raises(DeviceReset) as exc:
            for msg in dev.messages():
                if isinstance(msg, g.Telemetry):
                    seen += 1
                    assert msg.left_pwm != 0 or seen < 5
                    if seen == 30:
                        reset(rig, dev)
                    assert seen < 1000, "the reset was not noticed"
        assert "restarted during the run" in str(exc.value)
        assert "motors are off" in str(exc.value)
        if rig.target == "python":
            assert Rig.emu(dev).duty == (0.0, 0.0)
        st = dev.status()
        assert (st.state, st.table_crc32) == (g.State.READY, crc)
        dev.run(crc)  # the next command works: a new session, the same table
        assert dev.status().state == g.State.RUNNING
        dev.stop()
    if rig.target == "avr":
        truth, stats = rig.finish()
        assert stats["resets"] == 1
        assert motors_off_since(truth) is not None


def test_cli_reports_a_reset_in_one_line(tmp_path, capsys):
    # the emulator restarts after the first UPLOAD_DATA chunk: a one-line error, exit status 3
    from uktool.cli import main

    url = f"emu://cli?realtime=0&state={tmp_path}/e.json"
    (tmp_path / "t.ukt").write_bytes(table_of_size(400))
    with Device.open(url) as dev:
        dev.upload(table_of_size(42))
    import uktool.sim.protocol_emu as pe

    original = pe.Serial.write
    fired = []

    def write(self, data):
        n = original(self, data)
        sent = {f.type for f in Deframer().feed(bytes(data))}
        if g.MsgType.UPLOAD_DATA in sent and not fired:  # the upload's first chunk is out
            fired.append(True)
            self.reset_device()
        return n

    pe.Serial.write = write
    try:
        with pytest.raises(SystemExit) as exc:
            main(["upload", str(tmp_path / "t.ukt"), "--port", url])
    finally:
        pe.Serial.write = original
    # (the progress bar leaves its line open: the error follows it on the same line)
    err = [
        ln[ln.index("uktool: ") :]
        for ln in capsys.readouterr().err.splitlines()
        if "uktool: " in ln
    ]
    assert exc.value.code == 3 and len(err) == 1
    assert "the device restarted during the upload" in err[0], err
    assert "keeps its previous table (42 bytes" in err[0], err


# Before the firmware sent a lone 0x00 ahead of EVENT BOOT, the tail of the frame a reset cut short
# swallowed BOOT at the host's deframer: lost after 8 of 10 resets mid-run on simavr.
def test_event_boot_reaches_the_host_after_a_reset_mid_run(rig_factory):
    # about half of the resets land while a TELEMETRY frame is on the line: ten resets
    with rig_factory() as rig, Device.open(rig.url) as dev:
        dev.request(g.ParamDefaults())
        dev.upload(constant_table(3000))
        lost = 0
        for _ in range(10):
            dev.hello()
            boots = dev.link.boots_seen
            dev.run()
            dev.link.poll(0.2)  # telemetry streaming at 100 Hz
            reset(rig, dev)
            dev.link.poll(0.4)
            lost += dev.link.boots_seen == boots
        print(f"figure: EVENT BOOT lost after {lost} of 10 resets mid-run")
        assert lost == 0, f"EVENT BOOT lost after {lost} of 10 resets"
