"""Every command has its port to itself (issue 18, item 2): a serial device is opened exclusively,
an emu:// state is locked by the process that powered it up, and the socket emulators refuse a
second client; each refusal is one line naming the PID and command of the holder."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tty
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.reliability.test_clients import served
from uktool.device.ports import open_stream
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.holders import COMMAND_MAX, render_command

HOLD = Path(__file__).with_name("hold_port.py")


@contextlib.contextmanager
def held(port: str, raw: bool = False) -> Iterator[subprocess.Popen]:
    """Another process holding `port` (a Device session, or the port alone) until the end."""
    args = [sys.executable, str(HOLD), port, *(["raw"] if raw else [])]
    proc = subprocess.Popen(
        args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        line = proc.stdout.readline() if proc.stdout else ""
        assert line == "held\n", (line, proc.stderr.read() if proc.stderr else "")
        yield proc
    finally:
        if proc.stdin:
            proc.stdin.close()
        proc.wait(10)


# The message for `port` held by the hold_port.py process `proc`.
def expected(port: str, proc: subprocess.Popen, raw: bool = False) -> str:
    command = render_command(["python", str(HOLD), port, *(["raw"] if raw else [])])
    return f"{port} is busy (used by PID {proc.pid} `{command}`)"


def test_a_held_serial_device_is_busy_and_the_message_names_the_holder():
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    try:
        with held(path, raw=True) as proc:
            with pytest.raises(DeviceError) as err:
                open_stream(path)
            assert str(err.value) == expected(path, proc, raw=True)
        open_stream(path).close()  # free again once the holder has gone
    finally:
        os.close(master)
        os.close(slave)


def test_a_device_open_elsewhere_without_a_lock_is_named_from_proc():
    # A serial monitor that does not flock: the OS refuses the open with EBUSY (the tty's
    # exclusive mode; root is let through, so the refusal is made here) and /proc names it.
    import errno

    from serial import SerialException

    from uktool.device.ports import open_failure
    from uktool.holders import Holder

    master, slave = os.openpty()
    path = os.ttyname(slave)
    code = (
        f"import os, sys; fd = os.open({path!r}, os.O_RDWR); "
        "print('held', flush=True); sys.stdin.read()"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "held\n"
        said = open_failure(path, SerialException(errno.EBUSY, "could not open port"))
        shown = render_command([sys.executable, "-c", code])
        assert str(said) == f"{path} is busy (used by PID {proc.pid} `{shown}`)"
        assert said.holder == Holder(proc.pid, shown)
        assert shown.startswith("python") and shown.endswith("…")
    finally:
        if proc.stdin:
            proc.stdin.close()
        proc.wait(10)
        os.close(master)
        os.close(slave)


def test_a_second_process_on_the_same_emu_state_is_refused_and_a_dead_ones_lock_is_taken(
    tmp_path,
):
    url = f"emu://lk?realtime=0&state={tmp_path / 'emu-lk.json'}"
    with held(url) as proc:
        with pytest.raises(DeviceError) as err:
            Device.open(url)
        assert str(err.value) == expected(url, proc)
        assert len(render_command(["python", str(HOLD), url])) == COMMAND_MAX  # shortened
        os.kill(proc.pid, signal.SIGKILL)  # its lock file still names it
        proc.wait(10)
        assert str(proc.pid) in (tmp_path / "emu-lk.json.lock").read_text()
        with Device.open(url) as dev:  # the dead process's lock is taken over
            assert dev.status() is not None
    assert (tmp_path / "emu-lk.json.lock").read_text() == ""  # released on close


def test_uktool_emulate_will_not_serve_a_state_another_process_holds(tmp_path):
    state = tmp_path / "emu-lk.json"
    url = f"emu://lk?realtime=0&state={state}"
    with held(url) as proc:
        served_ = subprocess.run(
            [sys.executable, "-m", "uktool", "emulate", "--name", "lk", "--state", str(state)],
            capture_output=True,
            text=True,
            timeout=30,
        )
    assert served_.returncode == 3, served_.stderr
    assert served_.stderr == f"uktool: {expected(url, proc).replace(url, 'emu://lk', 1)}\n"


@pytest.mark.avr
def test_uktool_emulate_avr_will_not_share_its_eeprom_file_with_a_second_simavr(tmp_path):
    eeprom = tmp_path / "eeprom-lk.bin"
    argv = ["-m", "uktool", "emulate", "--target", "avr", "--state", str(eeprom)]
    first = subprocess.Popen(
        [sys.executable, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert first.stdout is not None and first.stdout.readline().startswith("socket://")
        second = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=30)
        shown = render_command([sys.executable, *argv])
        assert second.returncode == 3, second.stderr
        assert second.stderr == (
            f"uktool: EEPROM {eeprom} is busy (used by PID {first.pid} `{shown}`)\n"
        )
    finally:
        first.send_signal(signal.SIGINT)
        assert first.wait(20) == 0
    assert (tmp_path / "eeprom-lk.bin.lock").read_text() == ""  # released when it stops


@pytest.mark.avr
def test_a_simavr_left_running_by_a_killed_emulate_keeps_its_eeprom_locked(tmp_path):
    eeprom = tmp_path / "eeprom-orphan.bin"
    argv = [sys.executable, "-m", "uktool", "emulate", "--target", "avr", "--state", str(eeprom)]
    first = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert first.stdout is not None and first.stdout.readline().startswith("socket://")
    children = Path(f"/proc/{first.pid}/task/{first.pid}/children").read_text().split()
    sim = int(children[0])
    os.kill(first.pid, signal.SIGKILL)  # uk_sim lives on, writing the EEPROM
    first.wait(10)
    try:
        second = subprocess.run(argv, capture_output=True, text=True, timeout=30)
        assert second.returncode == 3, second.stderr
        assert second.stderr.startswith(f"uktool: EEPROM {eeprom} is busy (used by PID {sim} `")
    finally:
        os.kill(sim, signal.SIGTERM)


@pytest.mark.parametrize("target", ["python", pytest.param("avr", marks=pytest.mark.avr)])
def test_a_socket_emulator_refuses_a_second_client_naming_the_first(target, tmp_path):
    with served(target, tmp_path) as url, held(url) as proc:
        with pytest.raises(DeviceError) as err:
            Device.open(url)
        assert str(err.value) == expected(url, proc)
        assert "firmware" not in str(err.value)


def test_a_port_that_does_not_exist_is_said_once_with_the_ports_there_are(capsys, monkeypatch):
    from uktool.cli import main
    from uktool.device import ports

    there = [ports.PortInfo("/dev/ttyACM0", 0x2341, 0x0043, "Arduino Uno", True)]
    monkeypatch.setattr(ports, "list_ports", lambda: there)
    with pytest.raises(SystemExit) as exit_:
        main(["status", "--port", "/dev/ttyNOPE0"])
    err = capsys.readouterr().err
    assert exit_.value.code == 3
    assert err == (
        "uktool: /dev/ttyNOPE0 does not exist; serial ports here: /dev/ttyACM0 (Arduino Uno, "
        "2341:0043) (emu:// is the emulated robot; `uktool ports` lists them)\n"
    )
