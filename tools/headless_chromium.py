"""A headless Chromium driven over its DevTools protocol (the `websockets` package): open a page,
evaluate JavaScript, wait for a condition, take a PNG screenshot, click an element with a real
mouse event. Used by the live view's tests (tests/live) and by tools/live_screenshot.py.

Chromium is Debian's (`apt-get install chromium`, ./dev setup installs it); nothing is downloaded.
The browser runs with a profile of its own in a temporary directory and is killed on close().
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time
import urllib.request
from typing import Any

CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser")
START_TIMEOUT_S = 30.0
CLEANUP_TRIES = 5  # passes at removing the profile after the browser is killed


class BrowserError(RuntimeError):
    """The browser could not be started, or a page command failed."""


# The Chromium executable on this machine, or None.
def find_chromium() -> str | None:
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


class Chromium:
    """One headless Chromium with one page, controlled over the DevTools protocol."""

    def __init__(self, executable: str, width: int = 1280, height: int = 900):
        self._profile = tempfile.TemporaryDirectory(prefix="uktool-chromium-")
        args = [
            executable,
            "--headless",
            "--remote-debugging-port=0",
            f"--user-data-dir={self._profile.name}",
            f"--window-size={width},{height}",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-gpu",
            "--disable-extensions",
            "--hide-scrollbars",
            "about:blank",
        ]
        if os.geteuid() == 0:
            args.insert(1, "--no-sandbox")  # Chromium refuses to run its sandbox as root
        # a session of its own: close() ends the renderer and helper processes with it, which
        # otherwise go on writing into the profile while it is removed
        self._proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        self._stack = contextlib.ExitStack()
        self._ws = self._stack.enter_context(self._connect(self._devtools_port()))
        self._next_id = 0
        self.call("Page.enable")
        self.call("Runtime.enable")
        # the page's viewport exactly this size (the window's includes what the browser draws)
        metrics = {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False}
        self.call("Emulation.setDeviceMetricsOverride", **metrics)

    # The DevTools port Chromium prints on stderr ("DevTools listening on ws://127.0.0.1:P/...").
    def _devtools_port(self) -> int:
        found: list[int] = []
        seen = threading.Event()
        stderr = self._proc.stderr
        assert stderr is not None

        def read() -> None:
            for raw in stderr:  # keep draining it, or Chromium blocks on a full pipe
                line = raw.decode(errors="replace")
                if not found and "DevTools listening on ws://" in line:
                    found.append(int(line.split("ws://", 1)[1].split("/", 1)[0].rsplit(":", 1)[1]))
                    seen.set()

        threading.Thread(target=read, daemon=True).start()
        if not seen.wait(START_TIMEOUT_S):
            self.close()
            raise BrowserError(f"Chromium did not open its DevTools port in {START_TIMEOUT_S} s")
        return found[0]

    # Connect to the page target's WebSocket.
    def _connect(self, port: int):
        from websockets.sync.client import connect

        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as reply:
            targets = json.load(reply)
        pages = [t for t in targets if t.get("type") == "page"]
        if not pages:
            raise BrowserError(f"Chromium has no page target: {targets}")
        return connect(pages[0]["webSocketDebuggerUrl"], max_size=None, open_timeout=10)

    # Send one DevTools command and return its result (events in between are dropped).
    def call(self, method: str, timeout_s: float = 30.0, **params: Any) -> dict:
        self._next_id += 1
        ident = self._next_id
        self._ws.send(json.dumps({"id": ident, "method": method, "params": params}))
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError(f"{method}: no answer in {timeout_s} s")
            msg = json.loads(self._ws.recv(timeout=left))
            if msg.get("id") == ident:
                if "error" in msg:
                    raise BrowserError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    # Load `url` and wait for its load event's document to be ready.
    def open(self, url: str) -> None:
        self.call("Page.navigate", url=url)
        self.wait_for("document.readyState === 'complete'", timeout_s=15)

    # The value of a JavaScript expression in the page (JSON-serialisable values).
    def evaluate(self, expression: str) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise BrowserError(f"{expression}: {result['exceptionDetails'].get('text')}")
        return result["result"].get("value")

    # Wait until `expression` is truthy in the page; returns its value.
    def wait_for(self, expression: str, timeout_s: float = 20.0, poll_s: float = 0.05) -> Any:
        deadline = time.monotonic() + timeout_s
        while True:
            value = self.evaluate(expression)
            if value:
                return value
            if time.monotonic() > deadline:
                raise BrowserError(f"waited {timeout_s} s for {expression!r}, last {value!r}")
            time.sleep(poll_s)

    # A PNG of the viewport.
    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])

    # The page rectangle of the element `selector` matches: (left, top, width, height) in px.
    def rect(self, selector: str) -> tuple[float, float, float, float]:
        r = self.evaluate(
            f"(() => {{ const r = document.querySelector({json.dumps(selector)})"
            ".getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; })()"
        )
        if not r:
            raise BrowserError(f"no element {selector!r}")
        return (r[0], r[1], r[2], r[3])

    # Click the middle of an element as a person would: mouse moved, pressed and released there.
    def click(self, selector: str) -> None:
        left, top, width, height = self.rect(selector)
        x, y = left + width / 2, top + height / 2
        self.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
        for kind in ("mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)

    # Quit the browser (its whole process group) and remove its profile; a file a dying helper
    # process still wrote is removed on a second pass.
    def close(self) -> None:
        stack = getattr(self, "_stack", None)
        if stack is not None:
            stack.close()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self._proc.pid, 9)
        self._proc.wait(timeout=10)
        for attempt in range(CLEANUP_TRIES):
            try:
                self._profile.cleanup()
                return
            except OSError:
                if attempt == CLEANUP_TRIES - 1:
                    raise
                time.sleep(0.2)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
