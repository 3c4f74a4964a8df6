"""Ctrl-C held back while the device must not be left half-way (an upload in progress).

Inside `InterruptGuard` a SIGINT only counts: the code it protects looks at `requested` at its
safe points and winds down (aborts the upload, or waits for the commit it already sent). A further
Ctrl-C while it winds down is ignored, with one line on stderr saying what is being waited for and
for how long at most. Outside the main thread (where Python delivers no signals) it does nothing.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from types import FrameType
from typing import Any


# One line on stderr.
def _to_stderr(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


class InterruptGuard:
    """Count SIGINTs instead of raising KeyboardInterrupt, for the span of a `with` block."""

    def __init__(self, notice: Callable[[str], None] | None = None) -> None:
        self.requested = 0  # Ctrl-Cs received
        self.notice = notice or _to_stderr
        self.waiting_for = ""  # what a further Ctrl-C is told the command waits for
        self._noticed = 0  # Ctrl-Cs already answered on stderr
        self._previous: Any = None

    def __enter__(self) -> InterruptGuard:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    # The handler: count only (printing from a signal handler could re-enter stderr's buffer).
    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        self.requested += 1

    # While winding down: answer each further Ctrl-C once on stderr (call from a poll loop).
    def answer_repeats(self) -> None:
        if self.requested > max(self._noticed, 1) and self.waiting_for:
            self._noticed = self.requested
            self.notice(f"uktool: Ctrl-C again ignored: {self.waiting_for}")


class StopRequested(Exception):
    """Raised at a safe point of a guarded exchange once a Ctrl-C has been received."""
