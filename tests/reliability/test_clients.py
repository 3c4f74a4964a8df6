"""One client at a time on both simulators' TCP servers (issue 13, item 9).

The firmware on simavr (uk_sim's UART bridge) and the Python emulator served by `uktool emulate`
(uktool.sim.server) take one TCP client. While it is connected, a second connection reads "busy:
another client is connected (PID 1234 `uktool run …`)" at once and is closed: nothing it sends
reaches the device (before the fix the bridge queued its bytes and ran them when the first client
left, so a stale ESTOP put the robot into FAULT). A reconnect right after a close is served every
time (before, the Python server refused 10 of 30)."""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Iterator

import pytest

from tests.conftest import avr_unavailable
from tests.inprocess import served_twin
from uktool.device.session import Device
from uktool.errors import DeviceError
from uktool.wire import codec
from uktool.wire import generated as g

BUSY = "busy: another client is connected"
RECONNECTS = 30


@contextlib.contextmanager
def served(target: str, tmp_path) -> Iterator[str]:
    """A socket:// URL served by the Python emulator's server or by uk_sim."""
    if target == "python":
        from uktool.sim.emulator import SimDevice
        from uktool.sim.options import EmuOptions
        from uktool.sim.server import TcpEndpoint

        with served_twin(SimDevice(EmuOptions(eeprom_ms=0.0), None), TcpEndpoint(0)) as url:
            yield url
        return
    reason = avr_unavailable()
    if reason:
        pytest.skip(f"avr target: {reason}")
    from uktool.sim.avr import AvrRobot, build, default_firmware

    build()
    with AvrRobot(default_firmware(), eeprom_path=tmp_path / "eeprom.bin") as robot:
        yield robot.url


@pytest.fixture(params=["python", pytest.param("avr", marks=pytest.mark.avr)])
def server_url(request, tmp_path) -> Iterator[str]:
    with served(request.param, tmp_path) as url:
        yield url


# Connect a raw socket to a socket:// URL.
def raw_connect(url: str) -> socket.socket:
    host, port = url.removeprefix("socket://").rsplit(":", 1)
    return socket.create_connection((host, int(port)), timeout=5)


# Everything a socket receives until the server closes it (or `timeout_s`).
def read_to_close(sock: socket.socket, timeout_s: float) -> bytes:
    out = b""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        sock.settimeout(max(0.01, deadline - time.monotonic()))
        try:
            chunk = sock.recv(4096)
        except TimeoutError:
            break
        if not chunk:
            break
        out += chunk
    return out


def test_a_second_client_is_refused_at_once_and_nothing_it_sent_runs(server_url):
    with Device.open(server_url) as first:
        assert first.status().state != g.State.FAULT
        # A second client sends an ESTOP straight away: it must be refused, never executed.
        t0 = time.monotonic()
        intruder = raw_connect(server_url)
        intruder.sendall(codec.encode(g.Estop(), 0) + codec.encode(g.Ping(), 1))
        said = read_to_close(intruder, 3.0)
        refused_s = time.monotonic() - t0
        intruder.close()
        # The line names the first client: this process (its socket found through /proc).
        named = f"{BUSY} (PID {os.getpid()} `"
        lines = said.decode().splitlines()
        assert lines and all(ln.startswith(named) for ln in lines), said
        assert refused_s < 1.0, refused_s
        # The host shows it as for any busy port.
        with pytest.raises(DeviceError, match=rf"is busy \(used by PID {os.getpid()} `"):
            Device.open(server_url)
        assert first.status().state != g.State.FAULT
        print(f"figure: second client refused in {refused_s * 1000:.0f} ms with {said!r}")
    # The first client has gone: nothing the refused ones sent was queued for the next one.
    with Device.open(server_url) as again:
        status = again.status()
        assert status.state != g.State.FAULT, status
        assert not status.fault_bits & g.Fault.ESTOP, status


# Connect, PING (sessionless), wait for the ACK, close: True when the ACK came.
def ping_once(url: str) -> bool:
    try:
        return _ping(url)
    except OSError:  # refused or reset
        return False


def _ping(url: str) -> bool:
    with raw_connect(url) as sock:
        sock.sendall(codec.encode(g.Ping(), 0))
        deframer = codec.Deframer()
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            sock.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                chunk = sock.recv(4096)
            except TimeoutError:
                return False
            if not chunk:
                return False
            if any(f.type == g.Ack.TYPE for f in deframer.feed(chunk)):
                return True
    return False


def test_a_reconnect_right_after_a_close_works_every_time(server_url):
    raw = sum(ping_once(server_url) for _ in range(RECONNECTS))
    ok = 0
    for _ in range(RECONNECTS):
        try:
            with Device.open(server_url) as dev:
                dev.status()
            ok += 1
        except DeviceError as exc:
            print(f"refused: {exc}")
    print(
        f"figure: reconnect right after a close: raw PING {raw} of {RECONNECTS}, "
        f"Device.open {ok} of {RECONNECTS}"
    )
    assert raw == RECONNECTS and ok == RECONNECTS
