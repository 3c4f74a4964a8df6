"""Run logs: every header field survives a round trip, laps split, bad headers name the field."""

from __future__ import annotations

import dataclasses

import pytest

from uktool.device.runlog import COLUMNS, FORMAT, RunHeader, RunLogWriter, read_runlog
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
    assert (
        err == "uktool: run.csv: format: not a uktool run log (want uktool-run-log/2), "
        "got 'other'\n"
    )
