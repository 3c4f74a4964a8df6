"""The terminal while driving: keys unbuffered and unechoed, Ctrl-C and Ctrl-Z as keys; SIGTERM,
SIGHUP (and a SIGINT from outside) turned into an exception so the caller's `finally` stops the
robot; everything is restored on the way out, however it is left."""

from __future__ import annotations

import contextlib
import os
import select
import signal
import termios
from collections.abc import Iterator
from types import FrameType
from typing import TextIO

LEAVE_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)  # kill -INT too


class Leave(BaseException):
    """A signal asked the program to end (not an Exception: nothing on the way may swallow it)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.state = "unknown"  # the device's state after the closing stop


class Terminal:
    """Keys in, status block out, on one terminal in raw-ish mode."""

    def __init__(self, fd_in: int, out: TextIO):
        self.fd_in, self.out = fd_in, out
        self._saved: list | None = None
        self._left = False  # a Leave was raised: later signals are ignored while we stop

    # Keys unbuffered, no echo, no signals from the keyboard (Ctrl-C, Ctrl-Z arrive as bytes).
    def raw(self) -> None:
        if self._saved is None:
            self._saved = termios.tcgetattr(self.fd_in)
        mode = termios.tcgetattr(self.fd_in)
        mode[0] &= ~(termios.IXON | termios.ICRNL)  # iflag: no Ctrl-S freeze, keep CR
        mode[3] &= ~(termios.ECHO | termios.ICANON | termios.ISIG | termios.IEXTEN)  # lflag
        mode[6][termios.VMIN], mode[6][termios.VTIME] = 1, 0
        termios.tcsetattr(self.fd_in, termios.TCSANOW, mode)

    # The terminal as it was (errors ignored: after SIGHUP it may be gone).
    def restore(self) -> None:
        if self._saved is not None:
            with contextlib.suppress(termios.error, OSError):
                termios.tcsetattr(self.fd_in, termios.TCSAFLUSH, self._saved)

    # Bytes typed within `timeout_s` (b"" if none; b"" also once the terminal is gone).
    def read(self, timeout_s: float) -> bytes:
        try:
            ready, _, _ = select.select([self.fd_in], [], [], timeout_s)
            return os.read(self.fd_in, 64) if ready else b""
        except OSError:
            return b""

    # Write text (a hung-up terminal is ignored: the robot must still be stopped).
    def write(self, text: str) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.out.write(text)
            self.out.flush()

    # Leave raw mode, stop this process as Ctrl-Z would, and come back in raw mode on `fg`.
    def suspend(self) -> None:
        self.restore()
        previous = signal.signal(signal.SIGTSTP, signal.SIG_DFL)
        try:
            os.kill(os.getpid(), signal.SIGTSTP)
        finally:
            signal.signal(signal.SIGTSTP, previous)
        self.raw()

    # From now on signals no longer interrupt: the robot is being stopped.
    def shield(self) -> None:
        self._left = True

    # SIGINT/SIGTERM/SIGHUP handler: raise Leave once, unless the robot is being stopped.
    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        if not self._left:
            self._left = True
            raise Leave(signum)


# Raw mode and the leave signals for the duration of the block; restored on any exit.
@contextlib.contextmanager
def driving_terminal(fd_in: int, out: TextIO) -> Iterator[Terminal]:
    term = Terminal(fd_in, out)
    previous = {s: signal.signal(s, term._on_signal) for s in LEAVE_SIGNALS}
    try:
        term.raw()
        yield term
    finally:
        term.restore()
        for s, handler in previous.items():
            signal.signal(s, handler)
