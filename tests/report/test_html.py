"""The field-trial report: lap splitting, telemetry health, and the HTML page in a real browser.

The run logs are synthetic with answers known in closed form (tests/host/test_report.py's circle:
each wheel's counts follow the plan scaled by a gain), written as two laps back to back."""

from __future__ import annotations

import base64
import functools
import html
import json
import math
import shutil
import struct
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from tests.report.test_analysis import (
    CPR,
    OMEGA,
    PERIOD_US,
    TRACK_M,
    WHEEL_R,
    circle_profile,
    telemetry_row,
)
from uktool.device.runlog import COLUMNS, RunHeader, RunLogWriter, read_runlog
from uktool.report.html import build_field_report, field_json, telemetry_health

PARAMS = {"kp": 524288, "ff_left": 1966080, "deadband_left": 80, "telemetry_divider": 1}
CIRCLE = Path(__file__).resolve().parents[2] / "examples" / "circle.yaml"


# The table CRC and SHA-256 a run of examples/circle.yaml records (what `report` checks).
@functools.cache
def circle_identity() -> tuple[int, str]:
    from uktool.device.upload import prepare_table

    table = prepare_table(CIRCLE)
    assert table.source_sha256 is not None
    return table.crc32, table.source_sha256


# A run log of `len(gains)` laps; lap i's measured counts are the plan times gains[i] per wheel.
def write_laps(
    path: Path,
    profile,
    gains: list[tuple[float, float]],
    skip_ticks=(),
    flags_at: dict[int, int] | None = None,
):
    crc, sha = circle_identity()
    header = RunHeader(
        PERIOD_US,
        CPR,
        WHEEL_R,
        TRACK_M,
        crc,
        mission="circle.yaml",
        firmware="0.1.0 build 00000000 board EMULATOR",
        params=PARAMS,
        laps=len(gains),
        table_bytes=54,
        mission_sha256=sha,
        uktool_version="0.1.0",
        host="bench",
    )
    n = int(profile.duration_s * 1e6 / PERIOD_US)
    with RunLogWriter(path, header) as w:
        for lap, (gl, gr) in enumerate(gains, 1):
            for k in range(n):
                if k in skip_ticks:
                    continue
                row = telemetry_row(profile, k, gl, gr)
                row |= {"lap": lap, "flags": (flags_at or {}).get(k, 0)}
                w.write(row)
        w.close("completed")
    return read_runlog(path)


def test_each_lap_is_reported_against_the_plan(tmp_path):
    profile = circle_profile()
    # lap 2: both wheels 2 % fast, so the heading turns 2 % faster and the lap is 2 % shorter
    log = write_laps(tmp_path / "run.csv", profile, [(1.0, 1.0), (1.02, 1.02)])
    assert log.lap_numbers() == [1, 2] and len(log.lap(2)) == len(log) // 2
    numbers = field_json(build_field_report(log, profile, "circle.yaml", "circle"))
    planned = 2 * math.pi / OMEGA
    lap1, lap2 = numbers["laps"]
    assert numbers["lap_time_s"] == lap1["lap_time_s"]  # the old keys are lap 1's
    assert lap1["lap_time_s"] == pytest.approx(planned, abs=0.02)
    assert lap2["lap_time_s"] == pytest.approx(planned / 1.02, abs=0.02)
    for side in ("left", "right"):
        assert lap2["travel_error_pct"][side] == pytest.approx(2.0, abs=0.05)
    assert numbers["provenance"]["table_crc32"] == f"0x{circle_identity()[0]:08x}"
    assert numbers["provenance"]["mission_sha256"] == circle_identity()[1]


def test_health_counts_lost_frames_saturation_and_dropped_sends(tmp_path):
    profile = circle_profile(2.0)
    log = write_laps(
        tmp_path / "run.csv",
        profile,
        [(1.0, 1.0)],
        skip_ticks={50, 51, 52},
        flags_at={10: 1, 11: 1 | 8, 12: 2},
    )
    h = telemetry_health(log)
    assert h.rows == 197 and h.ticks_missing == 3 and h.tx_dropped_rows == 1
    assert h.saturated_pct["left"] == pytest.approx(100 * 2 / 197)
    assert h.saturated_pct["right"] == pytest.approx(100 * 1 / 197)


def test_version_1_logs_are_read_as_one_lap(tmp_path):
    profile = circle_profile(1.0)
    log = write_laps(tmp_path / "new.csv", profile, [(1.0, 1.0)])
    lines = (tmp_path / "new.csv").read_text().splitlines()
    old = []
    for line in lines:
        if line.startswith("# format"):
            line = '# format: "uktool-run-log/1"'
        elif not line.startswith("#"):
            cells = line.split(",")[: len(COLUMNS)]  # version 1: no lap, no SI columns
            line = ",".join(cells[:1] + cells[2:])
        old.append(line)
    (tmp_path / "old.csv").write_text("\n".join(old) + "\n")
    again = read_runlog(tmp_path / "old.csv")
    assert again.columns == log.columns and again.lap_numbers() == [1]


class _Page(HTMLParser):
    """Collects what a self-contained page must and must not hold."""

    def __init__(self):
        super().__init__()
        self.imgs: list[dict] = []
        self.external: list[str] = []
        self.scripts = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs.append(a)
        if tag == "script":
            self.scripts += 1
        for key in ("src", "href"):
            if key in a and not a[key].startswith(("data:", "#")):
                self.external.append(f"{tag} {key}={a[key][:60]}")


# Chromium (Debian's `chromium`), headless, with a throw-away profile; skipped when missing.
def chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("chromium not installed (Debian: apt-get install chromium)")
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={tmp_path / 'chromium-profile'}",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=False)


# Width and height from a PNG's IHDR chunk.
def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


PROBE = """<script>window.addEventListener('load', () => {
  const imgs = [...document.images].map(i => [i.dataset.file, i.complete, i.naturalWidth,
                                              i.naturalHeight]);
  const pre = document.createElement('pre'); pre.id = 'probe';
  pre.textContent = JSON.stringify({imgs, text: document.body.innerText});
  document.body.appendChild(pre);
});</script>"""


def test_html_report_renders_in_chromium_with_its_figures_and_numbers(tmp_path):
    from uktool.cli import main
    from uktool.mission.load import load_mission
    from uktool.planning.planner import plan

    mission = Path(__file__).resolve().parents[2] / "examples" / "circle.yaml"
    profile = plan(load_mission(mission))
    log_path = tmp_path / "run.csv"
    write_laps(log_path, profile, [(1.0, 1.0), (0.99, 1.01)])
    out = tmp_path / "report"
    main(["report", str(log_path), "--mission", str(mission), "-o", str(out), "--json"])
    numbers = field_json(
        build_field_report(read_runlog(log_path), profile, str(mission), "paper-circle")
    )
    page = (out / "report.html").read_text()
    parsed = _Page()
    parsed.feed(page)
    assert parsed.external == [] and parsed.scripts == 0  # self-contained, no scripts
    names = [i["data-file"] for i in parsed.imgs]
    assert names == [
        "run-path.png",
        "run-wheel-rates.png",
        "run-tracking-errors.png",
        "run-pwm.png",
    ]
    sizes = {}
    for img in parsed.imgs:
        data = base64.b64decode(img["src"].split(",", 1)[1])
        assert data == (out / img["data-file"]).read_bytes()  # the PNG beside the page
        sizes[img["data-file"]] = png_size(data)
    # Render it: a copy with a probe script that reports what the browser decoded.
    probed = tmp_path / "probed.html"
    probed.write_text(page.replace("</body>", PROBE + "</body>"))
    dom = chromium(tmp_path, "--virtual-time-budget=5000", "--dump-dom", probed.as_uri())
    assert dom.returncode == 0, dom.stderr[-2000:]
    probe = json.loads(html.unescape(_between(dom.stdout, '<pre id="probe">', "</pre>")))
    for name, complete, width, height in probe["imgs"]:
        assert complete and (width, height) == sizes[name], name
    text = probe["text"]
    for lap in numbers["laps"]:
        assert f"{lap['lap_time_s']:.2f} s" in text
        assert f"{lap['travel_error_pct']['left']:+.3f}" in text
    assert "27.83 s" in text and "25.13 s" in text and f"0x{circle_identity()[0]:08x}" in text
    assert "completed" in text and "telemetry frames missing" in text
    shot = tmp_path / "shot.png"
    done = chromium(
        tmp_path, "--window-size=1000,2400", f"--screenshot={shot}", (out / "report.html").as_uri()
    )
    assert done.returncode == 0 and png_size(shot.read_bytes()) == (1000, 2400)
    from PIL import Image

    with Image.open(shot) as im:  # the page drew text, tables and a figure, not a blank sheet
        grey = im.convert("L").histogram()
        inked = sum(grey[:240]) / sum(grey)  # share of pixels that are not (near) white
        colours = len(im.convert("RGB").getcolors(maxcolors=1 << 16) or range(1 << 16))
    assert 0.02 < inked < 0.6 and colours > 50, (inked, colours)


# The text between two markers.
def _between(text: str, start: str, end: str) -> str:
    i = text.index(start) + len(start)
    return text[i : text.index(end, i)]
