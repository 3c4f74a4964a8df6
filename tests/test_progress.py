"""Progress of long steps (issue 13, item 7): silent for the first 2 s of a step, then shown on
stderr (redrawn in place on a terminal, a line every 5 s elsewhere), never on stdout."""

from __future__ import annotations

import io

from uktool import progress
from uktool.progress import StderrProgress


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_short_step_shows_nothing_and_a_long_one_shows_lines():
    clock, out = Clock(), io.StringIO()
    shown = StderrProgress(out, clock)
    for t in (0.0, 1.0, 1.9):
        clock.now = t
        shown("planning", t / 100, "")
    assert out.getvalue() == ""
    for t in (2.0, 3.0, 6.9, 7.0, 12.5):
        clock.now = t
        shown("planning", t / 100, f"t = {t:.0f} of 100 s")
    lines = out.getvalue().split("\n")[:-1]  # (splitlines would split at the "\r" too)
    assert all(ln.startswith("\r") for ln in lines)
    lines = [ln[1:] for ln in lines]
    assert lines == [
        "progress: planning   2 %, t = 2 of 100 s (2 s)",
        "progress: planning   7 %, t = 7 of 100 s (7 s)",
        "progress: planning  12 %, t = 12 of 100 s (12 s)",
    ]
    clock.now = 13.0
    shown("compiling", 0.5, "")  # a new step starts its own 2 s
    assert out.getvalue().count("\n") == 3


def test_on_a_terminal_the_line_is_redrawn_and_cleared():
    clock, out = Clock(), Tty()
    shown = StderrProgress(out, clock)
    for t in (0.0, 2.0, 2.1, 2.5):
        clock.now = t
        shown("compiling", 0.5, "")
    assert out.getvalue().count("\r") == 2 and "\n" not in out.getvalue()
    shown.finish()
    assert out.getvalue().endswith("\r") and shown.drawn == 0


def test_report_goes_to_the_installed_sink_only():
    heard = []
    previous = progress.install(lambda step, f, d: heard.append((step, f)))
    try:
        progress.report("planning", 1.5)
    finally:
        progress.install(previous)
    progress.report("planning", 0.5)  # no sink: nothing
    assert heard == [("planning", 1.0)]


def test_plan_shows_progress_on_stderr_and_leaves_stdout_alone(capsys, monkeypatch):
    from tests.examples import EXAMPLES
    from uktool.cli import main

    args = ["plan", str(EXAMPLES / "diff-circle.yaml")]
    monkeypatch.setattr(progress, "SHOW_AFTER_S", 1e9)  # (the machine may be busy)
    main(args)
    quiet = capsys.readouterr()
    assert quiet.err == ""
    monkeypatch.setattr(progress, "SHOW_AFTER_S", 0.0)
    monkeypatch.setattr(progress, "LINE_EVERY_S", 0.0)
    main(args)
    loud = capsys.readouterr()
    assert loud.out == quiet.out
    lines = loud.err.split("\n")[:-1]
    assert lines and all(ln.startswith("\rprogress: planning ") for ln in lines), lines[:3]


def test_a_wait_of_unknown_length_spins_on_a_terminal_and_is_cleared_after(monkeypatch):
    import time

    monkeypatch.setattr(progress, "SHOW_AFTER_S", 0.1)
    out = Tty()
    previous = progress.install(StderrProgress(out))
    try:
        with progress.waiting("flash: avrdude", "about a minute"):
            time.sleep(0.3)
            progress.note("verifying")
            time.sleep(0.6)
    finally:
        progress.install(previous)
    drawn = [d for d in out.getvalue().split("\r") if d.strip()]
    assert len(drawn) >= 3, drawn  # redrawn every 0.25 s once 0.1 s have passed
    frames = {d.split(",")[0] for d in drawn}
    assert len(frames) >= 2 and all(f[:-1] == "progress: flash: avrdude " for f in frames), frames
    assert all(f[-1] in progress.SPINNER for f in frames)
    assert "verifying" in drawn[-1] and "about a minute" in drawn[0]
    assert out.getvalue().endswith("\r") and "\n" not in out.getvalue()  # cleared in place
    progress.report("planning", 0.5)  # the sink is gone: nothing more
    assert not progress._wait_detail
