"""`uktool drive` on a pseudo-terminal, against an emulated robot served by `uktool emulate` in
another process (so the robot outlives the program and can be asked afterwards how it was left).
"""

from __future__ import annotations

import contextlib
import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
import termios
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import avr_unavailable

WHEEL = re.compile(
    r"(left|right)\s+set ([-+]\d+\.\d+) m/s\s+([-+]\d+\.\d+) c/t\s+"
    r"meas ([-+]\d+\.\d+) m/s\s+([-+]\d+\.\d+) c/t\s+pwm\s+([-+]\d+)"
)
STATE = re.compile(r"speed (\d)/9 \(([\d.]+) m/s\)\s+state (\w+)\s+faults (\S+)")


@dataclass(frozen=True)
class Sample:
    """One status block as the program drew it, and when the test read it."""

    t_s: float
    state: str
    faults: str
    set_cpt: tuple[float, float]  # left, right set rate, counts/tick
    meas_cpt: tuple[float, float]


@contextlib.contextmanager
def served_robot(target: str, workdir: Path) -> Iterator[str]:
    """`uktool emulate --target TARGET` on a free TCP port (real time); its socket:// URL."""
    if target == "avr":
        reason = avr_unavailable()
        if reason:
            pytest.skip(f"avr target: {reason}")
        from uktool.sim.avr import build

        build()
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "uktool", "emulate", "--target", target, "--tcp", "0"),
            *("--state", str(workdir / f"robot-{target}.state"), "--name", "teleop"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        assert proc.stdout is not None
        url = proc.stdout.readline().strip()
        assert url.startswith("socket://"), url
        yield url
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


# `uktool status --json` of the robot at `url`.
def device_status(url: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-m", "uktool", "status", "--port", url, "--json"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


class PtyDrive:
    """`uktool drive ARGS` with a pty as its controlling terminal."""

    def __init__(self, *args: str):
        pid, fd = pty.fork()
        if pid == 0:  # the child: become uktool drive
            os.execv(sys.executable, [sys.executable, "-m", "uktool", "drive", *args])
        self.pid, self.fd = pid, fd
        self.text = ""
        self.samples: list[Sample] = []
        self.status: int | None = None
        self.max_gap_s = 0.0

    # Type bytes at the program.
    def send(self, data: bytes) -> None:
        os.write(self.fd, data)

    # Read what the program wrote for `seconds` (parsing every status block).
    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            ready, _, _ = select.select([self.fd], [], [], min(left, 0.02))
            if not ready:
                continue
            try:
                chunk = os.read(self.fd, 4096).decode("utf-8", "replace")
            except OSError:  # the child closed the terminal (it exited)
                return
            self._parse(self.text[-2000:], chunk, time.monotonic())
            self.text += chunk

    # Hold `key` for `seconds` as a terminal does: press, a 0.4 s delay, then 30 Hz repeats;
    # when the release was. `max_gap_s` is the longest pause between two sends (a loaded machine
    # may starve this process: a pause past the dead-man makes the program stop, rightly).
    def hold(self, key: bytes, seconds: float) -> float:
        start = time.monotonic()
        self.send(key)
        self.pump(min(0.4, seconds))
        last, self.max_gap_s = time.monotonic(), 0.0
        while last - start < seconds:
            self.send(key)
            now = time.monotonic()
            self.max_gap_s, last = max(self.max_gap_s, now - last), now
            self.pump(1 / 30)
        return time.monotonic()

    # New status blocks in `chunk` (completed with the text before it).
    def _parse(self, before: str, chunk: str, now: float) -> None:
        text = before + chunk
        start = len(before)
        for m in STATE.finditer(text):
            if m.end() <= start:
                continue
            rest = text[m.end() :]
            wheels = {w.group(1): w for w in WHEEL.finditer(rest[:400])}
            if len(wheels) < 2:
                continue
            self.samples.append(
                Sample(
                    now,
                    m.group(3),
                    m.group(4),
                    (float(wheels["left"].group(3)), float(wheels["right"].group(3))),
                    (float(wheels["left"].group(5)), float(wheels["right"].group(5))),
                )
            )

    # The samples read at or after `t_s`.
    def since(self, t_s: float) -> list[Sample]:
        return [s for s in self.samples if s.t_s >= t_s]

    # The terminal's local flags (ECHO, ICANON, ISIG) as the program left them.
    def lflags(self) -> int:
        return termios.tcgetattr(self.fd)[3]

    # Wait for the program to exit; its exit status (128 + N for signal N).
    def wait(self, timeout_s: float = 20.0) -> int:
        end = time.monotonic() + timeout_s
        while self.status is None and time.monotonic() < end:
            self.pump(0.05)
            pid, raw = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.status = os.waitstatus_to_exitcode(raw)
                if self.status < 0:
                    self.status = 128 - self.status
        if self.status is None:
            os.kill(self.pid, signal.SIGKILL)
            raise AssertionError(f"uktool drive did not exit; it wrote:\n{self.text[-3000:]}")
        return self.status

    # Kill it if it is still running, and close the terminal.
    def close(self) -> None:
        if self.status is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(self.pid, 0)
        with contextlib.suppress(OSError):
            os.close(self.fd)
