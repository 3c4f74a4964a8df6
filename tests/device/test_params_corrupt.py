"""PARAMS_CORRUPT (issue 13, item 4), on both targets: a device whose stored parameters failed
their check at boot runs on defaults, which for a robot that needs polarity bits is positive
feedback. The host refuses to run it and names `uktool config restore`; a restore writes every
value, the device clears the bit, and the robot runs again."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.conftest import start_robot
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.trajectory.standstill import table_of_size
from uktool.wire import generated as g

SAVED = {"polarity": 3, "kp": 300_000}


# Damage the stored parameters the way a bad EEPROM (or a foreign write) would.
def corrupt(target: str, workdir: Path, name: str) -> None:
    if target == "python":
        path = workdir / f"emu-{name}.json"
        doc = json.loads(path.read_text())
        doc["params"]["kp"] = -1  # out of range: the emulator's check fails
        path.write_text(json.dumps(doc))
        return
    path = workdir / f"eeprom-{name}.bin"
    image = bytearray(path.read_bytes())
    for slot in (0, 56):  # both parameter slots (firmware/src/core/store.h): CRC fails in each
        if image[slot] == ord("U"):
            image[slot + 10] ^= 0x40
    path.write_bytes(bytes(image))


def test_the_host_refuses_to_run_on_corrupt_parameters_until_they_are_restored(
    target, tmp_path: Path
):
    from uktool.cli import cli

    backup = tmp_path / "backup.json"
    with start_robot(target, tmp_path, name="pc") as robot:
        with Device.open(robot.url) as dev:
            for name, value in SAVED.items():
                dev.param_set(name, value)
            dev.upload(table_of_size(60), force=True)
        out = CliRunner().invoke(cli, ["config", "backup", str(backup), "--port", robot.url])
        assert out.exit_code == 0, out.output
    corrupt(target, tmp_path, "pc")
    with start_robot(target, tmp_path, name="pc") as robot:
        with Device.open(robot.url) as dev:
            st = dev.status()
            assert st.fault_bits & g.Fault.PARAMS_CORRUPT
            assert dev.param_get("polarity") == 0  # the defaults
            with pytest.raises(DeviceError, match=r"PARAMS_CORRUPT.*uktool config restore"):
                dev.run()
            assert dev.status().state == g.State.READY  # nothing was started
        out = CliRunner().invoke(cli, ["run", "--port", robot.url, "--countdown", "0"])
        assert isinstance(out.exception, DeviceError), out.output  # exit status 3 from main
        assert "uktool config restore" in str(out.exception)
        out = CliRunner().invoke(cli, ["config", "restore", str(backup), "--port", robot.url])
        assert out.exit_code == 0, out.output
        with Device.open(robot.url) as dev:
            assert not dev.status().fault_bits & g.Fault.PARAMS_CORRUPT
            assert {n: dev.param_get(n) for n in SAVED} == SAVED
            dev.run()
            dev.stop()
