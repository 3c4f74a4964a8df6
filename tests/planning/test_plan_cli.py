"""`uktool plan` and `uktool demo` through the real click group: output, files, errors."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from tests.examples import EXAMPLES, ROOT
from uktool.cli import main


# Run the CLI in-process; returns (exit status, stdout, stderr).
def run(capsys, *args):
    try:
        main(list(args))
        code = 0
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_plan_json_has_the_documented_fields(capsys):
    code, out, _ = run(capsys, "plan", str(EXAMPLES / "circle.yaml"), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["duration_s"] == pytest.approx(26.0)
    assert data["lap_time_s"] == pytest.approx(2 * math.pi / 0.25, abs=1e-6)
    assert data["samples"] == 2601 and data["feasible"] is True
    right, left = data["wheels"]["right"], data["wheels"]["left"]
    assert right["speed_min_mps"] == pytest.approx(0.125, abs=1e-9)
    assert left["speed_max_mps"] == pytest.approx(0.075, abs=1e-9)
    assert right["rate_max_radps"] == pytest.approx(0.125 / 0.0325, rel=1e-8)
    assert data["residual_max"]["position"] <= 1e-9
    assert set(data["residual_max"]) == {"position", "velocity"}


def test_plan_open_path_has_no_lap(capsys, tmp_path):
    data = yaml.safe_load((EXAMPLES / "diff-circle.yaml").read_text())
    data["path"] = {"kind": "line", "length": 0.5}
    data["laps"] = 1
    mission = tmp_path / "line.yaml"
    mission.write_text(yaml.safe_dump(data))
    code, out, _ = run(capsys, "plan", str(mission), "--json")
    assert code == 0 and json.loads(out)["lap_time_s"] is None


def test_plan_text_summary(capsys):
    code, out, _ = run(capsys, "plan", str(EXAMPLES / "circle.yaml"))
    assert code == 0
    assert "lap time: 25.132741 s" in out
    assert "right wheel: speed 0.125000 .. 0.125000 m/s" in out
    assert "feasible: yes" in out


def test_plan_writes_csv_with_documented_header(capsys, tmp_path):
    csv = tmp_path / "profile.csv"
    code, _, _ = run(capsys, "plan", str(EXAMPLES / "circle.yaml"), "-o", str(csv), "--json")
    assert code == 0
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("# uktool profile model=paper wheel_radius_m=0.0325")
    header = lines[1].split(",")
    assert header[:5] == ["t_s", "r1", "th1", "r2", "th2"]
    for col in (
        "left_speed_mps",
        "right_rate_radps",
        "phi_circle",
        "phi_rate_spacing",
        "kinetic_energy_j",
        "right_x_m",
    ):
        assert col in header
    table = np.loadtxt(csv, delimiter=",", skiprows=2)
    assert table.shape == (2601, len(header))
    assert np.allclose(table[:, header.index("right_speed_mps")], 0.125, atol=1e-9)


def test_plan_writes_three_plots(capsys, tmp_path):
    code, out, _ = run(
        capsys,
        "plan",
        str(EXAMPLES / "diff-circle.yaml"),
        "--plot",
        str(tmp_path / "plots"),
        "--json",
    )
    assert code == 0
    files = json.loads(out)["files"]
    assert sorted(p.rsplit("/", 1)[1] for p in files) == [
        "constraint_errors.png",
        "wheel_paths.png",
        "wheel_speeds.png",
    ]
    for p in files:
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_bad_mission_is_one_line_exit_2(capsys, tmp_path):
    data = yaml.safe_load((EXAMPLES / "circle.yaml").read_text())
    data["robot"]["track_width"] = -0.2
    bad = tmp_path / "circle.yaml"
    bad.write_text(yaml.safe_dump(data))
    code, out, err = run(capsys, "plan", str(bad))
    assert code == 2 and out == ""
    assert err == "uktool: circle.yaml: robot.track_width: must be > 0 m, got -0.2\n"


def test_missing_mission_file(capsys, tmp_path):
    code, _, err = run(capsys, "plan", str(tmp_path / "gone.yaml"))  # named as given, dir too
    assert code == 2 and err.startswith(f"uktool: {tmp_path / 'gone.yaml'}: cannot read the file")
    assert len(err.splitlines()) == 1


def test_demo_plans_uploads_runs_and_reports(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    port = f"emu://demo?realtime=0&mismatch=0.2&state={tmp_path}/emu.json"
    code, out, _ = run(capsys, "demo", "--out", str(tmp_path / "demo"), "--port", port)
    assert code == 0 and "lap time: 25.132741 s" in out
    assert "run completed" in out
    lap = re.search(r"lap time: [\d.]+ s measured, [\d.]+ s planned \(([-+][\d.]+) %\)", out)
    assert lap and abs(float(lap.group(1))) <= 0.5  # closed loop despite a 20 % gain mismatch
    names = {p.name for p in (tmp_path / "demo").iterdir()}
    assert {
        "constraint_errors.png",
        "profile.csv",
        "wheel_paths.png",
        "wheel_speeds.png",
        "run.csv",
        "run-path.png",
        "run-wheel-rates.png",
        "report.html",
    } <= names


def test_demo_with_a_missing_mission_explains(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "demo", "--mission", "gone.yaml")
    assert code == 2
    assert "mission file gone.yaml not found" in err and len(err.splitlines()) == 1


def test_commands_import_light():
    code = (
        "import sys, uktool.commands.plan, uktool.commands.demo, uktool.mission, "
        "uktool.planning.planner; heavy = {'scipy', 'sympy', 'matplotlib'} & set(sys.modules); "
        "assert not heavy, heavy"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
    code = "import sys, uktool.commands.plan; assert 'numpy' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


# The ellipse with the integrator's tolerances loosened to 0.1: the constraints drift (6.7 mm).
def _loose_ellipse(tmp_path):
    data = yaml.safe_load((EXAMPLES / "ellipse.yaml").read_text())
    data["solver"] = {"rtol": 0.1, "atol": 0.1}
    path = tmp_path / "loose.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_plan_exits_4_for_a_mission_over_the_wheel_limits_and_still_prints_it(capsys, tmp_path):
    data = yaml.safe_load((EXAMPLES / "circle.yaml").read_text())
    data["robot"]["max_wheel_speed"] = 0.1  # the outer wheel runs at 0.125 m/s
    mission = tmp_path / "slow.yaml"
    mission.write_text(yaml.safe_dump(data))
    csv = tmp_path / "p.csv"
    code, out, err = run(capsys, "plan", str(mission), "-o", str(csv))
    assert code == 4 and csv.exists()
    assert "feasible: NO" in out and "right speed reaches 0.125 (limit 0.1) from t = 0.000 s" in out
    assert err == (
        f"uktool: {mission}: infeasible: right wheel speed reaches 0.125 m/s (the robot's "
        "limit 0.1) from t = 0.000 s\n"
    )
    code, out, _ = run(capsys, "plan", str(mission), "--json")
    assert code == 4 and json.loads(out)["feasible"] is False


def test_plan_exits_4_when_the_constraint_residuals_leave_the_path(capsys, tmp_path):
    mission = _loose_ellipse(tmp_path)
    code, out, err = run(capsys, "plan", str(mission), "--json")
    data = json.loads(out)
    assert code == 4 and data["violations"] == [] and data["feasible"] is False
    pos = next(r for r in data["residual_excess"] if r["quantity"] == "position")
    assert pos["value"] == pytest.approx(data["residual_max"]["position"]) and pos["value"] > 1e-3
    assert pos["limit"] == pytest.approx(1e-6, rel=1e-3)  # start residual ~0 plus 1 µm
    assert err.startswith(f"uktool: {mission}: infeasible: constraint position residual 0.00")
    assert err.endswith("the plan leaves its path (and 1 more)\n")


def test_a_start_off_the_path_that_converges_is_feasible(capsys, tmp_path):
    data = yaml.safe_load((EXAMPLES / "circle.yaml").read_text())
    data["initial_state"]["q"] = [0.51, 0.25, 0.3, 0.25]
    mission = tmp_path / "off.yaml"
    mission.write_text(yaml.safe_dump(data))
    code, out, err = run(capsys, "plan", str(mission), "--json")
    assert (code, err) == (0, ""), err
    assert json.loads(out)["residual_max"]["position"] == pytest.approx(0.01, rel=1e-6)


def test_compile_refuses_a_plan_whose_residuals_leave_the_path(capsys, tmp_path):
    # The same mission `plan` exits 4 for: compile (and so upload) exits 4 too, one line naming
    # the file, the residual and its value, and writes no table; the CSV says feasible=false.
    mission = _loose_ellipse(tmp_path)
    table, csv = tmp_path / "t.ukt", tmp_path / "p.csv"
    code, _, err = run(capsys, "compile", str(mission), "-o", str(table))
    assert code == 4 and not table.exists()
    match = re.fullmatch(
        rf"uktool: {re.escape(mission.name)}: residual\.position: infeasible profile: "
        r"constraint position residual (\S+) exceeds the planner's limit 1e-06: the plan leaves "
        r"its path \(tighten solver\.rtol and solver\.atol\); no table written\n",
        err,
    )
    assert match and float(match.group(1)) > 1e-3, err
    run(capsys, "plan", str(mission), "-o", str(csv))
    assert "feasible=false" in csv.read_text().splitlines()[0]
