"""`uktool report` refuses a mission that is not the one the log ran (table CRC, SHA-256), and
`--force` compares anyway with a warning in the text, the JSON and the HTML page."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.inprocess import cli
from tests.report.test_analysis import circle_profile
from tests.report.test_html import CIRCLE, circle_identity, write_laps
from uktool.device.runlog import RunHeader
from uktool.report.provenance import mission_mismatches

ELLIPSE = CIRCLE.with_name("ellipse.yaml")


@pytest.fixture(scope="module")
def circle_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("match") / "circle-run.csv"
    write_laps(path, circle_profile(), [(1.0, 1.0)])
    return path


def test_the_circles_log_against_the_ellipse_is_refused_naming_both_values(circle_log, capsys):
    from uktool.device.upload import prepare_table

    ellipse = prepare_table(ELLIPSE)
    crc, sha = circle_identity()
    code, out, err = cli(capsys, "report", str(circle_log), "--mission", str(ELLIPSE))
    assert (code, out, len(err)) == (2, "", 1), err
    assert err[0] == (
        f"uktool: {ELLIPSE}: is not the mission of {circle_log}: table CRC "
        f"0x{ellipse.crc32:08x} (mission) != 0x{crc:08x} (log), mission SHA-256 "
        f"{ellipse.source_sha256} (mission) != {sha} (log); give the mission that was run, "
        "or --force to compare anyway"
    )


def test_its_own_mission_is_reported_without_a_warning(circle_log, capsys):
    code, out, err = cli(capsys, "report", str(circle_log), "--mission", str(CIRCLE), "--json")
    assert code == 0, err
    numbers = json.loads(out)
    assert numbers["warnings"] == [] and numbers["path_error_max_m"] < 0.002


def test_force_compares_anyway_with_a_warning_in_text_json_and_html(circle_log, tmp_path, capsys):
    from uktool.report.html import render_html

    wider = tmp_path / "wider.yaml"  # another mission: the circle at 0.6 m
    wider.write_text(CIRCLE.read_text().replace("radius: 0.5  ", "radius: 0.6  "))
    args = ("report", str(circle_log), "--mission", str(wider), "--force")
    code, out, err = cli(capsys, *args)
    assert code == 0, err
    first = out.splitlines()[0]  # the report's text starts with the warning
    assert first.startswith(f"WARNING: {wider} is not the mission of {circle_log}: table CRC")
    assert "mission SHA-256" in first and "compared anyway (--force)" in first
    code, out, err = cli(capsys, *args, "--json")
    assert code == 0, err
    numbers = json.loads(out)
    assert numbers["warnings"] == [first[len("WARNING: ") :]]
    # the wrong plan shows: the 0.5 m circle's odometry is at least 0.1 m from the 0.6 m plan
    # (whose start, 0.1 m off its circle, converges onto it) where its own plan gives < 2 mm
    assert numbers["path_error_max_m"] > 0.1
    page = render_html(numbers, {}, "wider", {})  # what report.html holds (-o DIR)
    assert page.index('<div class="warn" id="warnings">') < page.index('id="outcome"')
    assert "compared anyway (--force)" in page


def test_a_log_without_a_hash_or_of_a_table_is_matched_by_its_crc_alone():
    header = RunHeader(10_000, 1440, 0.0325, 0.2, 0x1234, mission=None, mission_sha256=None)
    assert mission_mismatches(header, 0x1234, "00" * 32) == []
    table_run = RunHeader(10_000, 1440, 0.0325, 0.2, 0x1234, "t.ukt", mission_sha256="11" * 32)
    assert mission_mismatches(table_run, 0x1234, "00" * 32) == []
    [crc] = mission_mismatches(table_run, 0x1235, "00" * 32)
    assert (crc.what, crc.mission, crc.log) == ("table CRC", "0x00001235", "0x00001234")
