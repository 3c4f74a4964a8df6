"""`uktool run --mission M` reads M once (issue 13, item 11): the table's CRC is checked against M
as compiled and the run log's mission_sha256 is of those same bytes, even when M is rewritten
while the command runs (here: right after the device is opened, before the log header is made,
and again when RUN goes out)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import yaml

from uktool.device.runlog import read_runlog

ROOT = Path(__file__).resolve().parents[2]


# A short diff_drive mission (a quarter of examples/diff-circle.yaml) written to `path`.
def quarter_circle(path: Path) -> bytes:
    data = yaml.safe_load((ROOT / "examples" / "diff-circle.yaml").read_text(encoding="utf-8"))
    data["laps"] = 0.25
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path.read_bytes()


# Run `uktool ARGS` in this process; returns the exit status.
def cli(args: list[str]) -> int:
    from uktool.cli import main

    try:
        main(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


@pytest.mark.timeout(300)
def test_a_mission_rewritten_during_the_run_leaves_the_log_naming_the_mission_that_ran(
    tmp_path, monkeypatch
):
    from uktool.device.session import Device

    mission, log_path = tmp_path / "quarter.yaml", tmp_path / "run.csv"
    original = quarter_circle(mission)
    url = f"emu://readonce?realtime=0&state={tmp_path / 'emu.json'}"
    assert cli(["upload", str(mission), "--port", url, "--json"]) == 0

    rewritten = original.replace(b"laps: 0.25", b"laps: 0.5")
    assert rewritten != original
    real_status, real_run = Device.status, Device.run

    def status_then_rewrite(self):
        mission.write_bytes(rewritten)  # another mission under the same name
        return real_status(self)

    def run_then_rewrite(self, table_crc32=None):
        mission.write_bytes(rewritten + b"# and again\n")
        return real_run(self, table_crc32)

    monkeypatch.setattr(Device, "status", status_then_rewrite)
    monkeypatch.setattr(Device, "run", run_then_rewrite)
    code = cli(["run", "--port", url, "--mission", str(mission), "--log", str(log_path), "--json"])
    assert code == 0
    header = read_runlog(log_path).header
    assert header.mission == str(mission)
    assert header.mission_sha256 == hashlib.sha256(original).hexdigest()
    assert mission.read_bytes() != original  # the file did change under the run
