"""Every checked-in generated file equals what tools/gen.py builds, and the entry script agrees."""

from __future__ import annotations

import subprocess
import sys

from ukgen.run import expected, generators, stale
from uktool.source_tree import SOURCE_ROOT

GEN = SOURCE_ROOT / "tools" / "gen.py"


def test_no_generated_file_is_stale():
    files = expected(SOURCE_ROOT)
    kinds = {p.suffix for p in files}
    assert {".h", ".py", ".json", ".md"} <= kinds  # header, modules, vectors, spec tables
    assert stale(files) == [], "run `python tools/gen.py` and commit the result"


def test_every_generator_writes_inside_the_tree():
    for name, outputs in generators().items():
        paths = list(outputs(SOURCE_ROOT))
        assert paths, name
        assert all(p.is_relative_to(SOURCE_ROOT) for p in paths), name


def test_the_check_command_lists_stale_files_and_exits_1(tmp_path):
    root = tmp_path / "tree"
    for rel in ("protocol/uktool-protocol.yaml", "protocol/spec.md"):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes((SOURCE_ROOT / rel).read_bytes())
    run = [sys.executable, str(GEN), str(root), "--only", "codegen,specgen"]
    first = subprocess.run([*run, "--check"], capture_output=True, text=True, check=False)
    assert first.returncode == 1
    assert "stale: firmware/include/uk_protocol.h" in first.stdout
    assert "stale: host/uktool/wire/generated.py" in first.stdout
    wrote = subprocess.run(run, capture_output=True, text=True, check=False)
    assert wrote.returncode == 0, wrote.stderr
    assert (root / "host/uktool/wire/generated.py").read_bytes() == (
        SOURCE_ROOT / "host/uktool/wire/generated.py"
    ).read_bytes()
    again = subprocess.run([*run, "--check"], capture_output=True, text=True, check=False)
    assert again.returncode == 0, again.stdout
