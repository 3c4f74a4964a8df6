"""Progress of long steps: library code reports it, the command line shows it on stderr.

A long step (planning, compiling) calls `report(step, fraction, detail)` as it goes; nothing is
shown unless a sink is installed, which `uktool.cli.main` does with `StderrProgress`. That sink
stays silent for the first SHOW_AFTER_S of a step, so quick commands print exactly what they
printed before, then shows the step on stderr (redrawn in place on a terminal, a line every
LINE_EVERY_S otherwise, starting with a carriage return like every live display of uktool's);
stdout is never touched.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TextIO

SHOW_AFTER_S = 2.0  # a step shorter than this shows nothing
REDRAW_EVERY_S = 0.25  # on a terminal
LINE_EVERY_S = 5.0  # elsewhere (a log, a pipe): one line this often
PREFIX = "progress: "  # every progress line starts so (tests and scripts can skip them)

Sink = Callable[[str, float, str], None]
_sink: Sink | None = None


# Install `sink` (None: show nothing); returns the one it replaces.
def install(sink: Sink | None) -> Sink | None:
    global _sink
    previous, _sink = _sink, sink
    return previous


# Report that `step` is `fraction` (0..1) done; `detail` says where, e.g. "t = 12 of 3600 s".
def report(step: str, fraction: float, detail: str = "") -> None:
    if _sink is not None:
        _sink(step, min(max(fraction, 0.0), 1.0), detail)


class StderrProgress:
    """Shows reported steps on a text stream once they have run for SHOW_AFTER_S."""

    def __init__(self, stream: TextIO, clock: Callable[[], float] = time.monotonic):
        self.stream, self.clock = stream, clock
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.step = ""
        self.started = self.shown = 0.0
        self.drawn = 0  # characters of the line drawn in place (terminal only)

    def __call__(self, step: str, fraction: float, detail: str) -> None:
        now = self.clock()
        if step != self.step:
            self.step, self.started, self.shown = step, now, -1e9
        if now - self.started < SHOW_AFTER_S:
            return
        if now - self.shown < (REDRAW_EVERY_S if self.tty else LINE_EVERY_S):
            return
        self.shown = now
        text = f"{PREFIX}{step} {100 * fraction:3.0f} %"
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
        if self.drawn:
            self.stream.write("\r" + " " * self.drawn + "\r")
            self.stream.flush()
            self.drawn = 0
