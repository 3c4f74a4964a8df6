"""The report against a truth CSV: synthetic truth with known deviations from the odometry or the
plan of examples/circle.yaml, and the one-line errors for bad truth input.

The run log is tests/report/test_html.py's synthetic one (each wheel's counts follow the plan),
so its odometry lies within a fraction of a millimetre of the planned circle."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tests.report.test_analysis import PERIOD_US
from tests.report.test_html import write_laps
from uktool.device.runlog import RunLog
from uktool.mission.load import load_mission
from uktool.planning.motion import Profile
from uktool.planning.planner import plan
from uktool.report.analysis import Pose as Track
from uktool.report.analysis import build_report, planned_pose, tick_time_s
from uktool.report.html import (
    TRUE_PATH_CAPTION,
    build_field_report,
    field_json,
    render_html,
)
from uktool.report.truth import TruthInput, gate_lap_time
from uktool.world.truth import COLUMNS, Pose, TruthRow, TruthWriter

MISSION = Path(__file__).resolve().parents[2] / "examples" / "circle.yaml"
SHIFT_M = 0.010  # the lateral offset of the shifted truth

# (x, y, heading) in the plan's frame at each tick of a run
PoseAt = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@pytest.fixture(scope="module")
def profile() -> Profile:
    """The plan of examples/circle.yaml (one lap of 25.13 s in a 26 s profile)."""
    return plan(load_mission(MISSION))


@pytest.fixture
def run_log(tmp_path, profile) -> tuple[Path, RunLog]:
    """A one-lap run log whose counts follow the plan (ticks 0 .. 2599)."""
    path = tmp_path / "run.csv"
    return path, write_laps(path, profile, [(1.0, 1.0)])


# Truth rows of one run from poses in the plan's frame, written relative to the start pose.
def truth_rows(run: int, ticks: np.ndarray, pose_at: PoseAt, start: Pose) -> list[TruthRow]:
    x, y, h = pose_at(ticks)
    rows = []
    for k, xi, yi, hi in zip(ticks, x, y, h, strict=True):
        p = Pose(float(xi), float(yi), float(hi)).relative_to(start)
        rows.append(
            TruthRow(run, int(k), int(k) * PERIOD_US * 1e-6, p.x_m, p.y_m, p.heading_rad, 0.0, 0.0)
        )
    return rows


# Write a truth CSV holding the given runs' rows.
def write_truth(path: Path, rows: list[TruthRow]) -> Path:
    with path.open("w") as f:
        w = TruthWriter(f)
        for r in rows:
            w.write(r)
    return path


# The planned start pose of a profile.
def start_of(profile: Profile) -> Pose:
    p = planned_pose(profile)
    return Pose(float(p.x_m[0]), float(p.y_m[0]), float(p.heading_rad[0]))


# The report's odometry of a log, shifted `offset_m` to the left of its heading, by tick.
def shifted_odometry(log: RunLog, profile: Profile, offset_m: float) -> PoseAt:
    odo = build_report(log, profile).measured
    by_tick = {int(k): i + 1 for i, k in enumerate(log.columns["tick"])}

    # The shifted odometry pose at each tick.
    def at(ticks: np.ndarray):
        i = np.array([by_tick[int(k)] for k in ticks])
        h = odo.heading_rad[i]
        return odo.x_m[i] - offset_m * np.sin(h), odo.y_m[i] + offset_m * np.cos(h), h

    return at


# The plan replayed `scale` times slower (scale < 1: faster), on the report's clock.
def time_scaled_plan(profile: Profile, scale: float) -> PoseAt:
    p = planned_pose(profile)

    # The planned pose at tick time / scale.
    def at(ticks: np.ndarray):
        t = tick_time_s(ticks, PERIOD_US) / scale
        return (
            np.interp(t, p.t_s, p.x_m),
            np.interp(t, p.t_s, p.y_m),
            np.interp(t, p.t_s, p.heading_rad),
        )

    return at


# Run `uktool report` with arguments; (exit status, stdout, stderr).
def cli(capsys, *args: str) -> tuple[int, str, str]:
    from uktool.cli import main

    capsys.readouterr()
    try:
        main(["report", *args])
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_truth_shifted_sideways_from_the_odometry(tmp_path, profile, run_log, capsys):
    log_path, log = run_log
    ticks = np.asarray(log.columns["tick"])
    rows = truth_rows(1, ticks, shifted_odometry(log, profile, SHIFT_M), start_of(profile))
    truth = write_truth(tmp_path / "truth.csv", rows)
    args = (str(log_path), "--mission", str(MISSION), "--truth", str(truth))
    code, out, err = cli(capsys, *args)
    assert code == 0, err
    t = json.loads(cli(capsys, *args, "--json")[1])["truth"]
    assert {
        "lap_time_s",
        "lap_time_error_pct",
        "path_error_max_m",
        "path_error_rms_m",
        "final_position_error_m",
        "odometry_drift_max_m",
        "run",
        "rows",
    } <= set(t)
    assert t["run"] == 1 and t["lap"] == 1 and t["rows"] == len(ticks)
    assert t["measured_by"] == "truth"
    assert t["odometry_drift_max_m"] == pytest.approx(SHIFT_M, abs=1e-6)
    assert t["path_error_max_m"] == pytest.approx(SHIFT_M, abs=0.5e-3)
    assert t["path_error_rms_m"] == pytest.approx(SHIFT_M, abs=0.5e-3)
    assert t["final_position_error_m"] == pytest.approx(SHIFT_M, abs=0.5e-3)
    # inside the circle by 10 mm: the gate is crossed at the same moment as on the plan
    assert t["lap_time_s"] == pytest.approx(profile.lap_time_s, abs=0.02)
    assert abs(t["lap_time_error_pct"]) < 0.1
    # the terminal says which figures are odometry and which are truth
    assert "measured by odometry (the robot's own encoders) above; by truth below" in out
    assert f"truth: {truth} run 1 against lap 1 ({len(ticks)} rows)" in out
    assert "  odometry drift: max 10.0 mm\n" in out
    assert "  path error: max 10.1 mm, rms 10.0 mm\n" in out  # 0.1 mm: the odometry's own


@pytest.mark.parametrize("scale", [0.97, 1.02])
def test_time_scaled_truth_moves_the_true_lap_by_the_scale(
    tmp_path, profile, run_log, capsys, scale
):
    log_path, log = run_log
    ticks = np.asarray(log.columns["tick"])
    rows = truth_rows(1, ticks, time_scaled_plan(profile, scale), start_of(profile))
    truth = write_truth(tmp_path / "truth.csv", rows)
    out = cli(capsys, str(log_path), "-m", str(MISSION), "--truth", str(truth), "--json")[1]
    t = json.loads(out)["truth"]
    assert t["lap_time_planned_s"] == pytest.approx(2 * math.pi / 0.25, abs=1e-6)
    assert t["lap_time_s"] == pytest.approx(scale * profile.lap_time_s, abs=0.01)
    assert t["lap_time_error_pct"] == pytest.approx(100 * (scale - 1), abs=0.05)
    assert t["path_error_max_m"] < 0.5e-3  # on the planned circle, only late or early


def test_gate_needs_the_robot_to_have_gone_around(profile):
    planned = planned_pose(profile)
    half = planned.t_s <= 0.5 * profile.lap_time_s
    back_and_forth = Track(  # to half-way round and back again: crosses the gate backwards only
        np.concatenate([planned.t_s[half], planned.t_s[half][-1] + planned.t_s[half]]),
        np.concatenate([planned.x_m[half], planned.x_m[half][::-1]]),
        np.concatenate([planned.y_m[half], planned.y_m[half][::-1]]),
        np.concatenate([planned.heading_rad[half], planned.heading_rad[half][::-1]]),
    )
    assert gate_lap_time(back_and_forth, planned, profile.lap_time_s) is None
    assert gate_lap_time(planned, planned, profile.lap_time_s) == pytest.approx(
        profile.lap_time_s, abs=1e-3
    )
    assert gate_lap_time(planned, planned, None) is None


def test_open_path_has_no_true_lap(tmp_path, profile, run_log):
    _, log = run_log
    open_profile = replace(profile, lap_time_s=None)
    ticks = np.asarray(log.columns["tick"])
    rows = truth_rows(1, ticks, shifted_odometry(log, profile, SHIFT_M), start_of(profile))
    fr = build_field_report(log, open_profile, str(MISSION), "open", TruthInput("t.csv", rows))
    t = field_json(fr)["truth"]
    assert t["lap_time_s"] is None and t["lap_time_error_pct"] is None
    assert t["path_error_max_m"] == pytest.approx(SHIFT_M, abs=0.5e-3)
    from uktool.commands.report import format_report

    assert "  lap time: n/a (open path)" in format_report(field_json(fr))


def test_a_run_cut_short_says_its_lap_is_not_completed(tmp_path, profile, capsys):
    log = tmp_path / "cut.csv"
    write_laps(log, profile, [(1.0, 1.0)], skip_ticks=range(300, 2600))  # 3 s of 25.13 s
    code, out, err = cli(capsys, str(log), "--mission", str(MISSION))
    assert code == 0, err
    assert "lap time: not completed (25.13 s planned)\n" in out


def test_default_run_is_the_last_and_the_lap_the_last(tmp_path, profile, capsys):
    log_path = tmp_path / "run.csv"
    log = write_laps(log_path, profile, [(1.0, 1.0), (1.0, 1.0)])
    start = start_of(profile)
    ticks = np.asarray(log.lap(1).columns["tick"])
    rows = [
        *truth_rows(1, ticks, shifted_odometry(log.lap(1), profile, 0.020), start),
        *truth_rows(2, ticks, shifted_odometry(log.lap(2), profile, 0.005), start),
    ]
    truth = write_truth(tmp_path / "truth.csv", rows)
    args = (str(log_path), "-m", str(MISSION), "--truth", str(truth), "--json")
    last = json.loads(cli(capsys, *args)[1])["truth"]
    assert (last["run"], last["lap"]) == (2, 2)
    assert last["odometry_drift_max_m"] == pytest.approx(0.005, abs=1e-6)
    first = json.loads(cli(capsys, *args, "--truth-run", "1", "--truth-lap", "1")[1])["truth"]
    assert (first["run"], first["lap"]) == (1, 1)
    assert first["odometry_drift_max_m"] == pytest.approx(0.020, abs=1e-6)


def test_report_with_truth_draws_and_tabulates_it(tmp_path, profile, run_log, monkeypatch):
    from uktool.report import run_figures
    from uktool.report.html import write_field_report

    _, log = run_log
    ticks = np.asarray(log.columns["tick"])
    rows = truth_rows(1, ticks, shifted_odometry(log, profile, SHIFT_M), start_of(profile))
    fr = build_field_report(log, profile, str(MISSION), "circle", TruthInput("truth.csv", rows))
    legends: dict[str, list[str]] = {}
    save = run_figures._save

    # Note each figure's legend texts, then save it as usual.
    def keep_legends(plt, fig, path):
        legends[path.name] = [
            t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()
        ]
        return save(plt, fig, path)

    monkeypatch.setattr(run_figures, "_save", keep_legends)
    write_field_report(fr, tmp_path / "out")
    assert legends["run-path.png"] == ["planned", "measured (odometry)", "lap 1 (truth, run 1)"]
    assert "truth (lap 1, run 1)" in legends["run-tracking-errors.png"]
    page = (tmp_path / "out" / "report.html").read_text()
    assert '<table id="truth">' in page and TRUE_PATH_CAPTION in page
    assert "are <b>truth</b>: the chassis' true pose from <code>truth.csv</code>" in page
    assert "<b>odometry</b>" in page
    t = field_json(fr)["truth"]
    table = page.split('<table id="truth">', 1)[1].split("</table>", 1)[0]
    for key in ("path_error_max_m", "final_position_error_m", "odometry_drift_max_m"):
        assert f"<td>{1000 * t[key]:.2f}</td>" in table, key


def test_report_without_truth_says_its_figures_are_odometry(profile, run_log, capsys):
    log_path, log = run_log
    code, out, _ = cli(capsys, str(log_path), "-m", str(MISSION))
    assert code == 0
    assert out.rstrip().splitlines()[-1] == (
        "measured by odometry (the robot's own encoders), no truth file given"
    )
    numbers = json.loads(cli(capsys, str(log_path), "-m", str(MISSION), "--json")[1])
    assert numbers["measured_by"] == "odometry" and numbers["truth"] is None
    assert all(lap["measured_by"] == "odometry" for lap in numbers["laps"])
    fr = build_field_report(log, profile, str(MISSION), "circle")
    page = render_html(field_json(fr), {}, "circle", {})
    said = page.split('<p id="measured-by">', 1)[1].split("</p>", 1)[0]
    assert "is <b>odometry</b>: measured against the robot's own encoders" in said
    assert "No truth file was given." in said and '<table id="truth">' not in page


# A truth file's text with the good header and one row per tick of the synthetic log.
def good_truth_text(profile: Profile, log: RunLog) -> str:
    ticks = np.asarray(log.columns["tick"])
    rows = truth_rows(1, ticks, shifted_odometry(log, profile, 0.0), start_of(profile))
    lines = [",".join(COLUMNS)] + [
        ",".join(str(v) for v in (r.run, r.tick, r.t_s, r.x_m, r.y_m, r.heading_rad, 0, 0))
        for r in rows
    ]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("missing", r"^uktool: {f}: file: cannot read \(No such file or directory\)$"),
        ("header", r"^uktool: {f}: header: must be run,tick,t_s,.*, got run,tick,x$"),
        ("value", r"^uktool: {f}: line 3\.x_m: not a number: 'wide'$"),
        ("empty-run", r"^uktool: {f}: rows: no truth rows after the header$"),
        ("run", r"^uktool: {f}: run: no run 5 in the file \(it holds runs 1\)$"),
        (
            "short",
            r"^uktool: {f}: run 1 tick: no tick 2000 \(600 of the run log's lap 1 ticks "
            r"0-2599 missing; the run holds ticks 0-1999\)$",
        ),
        ("twice", r"^uktool: {f}: run 1 tick: tick 7 appears twice$"),
        ("lap", r"^uktool: run log: lap: no lap 3 \(it holds laps 1\)$"),
    ],
)
def test_bad_truth_is_one_line_naming_file_field_and_value(
    tmp_path, profile, run_log, capsys, case, expected
):
    log_path, log = run_log
    truth = tmp_path / "truth.csv"
    lines = good_truth_text(profile, log).splitlines()
    extra: list[str] = []
    if case == "header":
        lines[0] = "run,tick,x"
    elif case == "value":
        cells = lines[2].split(",")
        lines[2] = ",".join([*cells[:3], "wide", *cells[4:]])
    elif case == "empty-run":
        lines = lines[:1]
    elif case == "run":
        extra = ["--truth-run", "5"]
    elif case == "short":
        lines = lines[: 1 + 2000]
    elif case == "twice":
        lines.insert(9, lines[8])
    elif case == "lap":
        extra = ["--truth-lap", "3"]
    if case != "missing":
        truth.write_text("\n".join(lines) + "\n")
    code, out, err = cli(capsys, str(log_path), "-m", str(MISSION), "--truth", str(truth), *extra)
    assert code == 2 and out == ""
    assert re.match(expected.format(f=re.escape(str(truth))), err.rstrip("\n")), err
    assert err.count("\n") == 1  # one line


def test_truth_run_needs_a_truth_file(run_log, capsys):
    log_path, _ = run_log
    code, _, err = cli(capsys, str(log_path), "-m", str(MISSION), "--truth-run", "1")
    assert code == 2 and err == "uktool: --truth-run and --truth-lap need --truth FILE\n"
