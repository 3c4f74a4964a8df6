"""Power loss during an upload and its commit, on the firmware under simavr.

The robot holds table A. An upload of table B starts and the simulation is stopped after the K-th
EEPROM byte write (uk_sim --stop-after-eeprom-writes K: the harness saves the EEPROM as it is at
that instant, exactly what a power cut between two byte writes leaves). The robot is then powered
up again from the saved EEPROM and must boot holding A or B, valid (STATUS names one of them and
TABLE_CORRUPT is not raised), for every K from the first staged byte to the last write of the
commit. The CI run stops at 16 points (every write of the commit and a spread over the staging);
the slow run at every one of the upload's writes (>= 100)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.conftest import avr_unavailable
from uktool.device.session import Device, DeviceReset
from uktool.errors import DeviceError
from uktool.trajectory.standstill import table_of_size
from uktool.wire import generated as g
from uktool.wire.crc import table_crc32

pytestmark = pytest.mark.avr
OLD, NEW = table_of_size(60), table_of_size(102)  # NEW: 102 staged bytes + the commit's writes


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    """An EEPROM image holding OLD, and the number of EEPROM writes an upload of NEW makes."""
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    from uktool.sim.avr import build

    build()
    work = tmp_path_factory.mktemp("power")
    image = work / "old.bin"
    boot(image, upload=OLD)
    probe = work / "probe.bin"
    shutil.copy(image, probe)
    writes = boot(probe, upload=NEW)[1]
    assert writes >= len(NEW) + 1, writes  # every staged byte, then the slot switch
    return image, writes


# Power up from `image` (uploading `upload` if given); returns (STATUS, EEPROM writes made).
def boot(
    image: Path, upload: bytes | None = None, stop_after: int | None = None
) -> tuple[g.Status | None, int]:
    from uktool.sim.avr import AvrRobot, default_firmware

    robot = AvrRobot(
        default_firmware(), eeprom_path=image, stop_after_eeprom_writes=stop_after, pty=True
    )  # closing a pty is immediate (pyserial waits 0.3 s on a socket)
    status = None
    with robot:
        try:
            with Device.open(robot.url, boot_wait_s=0) as dev:
                if upload is not None:
                    dev.upload(upload, force=True)
                status = dev.status()
        except DeviceError:
            if stop_after is None:
                raise
        if stop_after is not None and status is None:  # the harness cut the power
            robot.wait(10.0)
    return status, robot.stats()["eeprom_writes"]


# Cut the power at each point, power up again, and check the table the robot boots with.
def check_points(prepared, tmp_path: Path, points: list[int], table: bytes) -> dict[str, int]:
    image, _writes = prepared
    old, new = (len(OLD), table_crc32(OLD)), (len(table), table_crc32(table))
    seen = {"old": 0, "new": 0}
    for k in points:
        cut = tmp_path / f"cut-{k}.bin"
        shutil.copy(image, cut)
        boot(cut, upload=table, stop_after=k)
        status, _ = boot(cut)
        held = (status.table_len, status.table_crc32)
        assert held in (old, new), f"cut after write {k}: device holds {held}"
        assert not status.fault_bits & g.Fault.TABLE_CORRUPT, f"cut after write {k}"
        assert status.state == g.State.READY, f"cut after write {k}"
        seen["old" if held == old else "new"] += 1
    return seen


def test_power_cut_at_every_write_of_an_upload_and_its_commit(prepared, tmp_path):
    _image, writes = prepared
    points = list(range(1, writes + 1))
    assert len(points) >= 100
    seen = check_points(prepared, tmp_path, points, NEW)
    print(
        f"figure: power cut after each of the {writes} EEPROM writes of a {len(NEW)}-byte "
        f"upload: boots with the old table {seen['old']}, the new {seen['new']}, neither 0"
    )
    assert seen["new"] >= 1 and seen["old"] >= len(NEW)  # staging never touches the old table


@pytest.mark.slow
def test_power_cut_at_random_points_of_large_uploads(prepared, tmp_path):
    import random

    rng = random.Random(5)
    big = table_of_size(440)
    points = sorted(rng.sample(range(1, len(big) + 20), 200))
    seen = check_points(prepared, tmp_path, points, big)
    print(
        f"figure: power cut at {len(points)} random points of a {len(big)}-byte upload: "
        f"old {seen['old']}, new {seen['new']}, neither 0"
    )


# ---- parameters (issue 13, item 4): two slots, the switch the last byte ------------------------

OLD_PARAMS = {
    "polarity": 3,
    "kp": 300_000,
    "stall_time_ms": 900,
}  # polarity bits: inverted encoders


# Power up from `image`, run `act(dev)` (cut after `stop_after` EEPROM writes if given); returns
# (STATUS and every parameter, or None when the power was cut; EEPROM writes made).
def with_params(
    image: Path, act=None, stop_after: int | None = None
) -> tuple[tuple[g.Status, dict[str, int]] | None, int]:
    from uktool.sim.avr import AvrRobot, default_firmware

    robot = AvrRobot(
        default_firmware(), eeprom_path=image, stop_after_eeprom_writes=stop_after, pty=True
    )
    seen = None
    with robot:
        try:
            with Device.open(robot.url, boot_wait_s=0) as dev:
                if act is not None:
                    act(dev)
                try:
                    seen = (dev.status(), dev.params())
                except DeviceReset:  # this power-up's EVENT BOOT came after the HELLO (load)
                    seen = (dev.status(), dev.params())
        except DeviceError:
            if stop_after is None:
                raise
        if stop_after is not None and seen is None:
            robot.wait(10.0)
    return seen, robot.stats()["eeprom_writes"]


@pytest.fixture(scope="module")
def params_image(tmp_path_factory):
    """An EEPROM image whose parameters are OLD_PARAMS (saved twice over, so both slots hold a
    block), and the defaults."""
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    from uktool.sim.avr import build

    build()
    image = tmp_path_factory.mktemp("params") / "params.bin"

    def setup(dev: Device) -> None:
        for name, value in OLD_PARAMS.items():
            dev.param_set(name, value)

    (status, values), _ = with_params(image, setup)
    assert not status.fault_bits & g.Fault.PARAMS_CORRUPT
    defaults = {p[1]: p[6] for p in g.PARAMS}
    assert values == {**defaults, **OLD_PARAMS}
    return image, values, defaults


# Cut the power after each EEPROM write of `act`; every boot must find the old or the new values.
def cut_everywhere(params_image, tmp_path: Path, act, new: dict[str, int]) -> tuple[int, int]:
    image, old, _defaults = params_image
    probe = tmp_path / "probe.bin"
    for attempt in range(2):
        shutil.copy(image, probe)
        try:
            (_, values), writes = with_params(probe, act)
            break
        except DeviceReset:  # an EVENT BOOT seen after the HELLO on a loaded host: once more
            print(f"probe attempt {attempt + 1}: device reported a restart; probing again")
    else:
        raise AssertionError("the probe never completed without a device restart")
    assert values == new
    assert writes >= 3, writes
    seen_new = 0
    for k in range(1, writes + 1):
        cut = tmp_path / f"cut-{k}.bin"
        shutil.copy(image, cut)
        with_params(cut, act, stop_after=k)
        (status, values), _ = with_params(cut)
        assert not status.fault_bits & g.Fault.PARAMS_CORRUPT, f"cut after write {k}"
        assert values in (old, new), f"cut after write {k}: {values}"
        if k < writes:
            assert values == old, f"cut after write {k}: the switch is the last write"
        seen_new += values == new
    return writes, seen_new


def test_power_cut_at_every_write_of_a_param_set_keeps_every_parameter(params_image, tmp_path):
    _image, old, _ = params_image
    writes, seen_new = cut_everywhere(
        params_image, tmp_path, lambda dev: dev.param_set("kp", 123_456), {**old, "kp": 123_456}
    )
    print(
        f"figure: power cut after each of the {writes} EEPROM writes of a PARAM_SET: boots "
        f"with PARAMS_CORRUPT 0 times, the old values {writes - seen_new}, the new {seen_new}"
    )


def test_power_cut_at_every_write_of_param_defaults_keeps_every_parameter(params_image, tmp_path):
    _image, _old, defaults = params_image
    writes, seen_new = cut_everywhere(
        params_image, tmp_path, lambda dev: dev.request(g.ParamDefaults()), defaults
    )
    print(
        f"figure: power cut after each of the {writes} EEPROM writes of PARAM_DEFAULTS: boots "
        f"with PARAMS_CORRUPT 0 times, the old values {writes - seen_new}, the new {seen_new}"
    )
