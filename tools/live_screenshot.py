#!/usr/bin/env python3
"""Draw docs/figures/live-view.png: the page of `uktool run --live` a third of the way round the
paper's circle, taken in headless Chromium from a real run on the Python emulator (real time,
a ±20 % motor gain mismatch that the closed loop corrects), which is then stopped with the
page's STOP button.

Usage: live_screenshot.py ROOT    (needs Debian's chromium, as the live view's tests do)
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

SHOWN_TICKS = 900  # 9 s of the 26 s lap


# Upload the circle, run it live, photograph the page, press STOP.
def main(root: Path) -> int:
    sys.path.insert(0, str(root / "tools"))
    from headless_chromium import Chromium, find_chromium
    from live_run import LiveRun

    chromium = find_chromium()
    if chromium is None:
        sys.exit("live_screenshot: chromium not found (apt-get install chromium)")
    out = root / "docs" / "figures" / "live-view.png"
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)  # as in docs/field-trial.md: my-circle.yaml in the working directory
        shutil.copyfile(root / "examples" / "circle.yaml", work / "my-circle.yaml")
        port = "emu://trial?realtime=1&mismatch=0.2&state=emu.json"
        upload = [sys.executable, "-m", "uktool", "upload", "my-circle.yaml", "--port", port]
        subprocess.run(upload, check=True, capture_output=True, cwd=work)
        mission = Path("my-circle.yaml")
        with LiveRun(port, mission, cwd=work) as live, Chromium(chromium, 1280, 680) as browser:
            browser.open(live.url())
            drawn = f"+document.getElementById('path').dataset.drawnTicks >= {SHOWN_TICKS}"
            browser.wait_for(drawn, timeout_s=60)
            out.write_bytes(browser.screenshot())
            browser.click("#stop")
            code, _, err = live.wait()
    if code != 130:
        sys.exit(f"live_screenshot: the run did not end by its STOP (exit {code}): {err}")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()))
