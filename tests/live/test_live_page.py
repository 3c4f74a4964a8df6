"""`uktool run --live` in headless Chromium, against both emulated robots mid-run.

The paper's circle runs in real time (the Python twin paced to the wall clock; simavr a little
faster). Once the page has drawn 1.5 s of the lap, a screenshot must show the odometry path in
its colour, only part of the way round the planned circle; the numbers behind it must be the
circle's (axle midpoint 0.4 m from the centre, reference wheel speeds 0.075 and 0.125 m/s), and
every row of the log up to then, in order, with the report's odometry of its counts. A
click on STOP must then stop the robot: the run's outcome is "stopped", the STOP ramp is in the
log to its end, uktool exits 130, and the page shows the outcome and, once uktool has exited,
that it is disconnected."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

from live_run import LiveRun
from tests.e2e.test_circle_run import CIRCLE
from uktool.cli import main
from uktool.device.runlog import read_runlog
from uktool.device.session import Device
from uktool.wire import generated as g

SHOWN_TICKS = 150  # screenshot once the page has drawn this much of the lap (1.5 s of 26 s)
AXLE_RADIUS_M = 0.4  # the circle's wheels run at 0.5 m and 0.3 m: the axle's middle at 0.4 m
PLANNED_SPEED_MPS = {"left": 0.075, "right": 0.125}  # examples/circle.yaml's expected speeds


# Pixels of the screenshot inside `rect` whose colour is within `tol` of `hex_colour`: (x, y).
def pixels_of(png: bytes, rect: tuple[float, ...], hex_colour: str, tol: int = 24) -> np.ndarray:
    from PIL import Image

    left, top, width, height = (round(v) for v in rect)
    image = Image.open(io.BytesIO(png)).convert("RGB").crop((left, top, left + width, top + height))
    want = np.array([int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)])
    close = np.all(np.abs(np.asarray(image, dtype=int) - want) <= tol, axis=2)
    ys, xs = np.nonzero(close)
    return np.column_stack([xs, ys])


# Width × height of the box around some pixels.
def box_area(points: np.ndarray) -> int:
    return int(np.prod(points.max(axis=0) - points.min(axis=0) + 1))


# The screenshot shows the odometry path drawn part of the way along the planned one.
def check_partial_path(png: bytes, rect: tuple[float, ...], colour: str, out_dir: Path) -> None:
    (out_dir / "live-mid-run.png").write_bytes(png)  # kept with the test's files on failure
    odometry = pixels_of(png, rect, colour)
    planned = pixels_of(png, rect, "#9aa0a6")
    assert len(odometry) >= 30, f"{len(odometry)} pixels of the path colour {colour}"
    assert len(planned) >= 300, f"{len(planned)} pixels of the planned path"
    # 1.5 s of a 25 s circle: its box is a small part of the planned circle's
    assert box_area(odometry) < 0.25 * box_area(planned), (box_area(odometry), box_area(planned))


# The numbers the page drew: on the planned circle, at the planned wheel speeds.
def check_page_numbers(page: dict) -> None:
    lap_ticks = page["lap_ticks"]
    assert lap_ticks == 2600  # the 26 s table
    assert SHOWN_TICKS <= page["drawn_ticks"] < lap_ticks // 2
    samples = page["samples"]
    assert samples[0]["tick"] <= 2 and samples[-1]["tick"] >= SHOWN_TICKS
    for s in samples:
        r = (s["x"] ** 2 + s["y"] ** 2) ** 0.5
        assert r == pytest.approx(AXLE_RADIUS_M, abs=0.01), s
    planned_r = [(x * x + y * y) ** 0.5 for x, y in zip(*page["planned"], strict=True)]
    assert min(planned_r) == pytest.approx(AXLE_RADIUS_M, abs=2e-3)
    assert max(planned_r) == pytest.approx(AXLE_RADIUS_M, abs=2e-3)
    steady = [s for s in samples if s["t"] >= 0.5]
    for side, k in (("left", "l"), ("right", "r")):
        assert steady[-1][k + "r"] == pytest.approx(PLANNED_SPEED_MPS[side], abs=1e-3)
        mean = sum(s[k + "m"] for s in steady) / len(steady)
        assert mean == pytest.approx(PLANNED_SPEED_MPS[side], abs=5e-3), side
        assert 5 < abs(steady[-1][k + "p"]) < 100  # driving, not saturated


# The page got every row, in order, and its odometry is the report's over the same counts.
def check_page_against_log(page: dict, log: Path) -> None:
    from uktool.report.analysis import metres_per_count, odometry

    run = read_runlog(log)
    samples = page["samples"]
    assert [s["tick"] for s in samples] == run.columns["tick"][: len(samples)]
    h, n = run.header, len(samples)
    pose = odometry(
        np.arange(n + 1.0),
        np.r_[0, run.columns["left_meas_counts"][:n]],
        np.r_[0, run.columns["right_meas_counts"][:n]],
        (metres_per_count(h, "left"), metres_per_count(h, "right")),
        h.track_width_m,
        tuple(page["start"]),
    )
    drawn = np.array([[s["x"], s["y"]] for s in samples])
    assert np.abs(drawn - np.column_stack([pose.x_m[1:], pose.y_m[1:]])).max() < 1e-9


# The log of a run stopped from the page: RUNNING, then the STOP ramp to its end, motors off.
def check_stopped_log(log: Path) -> None:
    run = read_runlog(log)
    assert run.header.outcome == "stopped"
    states = run.columns["state"]
    first_stop = states.index(g.State.STOPPING)
    assert set(states[:first_stop]) == {g.State.RUNNING}
    assert first_stop >= SHOWN_TICKS
    assert states[-1] == g.State.READY  # the ramp's last frame: the motors are off
    assert run.columns["left_pwm"][-1] == 0 and run.columns["right_pwm"][-1] == 0
    ramp = len(states) - first_stop
    assert ramp <= g.STOP_DEADLINE_TICKS + 1, ramp


PAGE_NUMBERS = """({
  lap_ticks: run.hello.lap_ticks,
  planned: [run.hello.planned.x, run.hello.planned.y],
  start: run.hello.start,
  drawn_ticks: +document.getElementById('path').dataset.drawnTicks,
  samples: run.samples.slice(),
})"""


@pytest.mark.timeout(120)
def test_the_page_follows_the_run_and_its_stop_button_stops_the_robot(
    robot_factory, target, browser, tmp_path
):
    log = tmp_path / "run.csv"
    with robot_factory(realtime=1) as robot:
        main(["upload", str(CIRCLE), "--port", robot.url])  # in this process: no start-up
        with LiveRun(robot.url, CIRCLE, log) as live:
            browser.open(live.url())
            browser.wait_for("document.body.dataset.connection === 'live'")
            shown = f"+document.getElementById('path').dataset.drawnTicks >= {SHOWN_TICKS}"
            browser.wait_for(shown, timeout_s=30)
            png, rect = browser.screenshot(), browser.rect("#path")
            page = browser.evaluate(PAGE_NUMBERS)
            assert browser.evaluate("document.body.dataset.state") == "RUNNING"
            browser.click("#stop")
            code, out, err = live.wait()
        colour = browser.evaluate("document.getElementById('path').dataset.pathColour")
        check_partial_path(png, rect, colour, tmp_path)
        check_page_numbers(page)
        assert code == 130, err
        assert "uktool: stopped from the live page (STOP): the robot is stopped" in err
        assert json.loads(out)["outcome"] == "stopped"
        check_stopped_log(log)
        check_page_against_log(page, log)
        if target == "avr":  # the same device, asked afterwards (an emu:// twin restarts)
            with Device.open(robot.url) as dev:
                assert dev.status().state == g.State.READY
    browser.wait_for("document.body.dataset.outcome === 'stopped'", timeout_s=5)
    browser.wait_for("document.body.dataset.connection === 'disconnected'", timeout_s=5)
    assert "(STOP on this page)" in browser.evaluate(
        "document.getElementById('outcome').textContent"
    )
    assert browser.evaluate("document.getElementById('stop').disabled") is True
    assert +browser.evaluate("+document.getElementById('path').dataset.drawnTicks") > SHOWN_TICKS
