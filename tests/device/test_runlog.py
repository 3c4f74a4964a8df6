"""Run logs: every header field survives a round trip, laps split, bad headers name the field."""

from __future__ import annotations

import dataclasses
import math

import pytest

from uktool.device.runlog import COLUMNS, FORMAT, SI_COLUMNS, RunHeader, RunLogWriter, read_runlog
from uktool.errors import InputError

HEADER = RunHeader(
    10_000,
    1440,
    0.0325,
    0.2,
    0xDEADBEEF,
    mission="examples/circle.yaml",
    firmware="0.1.0 build 0000abcd board UNO",
    port="/dev/ttyACM0",
    started_utc="2026-12-13T06:00:00+00:00",
    params={"kp": 524288, "ki": 32768},
    laps=3,
    table_bytes=54,
    mission_sha256="0f" * 32,
    uktool_version="0.1.0",
    host="field-laptop",
)


def _row(lap: int, tick: int) -> dict:
    return {c: 0 for c in COLUMNS} | {
        "host_time_s": tick * 0.01,
        "lap": lap,
        "tick": tick,
        "left_meas_counts": -tick,
        "right_pwm": 1024,
    }


def write(path, header=HEADER, laps=3, ticks=5, outcome="completed"):
    with RunLogWriter(path, header) as w:
        for lap in range(1, laps + 1):
            for k in range(1, ticks + 1):
                w.write(_row(lap, k))
        w.close(outcome)
    return path


def test_every_header_field_round_trips(tmp_path):
    log = read_runlog(write(tmp_path / "run.csv"))
    assert log.header == dataclasses.replace(HEADER, outcome="completed")
    assert (tmp_path / "run.csv").read_text().startswith(f'# format: "{FORMAT}"\n')


def test_laps_split_with_ticks_starting_again(tmp_path):
    log = read_runlog(write(tmp_path / "run.csv"))
    assert len(log) == 15 and log.lap_numbers() == [1, 2, 3]
    lap2 = log.lap(2)
    assert lap2.columns["tick"] == [1, 2, 3, 4, 5] and set(lap2.columns["lap"]) == {2}
    assert lap2.columns["left_meas_counts"] == [-1, -2, -3, -4, -5]
    assert lap2.header is log.header


def test_rows_without_a_lap_are_lap_one(tmp_path):
    with RunLogWriter(tmp_path / "run.csv", HEADER) as w:
        row = _row(1, 1)
        del row["lap"]
        w.write(row)
    assert read_runlog(tmp_path / "run.csv").columns["lap"] == [1]


@pytest.mark.parametrize(
    "field, value, expected",
    [
        ("counts_per_rev", 0, "counts_per_rev: must be an integer >= 1, got 0"),
        ("period_us", "fast", "period_us: must be an integer >= 1, got 'fast'"),
        ("wheel_radius_m", -0.1, "wheel_radius_m: must be a number >= 0, got -0.1"),
        ("laps", 0, "laps: must be an integer >= 1, got 0"),
        ("table_crc32", 1.5, "table_crc32: must be an integer >= 0, got 1.5"),
    ],
)
def test_bad_header_values_name_the_field(tmp_path, field, value, expected):
    path = write(tmp_path / "run.csv")
    text = path.read_text().splitlines()
    text = [
        f"# {field}: {value!r}".replace("'", '"') if ln.startswith(f"# {field}:") else ln
        for ln in text
    ]
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(InputError) as err:
        read_runlog(path)
    assert str(err.value) == f"run.csv: {expected}"


def test_a_bad_log_is_one_line_from_the_cli(tmp_path, capsys):
    from uktool.cli import main

    path = write(tmp_path / "run.csv")
    path.write_text(path.read_text().replace("# format: ", '# format: "other"\n# x: '))
    with pytest.raises(SystemExit) as done:
        main(["report", str(path), "--mission", "examples/circle.yaml"])
    err = capsys.readouterr().err
    assert done.value.code == 2
    assert err == f"uktool: run.csv: format: not a uktool run log (want {FORMAT}), got 'other'\n"


# SI columns: what each wheel's metres, m/s and the odometry are, in closed form.
M_PER_COUNT = 2 * math.pi * 0.0325 / 1440  # 141.8 µm of wheel travel per count


def _arc_row(lap: int, tick: int, left: int, right: int) -> dict:
    return {c: 0 for c in COLUMNS} | {
        "lap": lap,
        "tick": tick,
        "left_ref_counts": left + 1,
        "left_meas_counts": left,
        "right_ref_counts": right - 1,
        "right_meas_counts": right,
        "left_ref_rate_q16": 65536 * 3,
        "left_meas_rate_q16": -65536,
        "right_ref_rate_q16": 65536 * 5,
        "right_meas_rate_q16": 32768,
    }


# A log of `laps` laps of `ticks` rows; the wheels advance (left, right) counts a tick.
def write_arc(path, left: int, right: int, laps: int = 2, ticks: int = 200, header=HEADER):
    with RunLogWriter(path, header) as w:
        for lap in range(1, laps + 1):
            for k in range(ticks):
                w.write(_arc_row(lap, k, left * (k + 1), right * (k + 1)))
        w.close("completed")
    return path


def test_si_columns_are_the_raw_ones_in_metres_seconds_and_radians(tmp_path):
    path = write_arc(tmp_path / "run.csv", 2, 3)
    head = next(ln for ln in path.read_text().splitlines() if not ln.startswith("#"))
    assert head.split(",") == [*COLUMNS, *SI_COLUMNS]
    log = read_runlog(path)
    c = log.columns
    k = 200 + 17  # lap 2, tick 17
    assert c["lap"][k] == 2 and c["tick"][k] == 17
    assert c["time_s"][k] == pytest.approx(2.00 + 0.18, abs=1e-9)  # lap 1 ended at 200 ticks
    assert c["left_meas_travel_m"][k] == pytest.approx(2 * 18 * M_PER_COUNT, abs=1e-6)
    assert c["right_ref_travel_m"][k] == pytest.approx((3 * 18 - 1) * M_PER_COUNT, abs=1e-6)
    assert c["left_ref_speed_mps"][k] == pytest.approx(3 * M_PER_COUNT / 0.01, abs=1e-6)
    assert c["left_meas_speed_mps"][k] == pytest.approx(-M_PER_COUNT / 0.01, abs=1e-6)
    assert c["right_meas_speed_mps"][k] == pytest.approx(0.5 * M_PER_COUNT / 0.01, abs=1e-6)


def test_odometry_columns_follow_the_arc_the_counts_describe(tmp_path):
    # each tick the left wheel moves 2 counts, the right 3: a circle of radius
    # (track / 2) (r + l) / (r - l) = 0.5 m about (0, 0.5) from the start frame's origin
    log = read_runlog(write_arc(tmp_path / "run.csv", 2, 3, laps=2, ticks=200))
    c = log.columns
    step_turn = M_PER_COUNT / 0.2  # (3 - 2) counts over the track, rad per tick
    radius = 0.1 * 5  # track/2 * (3 + 2) / (3 - 2)
    for i in (0, 199, 399):  # the odometry runs on across laps: tick 0 of lap 2 adds 1 step
        turn = step_turn * (i + 1)
        assert c["heading_rad"][i] == pytest.approx(turn, abs=1e-6)
        assert c["x_m"][i] == pytest.approx(radius * math.sin(turn), abs=2e-6)
        assert c["y_m"][i] == pytest.approx(radius * (1 - math.cos(turn)), abs=2e-6)


def test_a_version_2_log_gets_the_same_si_columns_on_reading(tmp_path):
    path = write_arc(tmp_path / "run.csv", 2, -3)
    new = read_runlog(path)
    lines = []
    for line in path.read_text().splitlines():
        if line.startswith("# format"):
            line = '# format: "uktool-run-log/2"'
        elif not line.startswith("#"):
            line = ",".join(line.split(",")[: len(COLUMNS)])
        lines.append(line)
    (tmp_path / "old.csv").write_text("\n".join(lines) + "\n")
    old = read_runlog(tmp_path / "old.csv")
    assert old.columns == new.columns and old.header == new.header


def test_an_si_cell_that_does_not_follow_from_the_raw_ones_is_refused(tmp_path):
    path = write_arc(tmp_path / "run.csv", 2, 3, laps=1, ticks=3)
    lines = path.read_text().splitlines()
    rows = [i for i, ln in enumerate(lines) if not ln.startswith("#")]
    cells = lines[rows[2]].split(",")
    cells[len(COLUMNS) + SI_COLUMNS.index("x_m")] = "0.5"
    lines[rows[2]] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        read_runlog(path)
    assert str(err.value).startswith(
        "run.csv: row 3.x_m: 0.5 does not follow from the raw columns and the header (0.000"
    )


def test_a_log_cut_off_mid_row_reads_up_to_its_last_whole_row(tmp_path):
    # A run killed while writing (SIGKILL, a crash, a flat battery): no outcome trailer and half
    # a row at the end; the whole rows are the run as far as it was logged.
    path = write_arc(tmp_path / "run.csv", 2, 3, laps=1, ticks=50)
    text = path.read_text()
    data = text[: text.rindex("# outcome: ")]
    last = data.splitlines()[-1]
    assert last.split(",")[2] == "49"  # tick 49, the 50th row
    path.write_text(data[: len(data) - 1 - len(last) // 2])
    log = read_runlog(path)
    assert log.columns["tick"] == list(range(49))
    assert log.header.outcome is None


def test_without_geometry_the_metre_cells_are_empty_and_time_is_kept(tmp_path):
    bare = dataclasses.replace(HEADER, wheel_radius_m=0.0, track_width_m=0.0)
    path = write_arc(tmp_path / "run.csv", 2, 3, laps=1, ticks=2, header=bare)
    last = path.read_text().splitlines()[-2].split(",")
    assert last[len(COLUMNS) :] == ["0.020000"] + [""] * (len(SI_COLUMNS) - 1)
    log = read_runlog(path)
    assert log.columns["time_s"] == [0.01, 0.02]
    assert all(math.isnan(v) for v in log.columns["x_m"])


def test_the_report_odometry_is_the_logs_moved_to_the_planned_start(tmp_path):
    import numpy as np

    from uktool.report.analysis import odometry

    log = read_runlog(write_arc(tmp_path / "run.csv", 2, 5, laps=1, ticks=300))
    x0, y0, h0 = 1.0, -2.0, 0.7
    c = log.columns
    pose = odometry(
        np.asarray(c["time_s"]),
        np.asarray(c["left_meas_counts"]),
        np.asarray(c["right_meas_counts"]),
        M_PER_COUNT,
        0.2,
        (x0, y0, h0),
    )
    x, y = np.asarray(c["x_m"]), np.asarray(c["y_m"])
    assert np.allclose(pose.x_m, x0 + math.cos(h0) * x - math.sin(h0) * y, atol=2e-6)
    assert np.allclose(pose.y_m, y0 + math.sin(h0) * x + math.cos(h0) * y, atol=2e-6)
    assert np.allclose(pose.heading_rad, h0 + np.asarray(c["heading_rad"]), atol=1e-6)
