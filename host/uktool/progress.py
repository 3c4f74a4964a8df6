"""Progress of long steps: library code reports it, the command line shows it on stderr.

A long step (planning, compiling) calls `report(step, fraction, detail)` as it goes; nothing is
shown unless a sink is installed, which `uktool.cli.main` does with `StderrProgress`. That sink
stays silent for the first SHOW_AFTER_S of a step, so quick commands print exactly what they
printed before, then shows the step on stderr (redrawn in place on a terminal, a line every
LINE_EVERY_S otherwise, starting with a carriage return like every live display of uktool's);
stdout is never touched.

A wait of unknown length (avrdude, a board's boot, a handshake, a build) is a `waiting(step)`
block: a background thread reports the step as a spinner (fraction None) until the block ends,
and `note(detail)` says what the wait is at; nothing runs when no sink is installed.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterator
from typing import TextIO

SHOW_AFTER_S = 2.0  # a step shorter than this shows nothing
REDRAW_EVERY_S = 0.25  # on a terminal
LINE_EVERY_S = 5.0  # elsewhere (a log, a pipe): one line this often
PREFIX = "progress: "  # every progress line starts so (tests and scripts can skip them)
TICK_S = 0.1  # a waiting block reports this often
SPINNER = "|/-\\"

Sink = Callable[[str, float | None, str], None]
_sink: Sink | None = None
_wait_detail: list[str] = []  # the innermost waiting block's detail (note() sets it)


# Install `sink` (None: show nothing); returns the one it replaces.
def install(sink: Sink | None) -> Sink | None:
    global _sink
    previous, _sink = _sink, sink
    return previous


# Report that `step` is `fraction` (0..1; None: unknown) done; `detail` says where, e.g.
# "t = 12 of 3600 s".
def report(step: str, fraction: float | None, detail: str = "") -> None:
    if _sink is not None:
        _sink(step, None if fraction is None else min(max(fraction, 0.0), 1.0), detail)


# Show `step` as a spinner while the block runs (a wait whose length nobody knows).
@contextlib.contextmanager
def waiting(step: str, detail: str = "") -> Iterator[None]:
    sink = _sink
    if sink is None:
        yield
        return
    _wait_detail.append(detail)
    done = threading.Event()

    def tick() -> None:
        while not done.wait(TICK_S):
            sink(step, None, _wait_detail[-1] if _wait_detail else "")

    ticker = threading.Thread(target=tick, name="progress", daemon=True)
    sink(step, None, detail)
    ticker.start()
    try:
        yield
    finally:
        done.set()
        ticker.join()
        _wait_detail.pop()
        finish = getattr(sink, "finish", None)
        if finish is not None:
            finish()


# Say what the innermost waiting block is at now (shown with its next tick).
def note(detail: str) -> None:
    if _wait_detail:
        _wait_detail[-1] = detail


class StderrProgress:
    """Shows reported steps on a text stream once they have run for SHOW_AFTER_S."""

    def __init__(self, stream: TextIO, clock: Callable[[], float] = time.monotonic):
        self.stream, self.clock = stream, clock
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.step = ""
        self.started = self.shown = 0.0
        self.drawn = 0  # characters of the line drawn in place (terminal only)
        self.turns = 0  # spinner frames drawn
        self._lock = threading.Lock()  # a waiting block reports from its own thread

    def __call__(self, step: str, fraction: float | None, detail: str) -> None:
        with self._lock:
            self._show(step, fraction, detail)

    # Draw the step if it has run long enough and the last drawing is old enough.
    def _show(self, step: str, fraction: float | None, detail: str) -> None:
        now = self.clock()
        if step != self.step:
            self.step, self.started, self.shown = step, now, -1e9
        if now - self.started < SHOW_AFTER_S:
            return
        if now - self.shown < (REDRAW_EVERY_S if self.tty else LINE_EVERY_S):
            return
        self.shown = now
        if fraction is not None:
            text = f"{PREFIX}{step} {100 * fraction:3.0f} %"
        else:  # a wait of unknown length: a spinner on a terminal, the step alone elsewhere
            self.turns += 1
            text = f"{PREFIX}{step}" + (f" {SPINNER[self.turns % 4]}" if self.tty else "")
        text += f", {detail}" if detail else ""
        text += f" ({now - self.started:.0f} s)"
        if self.tty:
            self.stream.write("\r" + text.ljust(self.drawn))
            self.drawn = len(text)
        else:  # a line of its own, starting with "\r" as a live display does (as the upload
            # bar's): tools that record output (tools/transcripts.py) leave such lines out
            self.stream.write("\r" + text + "\n")
        self.stream.flush()

    # Clear a line drawn in place (before the command prints anything else on stderr).
    def finish(self) -> None:
        with self._lock:
            self._clear()

    # Clear the drawn line (the lock held).
    def _clear(self) -> None:
        if self.drawn:
            self.stream.write("\r" + " " * self.drawn + "\r")
            self.stream.flush()
            self.drawn = 0
