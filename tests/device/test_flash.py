"""`uktool flash` against a fake avrdude (and a fake make) on PATH that record their arguments.

The fake avrdude parses the Intel HEX it is given, so the byte count uktool reports is the file's;
its failure modes print the messages avrdude 7.1 prints for them. uktool.source_tree is pointed at
a temporary package (firmware_images/) and a temporary checkout (firmware/ beside host/uktool/)."""

from __future__ import annotations

import json
import os
import stat
import sys
from pathlib import Path

import pytest

import uktool.source_tree
from tests.inprocess import invoke

FAKE_AVRDUDE = r"""
import json, os, sys, time
args = sys.argv[1:]
time.sleep(float(os.environ.get("FAKE_SLEEP", "0")))  # a real Uno takes about a minute
with open(os.environ["FAKE_LOG"], "a") as f:
    f.write(json.dumps(["avrdude", *args]) + "\n")
mode = os.environ.get("FAKE_MODE", "ok")
port = args[args.index("-P") + 1]
msgs = {
    "busy": f'avrdude OS error: cannot open port {port}: Device or resource busy\n',
    "denied": f'avrdude OS error: cannot open port {port}: Permission denied\n',
    "nosync": "".join(f"avrdude warning: attempt {i} of 10: not in sync: resp=0x00\n"
                      for i in range(1, 11)),
    "stk500v2": "avrdude error: stk500v2_getsync(): timeout communicating with programmer\n",
    "signature": "avrdude: Device signature = 0x1e9801\navrdude error: Yikes!  Invalid device "
                 "signature.\n",
    "verify": "avrdude error: verification mismatch\n",
    "odd": "avrdude error: something nobody expected\n",
}
if mode != "ok":
    sys.stderr.write(msgs[mode] + "\navrdude done.  Thank you.\n")
    sys.exit(1)
spec = args[args.index("-U") + 1]
path = spec[len("flash:w:"):-2]
size = 0
for line in open(path):
    line = line.strip()
    if line.startswith(":") and line[7:9] == "00":
        size += int(line[1:3], 16)
sys.stderr.write(f"avrdude: writing {size} bytes flash ...\navrdude: {size} bytes of flash "
                 f"written\navrdude: verifying flash memory ...\navrdude: {size} bytes of flash "
                 "verified\n\navrdude done.  Thank you.\n")
"""

FAKE_MAKE = r"""
import json, os, sys, shutil
args = sys.argv[1:]
with open(os.environ["FAKE_LOG"], "a") as f:
    f.write(json.dumps(["make", *args]) + "\n")
if os.environ.get("FAKE_MAKE_FAIL"):
    sys.stderr.write("src/app.cpp:1:1: error: expected declaration\n")
    sys.exit(2)
fw, board = args[args.index("-C") + 1], args[-1]
out = os.path.join(fw, "build", board)
os.makedirs(out, exist_ok=True)
shutil.copy(os.environ["FAKE_HEX"], os.path.join(out, "firmware.hex"))
"""

# Two data records of 16 and 4 bytes and the end record: 20 bytes of flash.
HEX = ":100000000C94BF000C94EB000C94EB000C94EB00F0\n:040010000C94EB0011\n:00000001FF\n"


def _script(path: Path, body: str) -> None:
    path.write_text(f"#!{sys.executable}\n{body}")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)


@pytest.fixture
def fake(tmp_path, monkeypatch):
    """A PATH holding only fake avrdude, make and avr-gcc; returns a reader of their calls."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    _script(bin_dir / "avrdude", FAKE_AVRDUDE)
    _script(bin_dir / "make", FAKE_MAKE)
    _script(bin_dir / "avr-gcc", "")
    (tmp_path / "src.hex").write_text(HEX)
    log = tmp_path / "calls.jsonl"
    monkeypatch.setenv("PATH", str(bin_dir))
    monkeypatch.setenv("FAKE_LOG", str(log))
    monkeypatch.setenv("FAKE_HEX", str(tmp_path / "src.hex"))
    monkeypatch.delenv("UKTOOL_PORT", raising=False)
    for image in ("uno", "nano", "mega"):
        (tmp_path / "pkg" / "firmware_images" / image).mkdir(parents=True)
        (tmp_path / "pkg" / "firmware_images" / image / "firmware.hex").write_text(HEX)
    (tmp_path / "pkg" / "firmware_images" / "manifest.json").write_text("{}")
    (tmp_path / "firmware").mkdir()
    (tmp_path / "firmware" / "Makefile").write_text("")
    (tmp_path / "host" / "uktool").mkdir(parents=True)
    monkeypatch.setattr(uktool.source_tree, "SOURCE_ROOT", tmp_path)
    monkeypatch.setattr(uktool.source_tree, "FIRMWARE_DIR", tmp_path / "firmware")
    monkeypatch.setattr(uktool.source_tree, "PACKAGED_IMAGES", tmp_path / "pkg" / "firmware_images")

    def calls() -> list[list[str]]:
        return [json.loads(x) for x in log.read_text().splitlines()] if log.exists() else []

    calls.bin_dir = bin_dir
    calls.tmp = tmp_path
    return calls


run = invoke  # `uktool ARGS` in-process: (exit status, stdout, stderr)


# The value after `flag` in a recorded command line.
def opt(cmd: list[str], flag: str) -> str:
    return cmd[cmd.index(flag) + 1]


@pytest.mark.parametrize(
    "board, part, programmer, baud, erase_off",
    [
        ("uno", "atmega328p", "arduino", "115200", False),
        ("nano", "atmega328p", "arduino", "115200", False),
        ("nano-old", "atmega328p", "arduino", "57600", False),
        ("mega", "atmega2560", "wiring", "115200", True),
    ],
)
def test_packaged_image_is_flashed_with_avrdude_only(
    fake, capsys, board, part, programmer, baud, erase_off
):
    os.remove(fake.bin_dir / "make")
    os.remove(fake.bin_dir / "avr-gcc")
    code, out, err = run(capsys, "flash", "--board", board, "--port", "/dev/ttyUSB7")
    assert code == 0, err
    (avrdude,) = fake()
    image = "nano" if board == "nano-old" else board  # the old bootloader takes the same image
    assert opt(avrdude, "-p") == part and opt(avrdude, "-c") == programmer
    assert opt(avrdude, "-b") == baud and opt(avrdude, "-P") == "/dev/ttyUSB7"
    assert ("-D" in avrdude) is erase_off
    assert "-V" not in avrdude  # avrdude verifies unless told not to
    hex_file = fake.tmp / "pkg" / "firmware_images" / image / "firmware.hex"
    assert opt(avrdude, "-U") == f"flash:w:{hex_file}:i"
    assert f"flashing {hex_file} (packaged)" in out
    assert "flashed and verified 20 bytes on /dev/ttyUSB7" in out


def test_from_source_builds_in_the_checkout_then_flashes(fake, capsys):
    code, out, err = run(
        capsys, "flash", "--board", "nano-old", "--port", "/dev/ttyUSB7", "--from-source"
    )
    assert code == 0, err
    make, avrdude = fake()
    assert make == ["make", "-s", "-C", str(fake.tmp / "firmware"), "nano"]
    built = fake.tmp / "firmware" / "build" / "nano" / "firmware.hex"
    assert opt(avrdude, "-U") == f"flash:w:{built}:i" and opt(avrdude, "-b") == "57600"
    assert "building the firmware from source: make -s -C" in err
    assert f"flashing {built} (built from source)" in out


def test_from_source_without_a_source_tree_says_so(fake, capsys):
    os.remove(fake.tmp / "firmware" / "Makefile")
    code, _, err = run(capsys, "flash", "--board", "uno", "--port", "/dev/ttyUSB0", "--from-source")
    assert code == 2 and fake() == []
    assert "--from-source: needs the uktool source tree (firmware/ beside host/)" in err
    assert len(err.strip().splitlines()) == 1


def test_checkout_without_packaged_images_flashes_its_build_or_says_how(fake, capsys, monkeypatch):
    monkeypatch.setattr(uktool.source_tree, "PACKAGED_IMAGES", fake.tmp / "none")
    code, _, err = run(capsys, "flash", "--board", "uno", "--port", "/dev/ttyUSB0")
    built = fake.tmp / "firmware" / "build" / "uno" / "firmware.hex"
    assert code == 1 and fake() == []
    assert f"no firmware image {built} in this checkout: build it with `uktool flash " in err
    built.parent.mkdir(parents=True)
    built.write_text(HEX)
    code, out, err = run(capsys, "flash", "--board", "uno", "--port", "/dev/ttyUSB0")
    assert code == 0, err
    assert f"flashing {built} (the checkout's build)" in out


def test_given_hex_is_flashed_without_building(fake, capsys):
    code, _, _ = run(
        capsys, "flash", "--board", "uno", "-p", "/dev/ttyACM0", "--hex", str(fake.tmp / "src.hex")
    )
    assert code == 0
    (avrdude,) = fake()
    assert opt(avrdude, "-U") == f"flash:w:{fake.tmp / 'src.hex'}:i"


def test_dry_run_prints_the_avrdude_command_with_the_packaged_image(fake, capsys):
    code, out, _ = run(capsys, "flash", "--board", "mega", "-p", "/dev/ttyACM1", "--dry-run")
    assert code == 0 and fake() == []
    image = fake.tmp / "pkg" / "firmware_images" / "mega" / "firmware.hex"
    assert out == (
        f"avrdude -p atmega2560 -c wiring -P /dev/ttyACM1 -b 115200 -D -U flash:w:{image}:i\n"
    )
    code, out, _ = run(capsys, "flash", "--board", "uno", "--dry-run", "--from-source")
    make_line, avrdude_line = out.strip().splitlines()
    assert code == 0 and make_line == f"make -s -C {fake.tmp / 'firmware'} uno"
    assert avrdude_line.startswith("avrdude -p atmega328p -c arduino -P PORT -b 115200 -U")


@pytest.mark.parametrize(
    "missing, expected",
    [
        ("avrdude", "avrdude not found: install it (Debian/Ubuntu: apt-get install avrdude"),
        ("image", "packaged firmware image {image} is missing: reinstall uktool"),
        ("avr-gcc", "--from-source: avr-gcc not found: install the AVR toolchain"),
    ],
)
def test_dry_run_fails_when_it_could_not_flash(fake, capsys, missing, expected):
    image = fake.tmp / "pkg" / "firmware_images" / "uno" / "firmware.hex"
    os.remove(image if missing == "image" else fake.bin_dir / missing)
    extra = ["--from-source"] if missing == "avr-gcc" else []
    code, out, err = run(
        capsys, "flash", "--board", "uno", "-p", "/dev/ttyACM0", "--dry-run", *extra
    )
    assert code == 1 and out == "" and fake() == []
    assert expected.format(image=image) in err and len(err.strip().splitlines()) == 1


def test_board_is_told_by_the_usb_id(fake, capsys, monkeypatch):
    from uktool.device.ports import PortInfo

    ports = [PortInfo("/dev/ttyACM0", 0x2341, 0x0042, "Arduino Mega 2560 R3", True)]
    monkeypatch.setattr("uktool.device.ports.list_ports", lambda: ports)
    code, _, err = run(capsys, "flash")
    assert code == 0, err
    assert opt(fake()[-1], "-c") == "wiring" and opt(fake()[-1], "-P") == "/dev/ttyACM0"
    ports[0] = PortInfo("/dev/ttyUSB0", 0x1A86, 0x7523, "CH340 USB-serial", True)
    code, _, err = run(capsys, "flash")
    assert code == 2 and "cannot tell which board is on /dev/ttyUSB0" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    "mode, board, expected",
    [
        ("busy", "uno", "/dev/ttyUSB7 is busy (another program holds it)"),
        ("denied", "uno", "permission denied; add yourself to the dialout group"),
        (
            "nosync",
            "nano",
            "bootloader did not answer; an older Nano (or clone) needs --board "
            "nano-old (57600 baud)",
        ),
        ("nosync", "nano-old", "needs --board nano (115200 baud)"),
        ("nosync", "uno", "a clone with the old bootloader needs --board nano-old (57600 baud)"),
        (
            "stk500v2",
            "mega",
            "Arduino Mega 2560 (stk500v2 bootloader, 115200 baud) bootloader did not answer",
        ),
        ("signature", "uno", "the chip is not an atmega328p (signature 0x1e9801)"),
        ("verify", "uno", "verification failed"),
        (
            "odd",
            "uno",
            "avrdude failed on /dev/ttyUSB7: avrdude error: something nobody expected; likely "
            "causes: the wrong --board or bootloader (a Nano or a clone with the old bootloader "
            "needs --board nano-old (57600 baud); ",
        ),
        ("odd", "uno", "the port busy (close serial monitors), no permission (add yourself"),
    ],
)
def test_avrdude_failures_become_one_clear_line(fake, capsys, monkeypatch, mode, board, expected):
    monkeypatch.setenv("FAKE_MODE", mode)
    code, _, err = run(capsys, "flash", "--board", board, "--port", "/dev/ttyUSB7")
    assert code == 3
    assert expected in err
    assert len(err.strip().splitlines()) == 1 and err.startswith("uktool: ")


def test_missing_avrdude_is_named(fake, capsys):
    os.remove(fake.bin_dir / "avrdude")
    code, _, err = run(capsys, "flash", "--board", "uno", "--port", "/dev/ttyUSB0")
    assert code == 1 and "avrdude not found: install it" in err


def test_build_failure_is_reported_with_the_compiler_line(fake, capsys, monkeypatch):
    monkeypatch.setenv("FAKE_MAKE_FAIL", "1")
    code, _, err = run(
        capsys, "flash", "--board", "nano", "--port", "/dev/ttyUSB0", "--from-source"
    )
    assert code == 1 and "firmware build failed" in err and "expected declaration" in err
    assert [c[0] for c in fake()] == ["make"]


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--port", "emu://"], "flash needs a serial device"),
        (["--port", "socket://127.0.0.1:5000"], "flash needs a serial device"),
        (["--port", "/dev/ttyUSB0", "--hex", "nowhere.hex"], "--hex nowhere.hex: no such file"),
    ],
)
def test_bad_arguments_are_refused_before_anything_runs(fake, capsys, args, expected):
    code, _, err = run(capsys, "flash", "--board", "uno", *args)
    assert code == 2 and expected in err
    assert fake() == []


def test_real_avrdude_on_a_missing_port_is_diagnosed(tmp_path, capsys, monkeypatch):
    import shutil

    if shutil.which("avrdude") is None:
        pytest.skip("avrdude not installed (Debian: apt-get install avrdude)")
    (tmp_path / "fw.hex").write_text(HEX)
    monkeypatch.delenv("UKTOOL_PORT", raising=False)
    code, _, err = run(
        capsys,
        "flash",
        "--board",
        "uno",
        "--port",
        str(tmp_path / "ttyNONE"),
        "--hex",
        str(tmp_path / "fw.hex"),
    )
    assert code == 3
    assert f"{tmp_path / 'ttyNONE'}: no such port; is the board plugged in?" in err


def test_driver_choices_are_the_protocols():
    from uktool.commands.flash import DRIVERS
    from uktool.wire.generated import PARAM_VALUES

    assert tuple(PARAM_VALUES["driver"]) == DRIVERS


@pytest.mark.parametrize("driver", ["tb6612fng", "pwm_dir"])
def test_driver_is_stored_on_the_device_after_flashing(fake, capsys, tmp_path, driver):
    import threading

    from uktool.sim.emulator import SimDevice
    from uktool.sim.options import options_from_pairs
    from uktool.sim.server import PtyEndpoint, serve
    from uktool.wire.generated import PARAM_VALUES

    endpoint = PtyEndpoint()  # a tty path, as a real board's port is
    device = SimDevice(options_from_pairs([], name="flash", source="test"), tmp_path / "emu.json")
    stop = threading.Event()
    server = threading.Thread(target=serve, args=(device, endpoint, stop.is_set), daemon=True)
    server.start()
    try:
        code, out, err = run(
            capsys, "flash", "--board", "uno", "-p", endpoint.url, "--driver", driver
        )
        assert code == 0, err
        assert f"driver = {driver}, stored in the device's parameters" in out
        code, out, err = run(capsys, "config", "get", "driver", "--port", endpoint.url)
        assert code == 0, err
    finally:
        stop.set()
        server.join(5)
    assert [c[0] for c in fake()] == ["avrdude"]
    assert out.split()[:3] in (
        ["driver", "=", str(PARAM_VALUES["driver"][driver])],
        ["driver", "=", driver],
    ), out


def test_a_long_flash_shows_a_progress_line_saying_what_it_waits_for(fake, capsys, monkeypatch):
    from uktool import progress

    monkeypatch.setattr(progress, "SHOW_AFTER_S", 0.3)  # (2 s in use; the fake takes 1 s)
    monkeypatch.setattr(progress, "LINE_EVERY_S", 0.3)
    monkeypatch.setenv("FAKE_SLEEP", "1.0")
    code, out, err = run(capsys, "flash", "--board", "uno", "--port", "/dev/ttyUSB7")
    assert code == 0, err
    lines = [ln for ln in err.split("\n") if ln.startswith("\rprogress: ")]
    assert len(lines) >= 2, err  # a line every 0.3 s once 0.3 s have passed (of 1 s or more)
    assert all(
        ln.startswith(
            "\rprogress: flash: avrdude writing and verifying firmware.hex on /dev/ttyUSB7, "
            "about a minute on an Uno ("
        )
        for ln in lines
    ), lines
    assert "progress" not in out
