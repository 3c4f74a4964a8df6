"""Who holds a port: the process that has a serial device, an emulator's state or its socket.

A port another program holds is refused with one line, "PORT is busy (used by PID 1234 `uktool
run …`)" where the OS can tell (Linux: /proc/locks, /proc/*/fd, /proc/net/tcp; a UUCP lock file
such as /var/lock/LCK..ttyUSB0 written by minicom and the like), "PORT is busy (another program
holds it)" where it cannot. `LockFile` is the exclusive lock of a file-backed port (the emu://
state): an flock on PATH.lock, which holds the PID and command line of its owner; the kernel
drops the flock when that process dies, so a stale lock of a dead PID is simply taken over.
"""

from __future__ import annotations

import contextlib
import os
import re
import socket
import struct
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

try:
    import fcntl
except ImportError:  # Windows: no flock; emu:// state is then not locked
    fcntl = None  # type: ignore[assignment]

PROC = Path("/proc")
UUCP_LOCK_DIRS = (Path("/var/lock"), Path("/run/lock"))
COMMAND_MAX = 60  # characters of a command line shown in a busy message
# What a socket emulator sends a second client: the same text after "busy: " on both emulators
# (firmware/sim/uart_bridge.c writes it too), the first client's PID and command when known.
BUSY_LINE = "busy: another client is connected"
_BUSY_PID = re.compile(r"\(PID (\d+) `(.*)`\)")
TCP_ESTABLISHED = "01"


@dataclass(frozen=True)
class Holder:
    """A process that holds a port: its PID and its command line as shown to a person."""

    pid: int
    command: str

    def label(self) -> str:
        """'PID 1234 `uktool run circle.yaml`'."""
        return f"PID {self.pid} `{self.command}`"


class PortBusy(OSError):
    """A port someone else holds; str() is the one-line message."""

    def __init__(self, port: str, holder: Holder | None):
        super().__init__(busy_message(port, holder))
        self.port, self.holder = port, holder

    def __str__(self) -> str:
        return busy_message(self.port, self.holder)


# The one line for a busy port, the same for serial devices, emu:// and the socket emulators.
def busy_message(port: str, holder: Holder | None) -> str:
    who = f"used by {holder.label()}" if holder else "another program holds it"
    return f"{port} is busy ({who})"


# A command line as a person typed it: interpreter and paths dropped, `python -m X` shown as X.
def render_command(argv: list[str]) -> str:
    args = [a for a in argv if a]
    if args and os.path.basename(args[0]).startswith("python"):
        rest = args[1:]
        while rest and rest[0].startswith("-") and rest[0] not in ("-m", "-c"):
            rest = rest[1:]
        if len(rest) >= 2 and rest[0] == "-m":
            args = rest[1:]
        elif rest and rest[0] != "-c":
            args = rest
    if args:
        args[0] = os.path.basename(args[0])
    text = " ".join(args).replace("`", "'")
    text = "".join(c if c.isprintable() else "?" for c in text)
    return text if len(text) <= COMMAND_MAX else text[: COMMAND_MAX - 1] + "…"


# This process's own command line, rendered (/proc's, which keeps `-m uktool`; else sys.argv).
def own_command() -> str:
    return command_of(os.getpid()) or render_command([sys.executable, *sys.argv])


# The rendered command line of a running process, or None when it has gone (or is hidden).
def command_of(pid: int) -> str | None:
    try:
        raw = (PROC / str(pid) / "cmdline").read_bytes()
    except OSError:
        return None
    argv = raw.decode("utf-8", "replace").split("\0")
    return render_command(argv) or f"[pid {pid}]"


# True when a process with this PID exists and has not exited (a zombie, exited but not yet
# reaped by its parent, holds nothing).
def alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return not _zombie(pid)


# True when /proc says the process exited and awaits reaping (False where there is no /proc).
def _zombie(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[:1] == ["Z"]


# The holder of a local serial device: the flock owner, another process with it open, or the
# PID in a UUCP lock file; None when the OS does not say.
def port_holder(path: str) -> Holder | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    for pid in (*_flock_pids(st), *_fd_pids(os.path.realpath(path)), *_uucp_pids(path)):
        if pid != os.getpid() and alive(pid):
            cmd = command_of(pid)
            return Holder(pid, cmd or "?")
    return None


# PIDs holding an flock on the file with this stat (/proc/locks), most likely first.
def _flock_pids(st: os.stat_result) -> list[int]:
    want = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    try:
        lines = (PROC / "locks").read_text().splitlines()
    except OSError:
        return []
    out = []
    for line in lines:
        fields = line.split()
        if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5] == want:
            out.append(int(fields[4]))
    return out


# PIDs of processes with a descriptor open on `target` (a path, or "socket:[inode]").
def _fd_pids(target: str) -> list[int]:
    out = []
    for proc in _processes():
        with contextlib.suppress(OSError):
            for fd in os.scandir(proc / "fd"):
                with contextlib.suppress(OSError):
                    if os.readlink(fd.path) == target:
                        out.append(int(proc.name))
                        break
    return out


# Every /proc/PID directory.
def _processes() -> list[Path]:
    try:
        return [p for p in PROC.iterdir() if p.name.isdigit()]
    except OSError:
        return []


# The PID in a UUCP-style lock file for the device (LCK..ttyUSB0), if any.
def _uucp_pids(path: str) -> list[int]:
    name = f"LCK..{os.path.basename(path)}"
    for folder in UUCP_LOCK_DIRS:
        with contextlib.suppress(OSError, ValueError):
            raw = (folder / name).read_bytes()
            pid = struct.unpack("=i", raw)[0] if len(raw) == 4 else int(raw.split()[0])
            return [pid]
    return []


# The process at the other end of a local TCP connection whose client side is `client_port`
# and server side `server_port` (/proc/net/tcp, then the descriptor holding that socket).
def tcp_client_holder(client_port: int, server_port: int) -> Holder | None:
    inode = _tcp_inode(client_port, server_port)
    if inode is None:
        return None
    for pid in _fd_pids(f"socket:[{inode}]"):
        cmd = command_of(pid)
        if cmd is not None:
            return Holder(pid, cmd)
    return None


# The inode of the established socket local:client_port -> remote:server_port.
def _tcp_inode(client_port: int, server_port: int) -> int | None:
    try:
        lines = (PROC / "net" / "tcp").read_text().splitlines()[1:]
    except OSError:
        return None
    for line in lines:
        f = line.split()
        if len(f) < 10 or f[3] != TCP_ESTABLISHED:
            continue
        local, remote = f[1].split(":"), f[2].split(":")
        if int(local[1], 16) == client_port and int(remote[1], 16) == server_port:
            return int(f[9]) or None
    return None


# The holder of a connected TCP client socket (the peer's process), for a server's busy line.
def socket_peer_holder(conn: socket.socket) -> Holder | None:
    try:
        client_port = conn.getpeername()[1]
        server_port = conn.getsockname()[1]
    except OSError:
        return None
    return tcp_client_holder(client_port, server_port)


# The busy line a socket emulator sends a second client (the first one's PID when known).
def busy_line(holder: Holder | None) -> bytes:
    return (BUSY_LINE + (f" ({holder.label()})" if holder else "") + "\n").encode()


# The holder named by a busy line (None when the server did not know it).
def parse_busy_line(line: str) -> Holder | None:
    found = _BUSY_PID.search(line)
    return Holder(int(found.group(1)), found.group(2)) if found else None


class LockFile:
    """An exclusive lock on PATH (an flock), whose content names the owning PID and command.
    The lock is the process's: a second LockFile on the same path in the same process shares
    it (the file is given up when the last one is released)."""

    _held: ClassVar[dict[str, list]] = {}  # path -> [open file, users] in this process

    def __init__(self, path: Path, port: str):
        self.path, self.port = path, port
        self._key: str | None = None

    # Take the lock or raise PortBusy naming the holder written in the file.
    def acquire(self) -> LockFile:
        key = os.path.realpath(self.path)
        if fcntl is None or self._key is not None:
            return self
        if key in LockFile._held:
            LockFile._held[key][1] += 1
            self._key = key
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+", encoding="utf-8")  # noqa: SIM115 (held until release)
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = _read_holder(fh.read()) or port_holder(str(self.path))  # a child holding it
            fh.close()
            raise PortBusy(self.port, holder) from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"{os.getpid()}\n{own_command()}\n")
        fh.flush()
        LockFile._held[key] = [fh, 1]
        self._key = key
        return self

    # The descriptor that holds the flock (None when not held): a child given it keeps the lock
    # for as long as it lives, even past this process.
    def fileno(self) -> int | None:
        entry = LockFile._held.get(self._key) if self._key else None
        return entry[0].fileno() if entry else None

    # Give the lock up (the file stays, empty: the next owner writes itself in).
    def release(self) -> None:
        key, self._key = self._key, None
        if key is None or key not in LockFile._held:
            return
        entry = LockFile._held[key]
        entry[1] -= 1
        if entry[1] > 0:
            return
        del LockFile._held[key]
        with contextlib.suppress(OSError):
            entry[0].truncate(0)
            entry[0].close()


# The holder a lock file's content names ("PID\nCOMMAND\n"), if the PID still runs.
def _read_holder(text: str) -> Holder | None:
    lines = text.splitlines()
    if not lines or not lines[0].strip().isdigit():
        return None
    pid = int(lines[0])
    if not alive(pid):
        return None
    return Holder(pid, lines[1] if len(lines) > 1 else command_of(pid) or "?")
