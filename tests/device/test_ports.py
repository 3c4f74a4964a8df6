"""Auto-detecting the robot's port: the USB ids it knows (CH9102 included), and what it says when
it finds no board or several; `--baud` reaches the port on every device command."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from uktool.device import ports
from uktool.errors import DeviceError


# pyserial's comports() entries for a fake host: (device, vid, pid, description).
def fake_comports(monkeypatch, entries: list[tuple[str, int | None, int | None, str]]) -> None:
    from serial.tools import list_ports

    found = [SimpleNamespace(device=d, vid=v, pid=p, description=desc) for d, v, p, desc in entries]
    monkeypatch.setattr(list_ports, "comports", lambda: found)
    monkeypatch.delenv("UKTOOL_PORT", raising=False)


def test_a_ch9102_board_is_found(monkeypatch):
    fake_comports(
        monkeypatch,
        [
            ("/dev/ttyS0", None, None, "ttyS0"),
            ("/dev/ttyACM0", 0x1A86, 0x55D4, "USB Single Serial"),
        ],
    )
    assert ports.resolve_port(None) == "/dev/ttyACM0"
    ch9102 = [p for p in ports.list_ports() if p.known]
    assert [p.label() for p in ch9102] == [
        "/dev/ttyACM0 (CH9102 USB-serial (Nano/ESP32-style clones), 1a86:55d4)"
    ]


@pytest.mark.parametrize(
    "entries, start",
    [
        (
            [("/dev/ttyS0", None, None, "ttyS0"), ("/dev/ttyUSB3", 0x067B, 0x2303, "PL2303")],
            "no Arduino-like board found (seen: ",
        ),
        (
            [
                ("/dev/ttyS0", None, None, "ttyS0"),
                ("/dev/ttyUSB0", 0x1A86, 0x7523, "USB2.0-Serial"),
                ("/dev/ttyUSB3", 0x067B, 0x2303, "PL2303"),
                ("/dev/ttyACM0", 0x2341, 0x0043, "Arduino Uno"),
            ],
            "several boards found (2 of the ports seen: ",
        ),
    ],
)
def test_no_or_several_boards_lists_every_port_seen(monkeypatch, entries, start):
    fake_comports(monkeypatch, entries)
    with pytest.raises(DeviceError) as err:
        ports.resolve_port(None)
    msg = str(err.value)
    assert msg.startswith(start) and "\n" not in msg
    assert "/dev/ttyS0 (ttyS0, no USB id)" in msg
    assert "/dev/ttyUSB3 (PL2303, 067b:2303)" in msg  # an unknown bridge, with its id
    assert msg.count("/dev/tty") == len(entries)


# Run `uktool ARGS` in this process; the exit status.
def run(args: list[str]) -> int:
    from uktool.cli import main

    try:
        main(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


@pytest.mark.parametrize("command", [["status"], ["stop"], ["config", "get", "kp"]])
def test_baud_option_opens_the_port_at_that_rate(monkeypatch, capsys, command):
    from uktool.device import session

    opened: list[int] = []
    real = session.open_stream

    def spy(port: str, baud: int = ports.BAUD):
        opened.append(baud)
        return real(port, baud)

    monkeypatch.setattr(session, "open_stream", spy)
    monkeypatch.delenv("UKTOOL_BAUD", raising=False)
    url = "emu://baud?realtime=0&state=none&baud=9600"
    for args, want in (([], 115200), (["--baud", "9600"], 9600)):
        assert run([*command, "--port", url, *args]) == 0, capsys.readouterr().err
        assert opened[-1] == want
    monkeypatch.setenv("UKTOOL_BAUD", "57600")
    assert run([*command, "--port", url]) == 0
    assert opened[-1] == 57600
    assert run([*command, "--port", url, "--baud", "300"]) == 2  # below any rate the device takes
    assert "--baud" in capsys.readouterr().err and len(opened) == 3
