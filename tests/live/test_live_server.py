"""The live view without a browser: the planned path, the samples the page draws (odometry, m/s,
PWM), the server (page files, event stream, STOP, Host check, closing), the hooks of the run loop
on both emulated robots, and `run --live`'s refusals."""

from __future__ import annotations

import http.client
import json
import math
import re
import threading
import time

import pytest

from tests.e2e.test_circle_run import CIRCLE
from uktool.device.runlog import RunHeader
from uktool.live.model import LiveRun
from uktool.live.planned import MAX_POINTS, PlannedPath, StartPose, planned_path, start_of
from uktool.live.server import ASSETS, STOP_HEADER, LiveServer, asset
from uktool.wire import generated as g

HEADER = RunHeader(10_000, 1440, 0.0325, 0.2, 0x1234, port="emu://x", laps=2)
M_PER_COUNT = 2 * math.pi * 0.0325 / 1440


@pytest.fixture(scope="module")
def circle():
    """The circle mission prepared into its table (planned once)."""
    from uktool.device.upload import prepare_table

    return prepare_table(CIRCLE)


# A TELEMETRY row as uktool.device.run.telemetry_row makes it.
def row(tick: int, left: int, right: int, lap: int = 1, **fields: int) -> dict:
    out = {name: 0 for name in g.Telemetry.__dataclass_fields__}
    out.update(tick=tick, lap=lap, state=g.State.RUNNING, host_time_s=0.0)
    out.update(left_meas_counts=left, right_meas_counts=right, **fields)
    return out


def test_the_planned_path_is_the_tables_circle_from_the_plans_start(circle):
    start = start_of(circle.profile)
    # the axle's middle starts at 0.4 m and the paper's initial angle of 0.25 rad
    assert (start.x_m, start.y_m) == pytest.approx((0.4 * math.cos(0.25), 0.4 * math.sin(0.25)))
    path = planned_path(circle.data, HEADER, start)
    assert path.total_ticks == 2600
    assert len(path.x_m) <= MAX_POINTS + 2
    radius = [math.hypot(x, y) for x, y in zip(path.x_m, path.y_m, strict=True)]
    assert min(radius) == pytest.approx(0.4, abs=2e-3)
    assert max(radius) == pytest.approx(0.4, abs=2e-3)
    # 26 s at 0.1 m/s: once round (25.13 s) and 0.087 m on, back past the start
    turned = math.atan2(path.y_m[-1], path.x_m[-1]) - 0.25
    assert turned % (2 * math.pi) == pytest.approx((26.0 - 25.1327) * 0.25, abs=0.02)
    assert start_of(None) == StartPose()  # a .ukt has no plan: the origin, facing +x


def test_samples_are_odometry_in_metres_rates_in_mps_and_pwm_in_percent():
    plan = PlannedPath((0.0,), (0.0,), 100, StartPose(1.0, 2.0, math.pi / 2))
    live = LiveRun(HEADER, plan, "m.yaml")
    rate = round(0.125 / M_PER_COUNT * 0.01 * 65536)  # 0.125 m/s in Q16 counts per tick
    for k in range(1, 11):  # straight along +y: 10 counts a tick on both wheels
        live.add_row(row(k, 10 * k, 10 * k, right_ref_rate_q16=rate, left_pwm=512))
    s = live.samples[-1]
    assert (s["x"], s["y"]) == pytest.approx((1.0, 2.0 + 100 * M_PER_COUNT), abs=1e-5)
    assert s["rr"] == pytest.approx(0.125, abs=1e-4) and s["lp"] == 50.0
    assert s["t"] == pytest.approx(0.11) and s["state"] == "RUNNING"
    # an arc: left 5, right 15 counts a tick; radius (l/2)(dr + dl)/(dr - dl) = 0.2 m
    x0, y0, h0 = s["x"], s["y"], s["h"]
    for k in range(1, 101):
        live.add_row(row(k, 5 * k, 15 * k, lap=2))  # lap 2: the counts start again at zero
    turn = 100 * 10 * M_PER_COUNT / 0.2
    end = live.samples[-1]
    assert end["h"] == pytest.approx(h0 + turn, abs=1e-4)
    cx, cy = x0 - 0.2 * math.sin(h0), y0 + 0.2 * math.cos(h0)  # centre to the left
    assert end["x"] == pytest.approx(cx + 0.2 * math.sin(h0 + turn), abs=1e-4)
    assert end["y"] == pytest.approx(cy - 0.2 * math.cos(h0 + turn), abs=1e-4)


def test_the_pose_step_the_page_uses_is_the_reports_odometry():
    import numpy as np

    from uktool.device.runlog import OdometryPose, odometry_step
    from uktool.report.analysis import odometry

    rng = np.random.default_rng(7)
    left = np.cumsum(rng.integers(-3, 12, 500))
    right = np.cumsum(rng.integers(-3, 12, 500))
    start = (0.3, -0.2, 1.1)
    batch = odometry(np.arange(500.0), left, right, M_PER_COUNT, 0.2, start)
    pose, last = OdometryPose(*start), (0, 0)
    for k in range(500):
        step = ((left[k] - last[0]) * M_PER_COUNT, (right[k] - last[1]) * M_PER_COUNT)
        pose, last = odometry_step(pose, *step, 0.2), (left[k], right[k])
    want = (batch.x_m[-1], batch.y_m[-1], batch.heading_rad[-1])
    assert (pose.x_m, pose.y_m, pose.heading_rad) == pytest.approx(want, abs=1e-12)


# GET or POST `path` on the server: (status, content type, body).
def fetch(url: str, path: str, method: str = "GET", host: str | None = None, stop_header=True):
    port = int(url.rsplit(":", 1)[1].strip("/"))
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    headers = {"Host": host} if host else {}
    if stop_header:
        headers[STOP_HEADER] = "1"
    conn.request(method, path, headers=headers)
    reply = conn.getresponse()
    out = (reply.status, reply.getheader("Content-Type"), reply.read())
    conn.close()
    return out


def test_the_server_serves_the_page_files_and_refuses_other_hosts_and_paths():
    server_run = LiveRun(HEADER, PlannedPath((0.0,), (0.0,), 10, StartPose()), "m")
    server = LiveServer(server_run).start()
    try:
        code, kind, body = fetch(server.url, "/")
        assert code == 200 and kind.startswith("text/html") and b'<canvas id="path"' in body
        for path, (_name, want) in ASSETS.items():
            assert fetch(server.url, path)[:2] == (200, want), path
        assert fetch(server.url, "/other")[0] == 404
        assert fetch(server.url, "/stop", "POST", host="evil.example:80")[0] == 403
        assert fetch(server.url, "/stop", "POST", stop_header=False)[0] == 403  # not our page
        assert not server_run.stop_requested()
        state = json.loads(fetch(server.url, "/state")[2])
        assert state["hello"]["lap_ticks"] == 10 and state["samples"] == []
    finally:
        server.close()


def test_the_page_needs_nothing_from_the_network():
    page = {name: asset(name).decode() for name, _ in ASSETS.values()}
    for name, text in page.items():
        assert not re.search(r"(https?:)?//[a-z0-9.-]+\.[a-z]{2,}", text, re.I), name
    html = page["index.html"]
    referenced = set(re.findall(r'(?:src|href)="([^"]+)"', html))
    assert referenced == {"live.js", "live.css"}


# Read server-sent events from /events in a thread: (name, data) pairs as they come.
class EventReader:
    def __init__(self, url: str):
        port = int(url.rsplit(":", 1)[1].strip("/"))
        self.conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        self.conn.request("GET", "/events")
        self.reply = self.conn.getresponse()
        self.events: list[tuple[str, object]] = []
        self.closed = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        name = ""
        for raw in self.reply:
            line = raw.decode().rstrip("\n")
            if line.startswith("event: "):
                name = line[7:]
            elif line.startswith("data: "):
                self.events.append((name, json.loads(line[6:])))
        self.closed.set()

    def wait_for(self, name: str, timeout_s: float = 5) -> object:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for n, data in self.events:
                if n == name:
                    return data
            time.sleep(0.02)
        raise AssertionError(f"no {name} event in {timeout_s} s: {self.events}")


def test_the_stream_sends_rows_events_stop_and_the_outcome_then_closes():
    live = LiveRun(HEADER, PlannedPath((0.0, 1.0), (0.0, 0.0), 10, StartPose()), "m.yaml")
    server = LiveServer(live).start()
    reader = EventReader(server.url)
    try:
        hello = reader.wait_for("hello")
        assert hello["mission"] == "m.yaml" and hello["planned"] == {"x": [0, 1], "y": [0, 0]}
        live.add_row(row(1, 3, 4))
        assert [s["tick"] for s in reader.wait_for("rows")] == [1]
        live.add_event(g.Event(g.EventCode.FAULT_RAISED, g.State.FAULT, g.Fault.STALL_LEFT, 7, 0))
        assert reader.wait_for("events")[0]["faults"] == "STALL_LEFT"
        assert not live.stop_requested()
        assert fetch(server.url, "/stop", "POST")[0] == 202
        assert live.stop_requested()
        live.finish("stopped", 1, 0.5)
        end = reader.wait_for("end")
        assert end["outcome"] == "stopped" and end["stop_clicked"] is True
        assert fetch(server.url, "/stop", "POST")[0] == 409  # nothing left to stop
    finally:
        started = time.monotonic()
        server.close()
    assert reader.closed.wait(3), "the stream stayed open after close()"
    assert time.monotonic() - started < 2  # the outcome was delivered: no full grace wait


def test_run_live_refuses_a_device_that_sends_no_telemetry(circle):
    from uktool.errors import DeviceError
    from uktool.live.view import PageOptions, run_live

    header = RunHeader(10_000, 1440, 0.0325, 0.2, 1, params={"telemetry_divider": 0})

    class NoDevice:
        port = "emu://quiet"

    page = PageOptions(circle.data, circle.profile, str(CIRCLE), open_browser=False)
    with pytest.raises(DeviceError, match=r"emu://quiet: telemetry_divider is 0, so the live"):
        run_live(NoDevice(), header, None, page, lambda: None, None, print)  # type: ignore[arg-type]


def test_live_without_a_mission_is_refused_before_the_port_is_opened(capsys):
    from uktool.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["run", "--port", "/dev/no-such-port", "--live"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err == "uktool: --live needs --mission FILE: the page draws its planned path\n"


def test_the_browser_is_not_opened_when_asked_not_to(monkeypatch):
    from uktool.live.view import NO_BROWSER_ENV, browser_wanted

    monkeypatch.delenv(NO_BROWSER_ENV, raising=False)
    assert browser_wanted(False) and not browser_wanted(True)
    monkeypatch.setenv(NO_BROWSER_ENV, "1")
    assert not browser_wanted(False)
    monkeypatch.setenv(NO_BROWSER_ENV, "0")
    assert browser_wanted(False)


def test_the_browser_is_opened_on_a_desktop_only(monkeypatch):
    import webbrowser

    from uktool.live import view

    opened: list[str] = []
    said: list[str] = []
    monkeypatch.setattr(webbrowser, "open", lambda url: opened.append(url) or True)
    monkeypatch.setattr(view.sys, "platform", "linux")
    for var in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    view._open_browser("http://127.0.0.1:1/", said.append)  # a text browser would take the tty
    assert opened == [] and said == [
        "live view: no desktop browser to open here: open the address above yourself"
    ]
    monkeypatch.setenv("DISPLAY", ":0")
    view._open_browser("http://127.0.0.1:1/", said.append)
    assert opened == ["http://127.0.0.1:1/"] and len(said) == 1


def test_a_stop_asked_before_the_run_sends_no_run(robot_factory, tmp_path):
    from uktool.device.run import run_table
    from uktool.device.runlog import read_runlog
    from uktool.device.session import Device

    log = tmp_path / "run.csv"
    with robot_factory() as robot, Device.open(robot.url) as dev:
        before = dev.status()
        header = RunHeader(10_000, 1440, 0.0325, 0.2, before.table_crc32, laps=3)
        result = run_table(dev, header, log, stop_requested=lambda: True)
        after = dev.status()
    assert (result.outcome, result.rows) == ("stopped", 0)
    assert after.state == before.state and after.run_tick == before.run_tick
    assert read_runlog(log).header.outcome == "stopped" and len(read_runlog(log)) == 0
