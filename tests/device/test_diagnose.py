"""A board that does not answer HELLO is told apart (issue 18, item 3): silence, an echo, another
sketch's text, an Arduino bootloader, the device at another rate; each is one line with the next
step. The boards are fakes on a pty (tests/device/fake_board.py says how real the wrong rate is);
the handshake is shortened to 2 HELLOs and no boot wait, the diagnosis runs in full."""

from __future__ import annotations

import time

import pytest

from tests.device.fake_board import SKETCH_LINE, FakeBoard, resample
from uktool import progress
from uktool.device import session
from uktool.device.session import Device
from uktool.errors import DeviceError

SKETCH = SKETCH_LINE.decode().strip()
CASES = {
    "silent": (
        "silent",
        115200,
        "no bytes at all at any common rate (9600 to 115200 baud): is the board powered and "
        "connected, uktool's firmware flashed (`uktool flash`), and TX/RX not swapped?",
    ),
    "echo": (
        "echo",
        115200,
        "it echoes what uktool sends: a loopback, or a USB-serial adapter with no board behind "
        "it (check that the board is connected and TX/RX are wired to it)",
    ),
    "sketch": (
        "sketch",
        115200,
        f"it prints text at 115200 baud, not uktool frames: another sketch runs there (its "
        f"first line: {SKETCH!r}); flash uktool's firmware with `uktool flash --port PORT`",
    ),
    "sketch at 9600": (
        "sketch",
        9600,
        f"it prints text at 9600 baud, not uktool frames: another sketch runs there (its "
        f"first line: {SKETCH!r}); flash uktool's firmware with `uktool flash --port PORT`",
    ),
    "bootloader": (
        "bootloader",
        115200,
        "the Arduino bootloader answers (STK500 sync) but no uktool firmware runs: flash it "
        "with `uktool flash --port PORT`",
    ),
    "uktool at 9600": ("uktool", 9600, "it answers at 9600 baud, not 115200: use --baud 9600"),
    "uktool at 38400": ("uktool", 38400, "it answers at 38400 baud, not 115200: use --baud 38400"),
}


@pytest.fixture(autouse=True)
def short_handshake(monkeypatch):
    monkeypatch.setattr(session, "HELLO_ATTEMPTS", 2)


@pytest.mark.parametrize("case", list(CASES))
def test_each_kind_of_silent_board_gets_its_own_line(case):
    kind, baud, why = CASES[case]
    with FakeBoard(kind, baud) as board:
        start = time.monotonic()
        with pytest.raises(DeviceError) as err:
            Device.open(board.path, boot_wait_s=0)
        took = time.monotonic() - start
        head = f"no answer to HELLO on {board.path} after 2 tries: "
        assert str(err.value) == head + why.replace("PORT", board.path)
        print(f"figure: {case}: diagnosed in {took:.1f} s (2 HELLOs: 0.5 s)")
        assert took < 10.0, took  # 0.5 s of HELLO, about 0.3 s per probe (1 s at most)
        if kind == "uktool":  # the advice works, and the port's rate was put back meanwhile
            with Device.open(board.path, baud=baud, boot_wait_s=0) as dev:
                assert dev.status() is not None


def test_a_line_printed_once_during_the_boot_wait_is_the_evidence():
    # The board prints at 0.3 s, while uktool waits 0.6 s for a boot.
    with FakeBoard("banner") as board, pytest.raises(DeviceError) as err:
        Device.open(board.path, boot_wait_s=0.6)
    assert str(err.value) == (
        f"no answer to HELLO on {board.path} after 2 tries: "
        + CASES["sketch"][2].replace("PORT", board.path)
    )


def test_the_resampled_line_keeps_bytes_at_the_same_rate_and_garbles_them_at_another():
    text = SKETCH_LINE
    assert resample(text, 9600, 9600) == text
    fast = resample(text, 9600, 115200)  # each 9600 bit lasts 12 bit times at 115200
    assert len(fast) > 0 and fast.count(0) > len(fast) // 2, fast  # framing errors: NULs
    slow = resample(text, 115200, 9600)  # 12 bytes at 115200 are one at 9600
    assert len(slow) <= len(text) // 10 + 2, slow


def test_the_wait_shows_what_it_is_waiting_for(capsys, monkeypatch):
    monkeypatch.setattr(progress, "SHOW_AFTER_S", 0.2)
    monkeypatch.setattr(progress, "LINE_EVERY_S", 0.2)
    shown = progress.StderrProgress(__import__("sys").stderr)
    previous = progress.install(shown)
    try:
        with FakeBoard("silent") as board, pytest.raises(DeviceError):
            Device.open(board.path, boot_wait_s=0.3)
    finally:
        progress.install(previous)
    lines = [ln for ln in capsys.readouterr().err.split("\n") if ln.startswith("\r")]
    step = f"\rprogress: connecting to {board.path}, "
    assert lines and all(ln.startswith(step) for ln in lines), lines
    details = {ln[len(step) :].rsplit(" (", 1)[0] for ln in lines}
    assert "HELLO, up to 2 tries" in details, details
    assert f"no answer to HELLO: diagnosing {board.path}, trying 9600 baud" in details, details
