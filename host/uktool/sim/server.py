"""Serve the Python simulated device to another process over TCP or a pseudo-terminal.

The device runs in real time (its simulated clock follows the wall clock) for as long as the
server runs, whether or not a client is connected, like a robot on a bench: it keeps its state
when a client disconnects, and bytes it sends while nobody listens are lost. One TCP client at a
time; a second one is refused until the first has gone. The host side opens
`socket://127.0.0.1:PORT` or the pty path with any pyserial client.
"""

from __future__ import annotations

import os
import select
import socket
import time
import tty
from collections.abc import Callable
from contextlib import suppress

from uktool.sim.emulator import SimDevice

POLL_S = 0.001


class Endpoint:
    """One way bytes reach the host: a TCP listener with at most one client, or a pty master."""

    url: str

    def fds(self) -> list[int]:
        """File descriptors to wait on."""
        raise NotImplementedError

    def on_readable(self, fd: int) -> bytes:
        """Handle a readable descriptor; returns bytes received from the host."""
        raise NotImplementedError

    def send(self, data: bytes) -> None:
        """Deliver bytes to the host, or drop them if nobody is connected."""
        raise NotImplementedError

    def close(self) -> None:
        """Release every descriptor."""
        raise NotImplementedError


class TcpEndpoint(Endpoint):
    """A listening socket on 127.0.0.1 (port 0 = any free port) and its single client."""

    def __init__(self, port: int, host: str = "127.0.0.1"):
        self.listener = socket.create_server((host, port))
        self.listener.setblocking(False)
        self.client: socket.socket | None = None
        self.url = f"socket://{host}:{self.listener.getsockname()[1]}"

    def fds(self) -> list[int]:
        """The listener and the client, if any."""
        out = [self.listener.fileno()]
        if self.client is not None:
            out.append(self.client.fileno())
        return out

    def on_readable(self, fd: int) -> bytes:
        """Accept a client (refusing a second one) or read from the current one."""
        if fd == self.listener.fileno():
            conn, _ = self.listener.accept()
            if self.client is not None:
                conn.close()
            else:
                conn.setblocking(False)
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self.client = conn
            return b""
        try:
            data = self.client.recv(4096) if self.client else b""
        except OSError:
            data = b""
        if not data:
            self._drop_client()
        return data

    def send(self, data: bytes) -> None:
        """Send to the client; a client that cannot keep up or has gone is dropped."""
        if self.client is None or not data:
            return
        try:
            self.client.sendall(data)
        except OSError:
            self._drop_client()

    def _drop_client(self) -> None:
        if self.client is not None:
            with suppress(OSError):
                self.client.close()
        self.client = None

    def close(self) -> None:
        """Close the client and the listener."""
        self._drop_client()
        self.listener.close()


class PtyEndpoint(Endpoint):
    """A raw pseudo-terminal; the slave stays open here so the master survives client hang-ups."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.url = os.ttyname(self.slave)

    def fds(self) -> list[int]:
        """The master side."""
        return [self.master]

    def on_readable(self, fd: int) -> bytes:
        """Bytes the client wrote to the slave."""
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return b""

    def send(self, data: bytes) -> None:
        """Write to the master; bytes nobody reads are dropped once the pty buffer is full."""
        with suppress(BlockingIOError, OSError):
            os.write(self.master, data)

    def close(self) -> None:
        """Close both sides."""
        for fd in (self.master, self.slave):
            with suppress(OSError):
                os.close(fd)


# Run the device against an endpoint until `should_stop()`; simulated time follows the wall clock.
def serve(device: SimDevice, endpoint: Endpoint, should_stop: Callable[[], bool]) -> None:
    origin = time.monotonic() - device.now_us / 1e6
    try:
        while not should_stop():
            device.run_until((time.monotonic() - origin) * 1e6)
            endpoint.send(device.host_read())
            nxt = device.next_output_us()
            wait = (
                POLL_S
                if nxt is None
                else min(POLL_S, max(0.0, nxt / 1e6 - (time.monotonic() - origin)))
            )
            readable, _, _ = select.select(endpoint.fds(), [], [], wait)
            for fd in readable:
                data = endpoint.on_readable(fd)
                if data:
                    device.run_until((time.monotonic() - origin) * 1e6)
                    device.host_write(data)
    finally:
        endpoint.close()
