"""`uktool examples` (list, --copy) and `uktool demo` from a directory without examples/."""

from __future__ import annotations

from pathlib import Path

import yaml

from tests.inprocess import invoke as run  # uktool in-process: (status, stdout, stderr)

ROOT = Path(__file__).resolve().parents[2]


def test_examples_lists_every_file_with_its_kind_and_first_sentence(capsys):
    code, out, err = run(capsys, "examples")
    assert code == 0, err
    rows = {line.split()[0]: line.split(None, 2)[1:] for line in out.splitlines()}
    files = sorted((ROOT / "examples").rglob("*.yaml"))
    assert len(rows) == len(files) == 9
    assert rows["circle"] == [
        "mission",
        "The seed paper's Section 4: the two-wheel polar model on a circle of radius R = 0.5 m.",
    ]
    for path in files:
        name = path.relative_to(ROOT / "examples").with_suffix("").as_posix()
        kind = "world" if "physics" in yaml.safe_load(path.read_text()) else "mission"
        assert rows[name][0] == kind, name
    kinds = [line.split()[1] for line in out.splitlines()]
    assert kinds == sorted(kinds, key=lambda k: k != "mission")  # missions first


def test_examples_copy_writes_a_tree_that_plans_and_refuses_to_overwrite(capsys, tmp_path):
    dest = tmp_path / "mine"
    code, out, err = run(capsys, "examples", "--copy", str(dest))
    assert code == 0, err
    assert out.startswith(f"copied 9 files to {dest}/")
    assert (dest / "worlds" / "gains-20.yaml").read_text() == (
        ROOT / "examples" / "worlds" / "gains-20.yaml"
    ).read_text()
    (dest / "circle.yaml").write_text("# mine\n")
    code, _, err = run(capsys, "examples", "--copy", str(dest))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert f"{dest / 'circle.yaml'} exists (and 8 more); pass --force to overwrite" in err
    assert (dest / "circle.yaml").read_text() == "# mine\n"
    code, _, err = run(capsys, "examples", "--copy", str(dest), "--force")
    assert code == 0, err
    code, out, err = run(capsys, "plan", str(dest / "circle.yaml"))
    assert code == 0 and "lap time: 25.132741 s" in out


def test_demo_runs_the_shipped_circle_from_anywhere(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no examples/ here
    port = f"emu://demo?realtime=0&mismatch=0.2&state={tmp_path}/emu.json"
    code, out, err = run(capsys, "demo", "--port", port)
    assert code == 0, err
    assert "lap time: 25.132741 s" in out and (tmp_path / "out" / "demo" / "report.html").is_file()
