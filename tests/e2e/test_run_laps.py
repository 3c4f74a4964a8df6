"""`uktool run --laps N` and the start countdown on both emulated robots.

Each lap is one RUN of the stored table: the log is continuous, with a lap column, and every lap
must hold the closed-loop accuracy of a single run (lap time within 0.5 % of the plan, wheel travel
within 1 %, as tests/e2e/test_circle_run.py asks with a ±20 % motor gain mismatch). The log header
must trace the run to the mission file, the table, the firmware, the parameters and the host."""

from __future__ import annotations

import hashlib
import json
import platform
import re
import sys
import time

import pytest

from tests.e2e.test_circle_run import CIRCLE, MISMATCH, uktool
from uktool import __version__
from uktool.protocol import generated as g
from uktool.runlog import read_runlog


@pytest.mark.timeout(600)
def test_two_laps_back_to_back_are_logged_traced_and_reported(robot_factory, tmp_path):
    log_path = tmp_path / "run.csv"
    with robot_factory(mismatch=MISMATCH) as robot:
        up = json.loads(uktool("upload", str(CIRCLE), "--port", robot.url, "--json"))
        run = json.loads(uktool("run", "--port", robot.url, "--laps", "2", "--log",
                                str(log_path), "--mission", str(CIRCLE), "--json"))
    assert run["outcome"] == "completed" and run["laps"] == 2
    log = read_runlog(log_path)
    h = log.header
    assert h.mission == str(CIRCLE)
    assert h.mission_sha256 == hashlib.sha256(CIRCLE.read_bytes()).hexdigest()
    assert f"0x{h.table_crc32:08x}" == up["crc32"] and h.table_bytes == up["size_bytes"]
    fw = re.fullmatch(r"\d+\.\d+\.\d+ build [0-9a-f]{8} board (\w+)", h.firmware)
    assert fw and fw.group(1) in {b.name for b in g.Board}, h.firmware
    assert set(h.params) == {p[1] for p in g.PARAMS}
    assert h.uktool_version == __version__ and h.host == platform.node()
    assert h.laps == 2 and h.outcome == "completed"
    assert log.lap_numbers() == [1, 2]
    for n in (1, 2):
        ticks = log.lap(n).columns["tick"]
        assert ticks[0] == 1 and ticks[-1] >= 2513  # each lap runs the 25.13 s lap and more
    report = json.loads(uktool("report", str(log_path), "--mission", str(CIRCLE), "--json"))
    assert len(report["laps"]) == 2
    for lap in report["laps"]:
        assert lap["lap_time_planned_s"] == pytest.approx(25.1327, abs=1e-3)
        assert abs(lap["lap_time_error_pct"]) <= 0.5, lap
        for side in ("left", "right"):
            assert abs(lap["travel_error_pct"][side]) <= 1.0, (lap["lap"], side)


# Run `uktool ARGS` in this process: (exit status, stderr), recording when RUN requests go out.
def run_inprocess(monkeypatch, capsys, args: list[str]) -> tuple[int, str, list[float]]:
    from uktool.cli import main
    from uktool.protocol.device import Device

    sent: list[float] = []
    real_run = Device.run

    def spy(self, table_crc32=None):
        sent.append(time.monotonic())
        return real_run(self, table_crc32)

    monkeypatch.setattr(Device, "run", spy)
    try:
        main(args)
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().err, sent


@pytest.mark.timeout(300)
def test_countdown_delays_the_start_and_ctrl_c_during_it_sends_nothing(robot_factory, tmp_path,
                                                                       monkeypatch, capsys):
    real_sleep = time.sleep

    def interrupted_in_countdown(seconds):
        if sys._getframe(1).f_code.co_name == "countdown":
            raise KeyboardInterrupt
        real_sleep(seconds)

    from uktool.trajectory.standstill import table_of_size

    short = tmp_path / "short.ukt"  # stands still for 30 ticks: the runs end at once
    short.write_bytes(table_of_size(100))
    with robot_factory() as robot:
        uktool("upload", str(short), "--port", robot.url, "--json")
        monkeypatch.setattr(time, "sleep", interrupted_in_countdown)
        code, err, sent = run_inprocess(monkeypatch, capsys, [
            "run", "--port", robot.url, "--countdown", "5", "--log", str(tmp_path / "x.csv")])
        monkeypatch.setattr(time, "sleep", real_sleep)
        assert code == 130 and "countdown cancelled: nothing was sent to the robot" in err
        assert sent == [] and not (tmp_path / "x.csv").exists()
        status = json.loads(uktool("status", "--port", robot.url, "--json"))
        assert status["state"] == "READY", status
        start = time.monotonic()
        code, err, sent = run_inprocess(monkeypatch, capsys, [
            "run", "--port", robot.url, "--countdown", "1.5", "--json"])
        assert code == 0, err
        assert len(sent) == 1 and sent[0] - start >= 1.5
        assert "starting in 2 s" in err and "starting in 1 s" in err
        code, err, sent = run_inprocess(monkeypatch, capsys, ["run", "--port", robot.url,
                                                              "--json"])
        assert code == 0 and len(sent) == 1 and "starting in" not in err  # emulators: no wait
