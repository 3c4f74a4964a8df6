"""`uktool run --live` as a background process: its page's address from stderr, its exit status.
Used by the live view's tests (tests/live) and by tools/live_screenshot.py."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path


class LiveRun:
    """`uktool run --live --no-browser` running in the background, its stderr collected."""

    def __init__(
        self, port_url: str, mission: Path, log: Path | None = None, cwd: Path | None = None
    ):
        cmd = [sys.executable, "-m", "uktool", "run", "--port", port_url, "--live"]
        cmd += ["--mission", str(mission), "--json"]
        cmd += ["--log", str(log)] if log else []
        env = {**os.environ, "UKTOOL_NO_BROWSER": "1"}  # the variable, as a headless CI sets it
        self.proc = subprocess.Popen(
            cmd, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        self.err: list[str] = []
        self._url = threading.Event()
        self._reader = threading.Thread(target=self._read_stderr, daemon=True)
        self._reader.start()

    def _read_stderr(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.err.append(line)
            if line.startswith("live view: http://"):
                self._url.set()

    # The page's address, once uktool has printed it.
    def url(self, timeout_s: float = 60) -> str:
        if not self._url.wait(timeout_s):
            raise RuntimeError(f"no live view address in {timeout_s} s: {''.join(self.err)}")
        line = next(x for x in self.err if x.startswith("live view: "))
        return line.split()[2]

    # Wait for uktool to exit: (exit status, stdout, stderr).
    def wait(self, timeout_s: float = 30) -> tuple[int, str, str]:
        code = self.proc.wait(timeout=timeout_s)
        self._reader.join(timeout=5)  # stderr read to its end
        assert self.proc.stdout is not None
        return code, self.proc.stdout.read(), "".join(self.err)

    # Kill it if it is still running.
    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def __enter__(self) -> LiveRun:
        return self

    def __exit__(self, *exc: object) -> None:
        self.kill()
