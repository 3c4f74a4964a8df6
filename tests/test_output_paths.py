"""An output path the OS refuses (a file where a directory should be, a read-only place) is one
line naming the path, exit 2, not a traceback; `run --log` to such a path runs nothing."""

from __future__ import annotations

import pytest

from tests.examples import EXAMPLES
from tests.inprocess import invoke
from uktool.device.session import Device
from uktool.wire import generated as g

MISSION = str(EXAMPLES / "circle.yaml")


@pytest.fixture
def port(tmp_path, capsys) -> str:
    """An emu:// twin holding the circle."""
    url = f"emu://paths?realtime=0&state={tmp_path / 'emu.json'}"
    code, _, err = invoke(capsys, "upload", MISSION, "--port", url)
    assert code == 0, err
    return url


def test_run_log_in_a_missing_directory_is_one_line_and_nothing_runs(tmp_path, port, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("")
    code, out, err = invoke(capsys, "run", "--port", port, "--log", str(blocker / "run.csv"))
    assert (code, out) == (2, "")
    assert err == f"uktool: {blocker / 'run.csv'}: Not a directory\n"
    with Device.open(port) as dev:
        st = dev.status()
    assert st.state == g.State.READY and st.run_tick == 0  # no RUN was sent


def test_report_and_export_outputs_that_cannot_be_made_are_one_line(tmp_path, port, capsys):
    log = tmp_path / "run.csv"
    code, _, err = invoke(capsys, "run", "--port", port, "--log", str(log), "--mission", MISSION)
    assert code == 0, err
    blocker = tmp_path / "afile"
    blocker.write_text("")
    for args, target in (
        (["report", str(log), "--mission", MISSION, "-o", str(blocker / "rep")], "rep"),
        (["export", str(log), "--mcap", str(blocker / "run.mcap")], "run.mcap"),
    ):
        code, _, err = invoke(capsys, *args)
        assert code == 2, err
        assert err.splitlines()[-1] == f"uktool: {blocker / target}: Not a directory", err
        assert "Traceback" not in err
