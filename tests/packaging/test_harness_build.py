"""The installed uktool's harness build: what it says when tools are missing, and its cache key."""

from __future__ import annotations

import shutil
import stat
import sys
from pathlib import Path

import pytest

import uktool.sim.avr
from uktool.cli import main
from uktool.sim import harness_build

HINT = "apt-get install simavr libsimavr-dev libelf-dev pkg-config gcc"


# A fake executable `name` in `bin_dir` that exits with `status`.
def _tool(bin_dir: Path, name: str, status: int = 0) -> None:
    path = bin_dir / name
    path.write_text(f"#!{sys.executable}\nimport sys\nsys.exit({status})\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)


@pytest.mark.parametrize(
    "present, expected",
    [
        ((), "gcc not found (Debian: " + HINT + ")"),
        (("gcc",), "pkg-config not found (Debian: " + HINT + ")"),
        (("gcc", "pkg-config=1"), "libsimavr-dev not installed (pkg-config simavr; Debian: "),
    ],
)
def test_missing_tools_are_named_with_what_to_install(tmp_path, monkeypatch, present, expected):
    for item in present:
        name, _, status = item.partition("=")
        _tool(tmp_path, name, int(status or 0))
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    why = harness_build.missing()
    assert why is not None and why.startswith(expected) and HINT in why


def test_installed_emulate_avr_without_tools_exits_with_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(uktool.sim.avr, "is_checkout", lambda: False)
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(SystemExit) as exc:
        main(["emulate", "--target", "avr"])
    err = capsys.readouterr().err
    assert exc.value.code == 1 and len(err.strip().splitlines()) == 1
    assert err.startswith("uktool: emulate --target avr: gcc not found") and HINT in err


@pytest.mark.skipif(shutil.which("pkg-config") is None, reason="pkg-config not installed")
def test_cache_key_follows_the_sources(tmp_path, monkeypatch):
    if harness_build.missing():
        pytest.skip(f"harness build: {harness_build.missing()}")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    dirs = [tmp_path / name for name in ("a", "b", "c")]
    for d, text in zip(dirs, ("int x;\n", "int x;\n", "int y;\n"), strict=True):
        d.mkdir()
        (d / "harness.c").write_text(text)
    a, b, c = (harness_build.plan(d).binary for d in dirs)
    assert a == b != c and a.name == "uk_sim"
    assert a.parent.parent == tmp_path / "cache" / "uktool" / "sim"
