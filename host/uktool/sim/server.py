"""Serve the Python simulated device to another process over TCP or a pseudo-terminal.

The device runs in real time (its simulated clock follows the wall clock) for as long as the
server runs, whether or not a client is connected, like a robot on a bench: it keeps its state
when a client disconnects, and bytes it sends while nobody listens are lost. One TCP client at a
time: while it is connected a second one reads a busy line naming the first one's PID and
command when /proc tells (uktool.holders.busy_line) and is closed, and nothing it sends
reaches the device; a client that has hung up is dropped as soon as the next one connects (bytes
it left unread with it), so a reconnect right after a close is served. The host side opens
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

from uktool.holders import BUSY_LINE, busy_line, socket_peer_holder
from uktool.sim.emulator import SimDevice

POLL_S = 0.001
# What a refused second client reads when the first one's process is unknown (ports.py shows it);
# the same as uk_sim's.
BUSY_MESSAGE = (BUSY_LINE + "\n").encode()
REFUSED_LINGER_S = 1.0  # a refused connection is kept this long for the client to read the line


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
        self.listener = socket.create_server((host, port), backlog=8)
        self.listener.setblocking(False)
        self.client: socket.socket | None = None
        self._busy: bytes | None = None  # the busy line naming the current client, once found
        self.refused: dict[int, tuple[socket.socket, float]] = {}  # fd -> (socket, close time)
        self.connections = 0
        self.refusals = 0
        self.url = f"socket://{host}:{self.listener.getsockname()[1]}"

    def fds(self) -> list[int]:
        """The listener, the client (if any) and refused connections not yet closed."""
        self._reap(time.monotonic())
        out = [self.listener.fileno()]
        if self.client is not None:
            out.append(self.client.fileno())
        return out + list(self.refused)

    def on_readable(self, fd: int) -> bytes:
        """Accept a client (refusing a second one) or read from the current one."""
        if fd == self.listener.fileno():
            self._accept()
            return b""
        if fd in self.refused:
            self._discard(fd)
            return b""
        if self.client is None or fd != self.client.fileno():
            return b""  # a client dropped earlier in this round
        try:
            data = self.client.recv(4096)
        except (BlockingIOError, InterruptedError):
            return b""  # readiness seen for a descriptor since reused by a new client
        except OSError:
            data = b""
        if not data:
            self._drop_client()
        return data

    # Take every waiting connection: serve it if nobody (still) holds the robot, else refuse it.
    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            if self.client is not None and _hung_up(self.client):
                self._drop_client()
            if self.client is not None:
                self._refuse(conn)
                continue
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.client = conn
            self.connections += 1

    # Tell a second client that the robot is taken; keep the socket (never read for the device)
    # until it hangs up, so closing it with unread bytes does not reset the line before it reads.
    def _refuse(self, conn: socket.socket) -> None:
        self.refusals += 1
        conn.setblocking(False)
        with suppress(OSError):
            conn.send(self.busy_line())
        self.refused[conn.fileno()] = (conn, time.monotonic() + REFUSED_LINGER_S)

    # Throw away what a refused client sent. The first time, say busy again and end the sending
    # side: a pyserial socket discards what arrived before its open() returned, so the line is
    # repeated after the client has spoken. Close it once it hangs up.
    def _discard(self, fd: int) -> None:
        conn = self.refused[fd][0]
        try:
            data = conn.recv(4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if data:
            with suppress(OSError):
                conn.send(self.busy_line())
                conn.shutdown(socket.SHUT_WR)
        else:
            del self.refused[fd]
            conn.close()

    # What a refused client reads: the line naming the connected client's process (looked up
    # once per client in /proc), or BUSY_MESSAGE when the OS does not say.
    def busy_line(self) -> bytes:
        if self._busy is None:
            holder = socket_peer_holder(self.client) if self.client is not None else None
            self._busy = busy_line(holder)
        return self._busy

    # Close refused connections whose linger time has passed.
    def _reap(self, now: float) -> None:
        for fd, (conn, until) in list(self.refused.items()):
            if now >= until:
                del self.refused[fd]
                conn.close()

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
        self._busy = None

    def close(self) -> None:
        """Close the client, refused connections and the listener."""
        self._drop_client()
        self._reap(float("inf"))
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


# True when the peer of `conn` has closed its end (POLLRDHUP), whatever it left unread.
def _hung_up(conn: socket.socket) -> bool:
    poller = select.poll()
    poller.register(conn.fileno(), select.POLLRDHUP | select.POLLHUP | select.POLLERR)
    return bool(poller.poll(0))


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
